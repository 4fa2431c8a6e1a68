#!/usr/bin/env python3
"""``flexlink_control.cli.switch`` (installed as ``flexlink-switch``); ``--help`` says what it does."""

from flexlink_control.cli.switch import main

if __name__ == "__main__":
    raise SystemExit(main())
