#!/usr/bin/env python3
"""``flexlink_control.cli.bench``; ``--help`` says what it does."""

from flexlink_control.cli.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
