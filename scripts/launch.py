#!/usr/bin/env python3
"""``flexlink_control.cli.launch`` (installed as ``flexlink-launch``); ``--help`` says what it does."""

from flexlink_control.cli.launch import main

if __name__ == "__main__":
    raise SystemExit(main())
