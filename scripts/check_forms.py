#!/usr/bin/env python3
"""``flexlink_control.cli.check_forms``; ``--help`` says what it does."""

from flexlink_control.cli.check_forms import main

if __name__ == "__main__":
    raise SystemExit(main())
