#!/usr/bin/env python3
"""Write the generated docs from the code: docs/parameters.md and docs/architecture.md.

.venv/bin/python scripts/docs.py [--check]        # from the repository's root
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flexlink_control.suite.generated_docs import architecture_markdown, parameters_markdown


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if a file is not up to date")
    parser.add_argument("--root", type=Path, default=Path(), help="the repository (default: here)")
    args = parser.parse_args(argv)
    docs = {
        args.root / "docs" / "parameters.md": parameters_markdown(),
        args.root / "docs" / "architecture.md": architecture_markdown(args.root),
    }
    stale = [p for p, text in docs.items() if (p.read_text(encoding="utf-8") if p.exists() else "") != text]
    if args.check:
        for path in stale:
            print(f"docs: {path} is out of date; run scripts/docs.py", file=sys.stderr)
        return 1 if stale else 0
    for path in stale:
        path.write_text(docs[path], encoding="utf-8")
        print(f"docs: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
