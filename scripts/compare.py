#!/usr/bin/env python3
"""``flexlink_control.cli.compare`` (installed as ``flexlink-compare``); ``--help`` says what it does."""

from flexlink_control.cli.compare import main

if __name__ == "__main__":
    raise SystemExit(main())
