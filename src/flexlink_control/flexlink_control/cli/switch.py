#!/usr/bin/env python3
"""Swap the active controller of a running flexlink suite, the ros2_control way
(:func:`flexlink_control.suite.switch_node.switch`; its docstring says how the hand-over works).

    scripts/switch_controller.py --to sliding_mode [--namespace /arm1] [--domain-id 7]

Exit status: 0 switched (or already active), 1 a transition failed, 2 no such
controller in the suite or a usage error.
"""

from __future__ import annotations

import argparse
import sys

from flexlink_control.suite.registry import CONTROLLERS
from flexlink_control.suite.switch_node import SwitchError, switch
from flexlink_msgs_py.runtime.suite_cli import add_suite_arguments, apply_suite_arguments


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
    add_suite_arguments(parser, "seconds to wait for each service")
    args = parser.parse_args(argv)
    apply_suite_arguments(parser, args)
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
