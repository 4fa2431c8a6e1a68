#!/usr/bin/env python3
"""``flexlink_control.cli.model_study`` (installed as ``flexlink-model-study``); ``--help``
says what it does."""

from flexlink_control.cli.model_study import main

if __name__ == "__main__":
    raise SystemExit(main())
