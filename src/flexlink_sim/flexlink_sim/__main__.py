"""``python -m flexlink_sim <command>``; commands: ``info``."""

from __future__ import annotations

import sys

from flexlink_sim import info


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in ("-h", "--help"):
        print("usage: python -m flexlink_sim info [--preset NAME|PATH] [--json]")
        return 0 if args else 2
    if args[0] != "info":
        print(f"unknown command {args[0]!r}; commands: info", file=sys.stderr)
        return 2
    return info.main(args[1:])


if __name__ == "__main__":
    sys.exit(main())
