#!/usr/bin/env python3
"""``flexlink_control.cli.docs``; ``--help`` says what it does."""

from flexlink_control.cli.docs import main

if __name__ == "__main__":
    raise SystemExit(main())
