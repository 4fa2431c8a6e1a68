#!/usr/bin/env python3
"""``flexlink_control.cli.sweep`` (installed as ``flexlink-sweep``); ``--help`` says what it does."""

from flexlink_control.cli.sweep import main

if __name__ == "__main__":
    raise SystemExit(main())
