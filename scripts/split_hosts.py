#!/usr/bin/env python3
"""``flexlink_control.cli.split_hosts``; ``--help`` says what it does."""

from flexlink_control.cli.split_hosts import main

if __name__ == "__main__":
    raise SystemExit(main())
