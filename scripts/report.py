#!/usr/bin/env python3
"""``flexlink_control.cli.report`` (installed as ``flexlink-report``); ``--help`` says what it does."""

from flexlink_control.cli.report import main

if __name__ == "__main__":
    raise SystemExit(main())
