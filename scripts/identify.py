#!/usr/bin/env python3
"""``flexlink_control.cli.identify`` (installed as ``flexlink-identify``); ``--help`` says what it does."""

from flexlink_control.cli.identify import main

if __name__ == "__main__":
    raise SystemExit(main())
