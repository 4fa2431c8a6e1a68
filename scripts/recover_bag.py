#!/usr/bin/env python3
"""``flexlink_control.cli.recover_bag`` (installed as ``flexlink-recover-bag``); ``--help``
says what it does."""

from flexlink_control.cli.recover_bag import main

if __name__ == "__main__":
    raise SystemExit(main())
