#!/usr/bin/env python3
"""Recover what a killed recorder wrote: a rosbag2 whose MCAP file lacks its footer and
whose ``metadata.yaml`` was never written (the recorder got SIGKILL, or the machine lost
power).

    .venv/bin/python scripts/recover_bag.py BROKEN_BAG_DIR NEW_BAG_DIR

The MCAP file is read as a stream up to its last complete record. Every message in a
chunk that reached the disk is kept; the chunk that was still in memory is lost. The
messages are rewritten, byte for byte with their log times, into a new, complete bag
that rosbags, ``ros2 bag`` and Foxglove open. The experiment description
(``custom_data``) lived in ``metadata.yaml`` and is gone; the report then needs
``--setpoint``. A clean stop (SIGINT or SIGTERM) needs none of this.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flexlink_msgs_py.bag.recovery import RecoveryError, recover
from flexlink_msgs_py.errors import EXIT_CONFIG


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("broken", type=Path, help="the bag directory the killed recorder left")
    parser.add_argument("out", type=Path, help="a new directory for the recovered bag")
    args = parser.parse_args(argv)
    try:
        counts, truncated = recover(args.broken, args.out)
    except RecoveryError as exc:
        print(f"recover_bag: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    print(f"recover_bag: {'truncated file; ' if truncated else ''}kept {sum(counts.values())} messages")
    for topic, n in sorted(counts.items()):
        print(f"  {topic}: {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
