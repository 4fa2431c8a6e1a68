#!/usr/bin/env python3
"""``flexlink_control.cli.bare_chain``; ``--help`` says what it does."""

from flexlink_control.cli.bare_chain import main

if __name__ == "__main__":
    raise SystemExit(main())
