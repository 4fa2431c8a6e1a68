"""The command lines are the library's: every script under scripts/ is a one-line wrapper
of a ``flexlink_control.cli`` module's ``main``, and every console script is installed."""

import ast
import importlib
import importlib.metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_script_is_a_wrapper_of_a_cli_main():
    scripts = sorted((ROOT / "scripts").glob("*.py"))
    assert len(scripts) >= 15
    for path in scripts:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        imports = [n for n in tree.body if isinstance(n, ast.ImportFrom)]
        assert len(imports) == 1, path.name
        module = imports[0].module or ""
        assert module.startswith("flexlink_control.cli."), path.name
        assert [a.name for a in imports[0].names] == ["main"], path.name
        assert callable(importlib.import_module(module).main), path.name
        # a docstring, the import, the __main__ guard: nothing else
        assert len(tree.body) == 3, path.name


def test_every_console_script_runs_an_existing_main():
    entries = {e.name: e for e in importlib.metadata.entry_points(group="console_scripts")}
    wanted = {
        "flexlink-launch",
        "flexlink-switch",
        "flexlink-report",
        "flexlink-compare",
        "flexlink-sweep",
        "flexlink-montecarlo",
        "flexlink-rest-to-rest",
        "flexlink-model-study",
        "flexlink-send-trajectory",
        "flexlink-recover-bag",
        "flexlink-identify",
        "controller",
        "inverse_dynamics",
        "energy",
        "sliding_mode",
        "force",
        "simulator",
        "estimator",
        "recorder",
    }
    assert wanted <= set(entries)
    for name in wanted:
        assert callable(entries[name].load()), name
