#!/usr/bin/env python3
"""Write docs/parameters.md from the nodes' parameter tables (flexlink_control.suite.parameter_docs).

.venv/bin/python scripts/docs.py [--check]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flexlink_control.suite.parameter_docs import parameters_markdown

DOC = Path("docs") / "parameters.md"  # the repository's, from its root


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the file is not up to date")
    args = parser.parse_args(argv)
    text = parameters_markdown()
    if args.check:
        current = DOC.read_text(encoding="utf-8") if DOC.exists() else ""
        if current != text:
            print(f"docs: {DOC} is out of date; run scripts/docs.py", file=sys.stderr)
            return 1
        return 0
    DOC.write_text(text, encoding="utf-8")
    print(f"docs: wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
