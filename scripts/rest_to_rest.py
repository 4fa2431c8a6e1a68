#!/usr/bin/env python3
"""``flexlink_control.cli.rest_to_rest`` (installed as ``flexlink-rest-to-rest``);
``--help`` says what it does."""

from flexlink_control.cli.rest_to_rest import main

if __name__ == "__main__":
    raise SystemExit(main())
