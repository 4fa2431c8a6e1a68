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

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from flexlink_msgs_py.errors import InputError

EXIT_FAILED, EXIT_USAGE = 1, 2


class RecoveryError(InputError):
    """The directory holds no MCAP file, or nothing in it can be read."""


def recover(broken: Path, out: Path) -> dict[str, int]:
    """Rewrite every readable message of ``broken``'s MCAP file into the new bag ``out``.

    Returns:
        messages per topic.
    """
    files = sorted(broken.glob("*.mcap")) if broken.is_dir() else []
    if not files:
        raise RecoveryError(
            f"{broken}: no .mcap file (a sqlite3 bag needs no recovery: its journal is atomic)"
        )
    if out.exists():
        raise RecoveryError(f"{out} exists already; give a new directory")
    typestore = get_typestore(Stores.ROS2_KILTED)
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    counts: dict[str, int] = {}
    writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connections = {}
    truncated = False
    try:
        for file in files:
            with file.open("rb") as stream:
                try:
                    for record in StreamReader(stream, skip_magic=False).records:
                        if isinstance(record, Schema):
                            schemas[record.id] = record.name
                        elif isinstance(record, Channel):
                            channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
                        elif isinstance(record, Message) and record.channel_id in channels:
                            topic, msgtype = channels[record.channel_id]
                            if topic not in connections:
                                connections[topic] = writer.add_connection(
                                    topic, msgtype, typestore=typestore
                                )
                            writer.write(connections[topic], record.log_time, record.data)
                            counts[topic] = counts.get(topic, 0) + 1
                except (McapError, EOFError, ValueError):
                    truncated = True  # the end of what reached the disk
    finally:
        writer.close()
    if not counts:
        raise RecoveryError(f"{broken}: no complete message could be read")
    print(f"recover_bag: {'truncated file; ' if truncated else ''}kept {sum(counts.values())} messages")
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("broken", type=Path, help="the bag directory the killed recorder left")
    parser.add_argument("out", type=Path, help="a new directory for the recovered bag")
    args = parser.parse_args(argv)
    try:
        counts = recover(args.broken, args.out)
    except RecoveryError as exc:
        print(f"recover_bag: {exc}", file=sys.stderr)
        return EXIT_USAGE
    for topic, n in sorted(counts.items()):
        print(f"  {topic}: {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
