#!/usr/bin/env python3
"""Swap the active controller of a running flexlink suite, the ros2_control way
(:func:`flexlink_control.switch_node.switch`; its docstring says how the hand-over works).

    scripts/switch_controller.py --to sliding_mode [--namespace /arm1] [--domain-id 7]

Exit status: 0 switched (or already active), 1 a transition failed, 2 no such
controller in the suite or a usage error.
"""

from __future__ import annotations

import argparse
import os
import sys

from flexlink_control.registry import CONTROLLERS
from flexlink_control.switch_node import SwitchError, switch


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--to",
        required=True,
        metavar="NAME",
        help=f"the controller to activate ({', '.join(sorted(CONTROLLERS))})",
    )
    parser.add_argument("--namespace", default="/", help="the suite's namespace (default /)")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID of the suite (0-232)")
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for each service")
    parser.add_argument("--network", action="store_true", help="discover beyond localhost")
    args = parser.parse_args(argv)
    if args.domain_id is not None:
        if not 0 <= args.domain_id <= 232:
            parser.error("--domain-id must be in 0..232")
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    if not args.network:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if not args.timeout > 0:
        parser.error("--timeout must be > 0")
    try:
        switch(
            args.to, args.namespace, args.timeout, log=lambda m: print(f"switch_controller: {m}", flush=True)
        )
    except SwitchError as exc:
        print(f"switch_controller: {exc}", file=sys.stderr)
        return exc.code
    return 0


if __name__ == "__main__":
    sys.exit(main())
