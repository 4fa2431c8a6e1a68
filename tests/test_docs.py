"""The repository keeps its promises about itself: the generated docs are the code's, and
mypy checks every file."""

from __future__ import annotations

import tomllib
from pathlib import Path

from flexlink_control.laws import plugins
from flexlink_control.suite.generated_docs import architecture_markdown, parameters_markdown
from flexlink_control.suite.registry import NODES, ControllerInfo

ROOT = Path(__file__).resolve().parents[1]


def test_docs_parameters_md_is_generated_from_the_tables():
    current = (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8")
    assert current == parameters_markdown(), "docs/parameters.md is stale: run scripts/docs.py"


def test_docs_architecture_md_is_generated_from_the_tree():
    current = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    assert current == architecture_markdown(ROOT), "docs/architecture.md is stale: run scripts/docs.py"


def test_every_module_says_what_it_holds():
    rows = [line for line in architecture_markdown(ROOT).splitlines() if line.startswith(("| `", "| **`"))]
    assert len(rows) > 100
    for line in rows:
        assert line.rsplit("|", 2)[-2].strip(), f"a module without a docstring: {line}"


def test_every_parameter_has_a_description_and_every_node_is_documented():
    text = parameters_markdown()
    own = plugins.builtin()
    for info in NODES.values():
        if isinstance(info, ControllerInfo) and info.name not in own:
            assert f"## `{info.table.node}`" not in text  # an installed plugin documents itself
            continue
        assert f"## `{info.table.node}`" in text
        for row in info.table:
            assert row.description, f"{info.node}.{row.name} has no description"


def test_mypy_checks_every_source_and_script_file():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["mypy"]
    assert config["strict"] is True
    assert "exclude" not in config
    covered = set(config["files"])
    for package in ("flexlink_sim", "flexlink_control", "flexlink_estimation", "flexlink_msgs_py"):
        assert f"src/{package}/{package}" in covered
    assert "scripts" in covered


def test_docs_interface_md_lists_every_topic_with_its_type():
    from flexlink_msgs_py.topics import TOPIC_TYPES

    rows = [
        line
        for line in (ROOT / "docs" / "interface.md").read_text(encoding="utf-8").splitlines()
        if line.startswith("| `")
    ]
    by_topic = {line.split("|")[1].strip().strip("`"): line.split("|")[2].strip() for line in rows}
    for topic, msg_type in TOPIC_TYPES.items():
        assert by_topic.get(topic) == msg_type, f"docs/interface.md: {topic} ({msg_type})"


def test_the_readme_links_the_contract_in_the_repository():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "(docs/interface.md)" in readme
    assert "../shared/" not in readme  # a clone does not have it
