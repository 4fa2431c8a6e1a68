#!/usr/bin/env python3
"""``flexlink_control.cli.send_trajectory`` (installed as ``flexlink-send-trajectory``);
``--help`` says what it does."""

from flexlink_control.cli.send_trajectory import main

if __name__ == "__main__":
    raise SystemExit(main())
