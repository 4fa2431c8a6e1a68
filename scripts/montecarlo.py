#!/usr/bin/env python3
"""``flexlink_control.cli.montecarlo`` (installed as ``flexlink-montecarlo``); ``--help``
says what it does."""

from flexlink_control.cli.montecarlo import main

if __name__ == "__main__":
    raise SystemExit(main())
