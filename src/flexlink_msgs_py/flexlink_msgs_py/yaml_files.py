"""The suite's YAML files (robot files, experiments, sweeps), read one way (pure: no ROS import).

* **Numbers as the nodes read them.** PyYAML follows YAML 1.1, where ``2.0e0`` and
  ``1e5`` (an exponent without a sign, or without a dot) are strings; ROS 2's parameter
  files are read by yaml-cpp, which takes them as numbers. So a robot file the simulator
  accepted with ``--params-file`` was refused by the loader ("must be a number"). Here
  they are floats too (YAML 1.2's core schema).
* **One line per error**, with the file, the line and the column: PyYAML's own message
  takes 5–8 lines with the offending text drawn under it.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from flexlink_msgs_py.errors import ConfigurationError

__all__ = ["Loader", "YamlFileError", "parse_yaml", "read_yaml"]


class YamlFileError(ConfigurationError):
    """A file is unreadable, not text, or not valid YAML (one line: where, and why).

    Attributes:
        source: the file.
        detail: the message without the file (``line 3, column 5: not valid YAML: …``)."""

    def __init__(self, source: str, detail: str) -> None:
        super().__init__(f"{source}: {detail}")
        self.source = source
        self.detail = detail


class Loader(yaml.SafeLoader):  # type: ignore[misc]  # PyYAML ships no types here
    """PyYAML's safe loader, with YAML 1.2's floats (``2.0e0``, ``1e5``, ``-3E-2``)."""


# a number with an exponent (dot or not), which YAML 1.1 leaves a string unless its sign is given
_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")
Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))


def parse_yaml(text: str, source: str) -> Any:
    """The document in ``text`` (from ``source``, for the message).

    Raises:
        YamlFileError: ``source: line L, column C: problem`` on one line."""
    try:
        return yaml.load(text, Loader=Loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        what = " ".join(str(p) for p in (exc.context, exc.problem) if p)
        raise YamlFileError(source, f"{where}not valid YAML: {what}") from None
    except yaml.YAMLError as exc:
        raise YamlFileError(source, f"not valid YAML: {' '.join(str(exc).split())}") from None


def read_yaml(path: Path) -> Any:
    """The document in the file ``path``.

    Raises:
        YamlFileError: no such file, a directory, not UTF-8 text, or not valid YAML."""
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise YamlFileError(source, "no such file") from None
    except IsADirectoryError:
        raise YamlFileError(source, "is a directory, not a file") from None
    except UnicodeDecodeError as exc:
        raise YamlFileError(source, f"not a text file (byte {exc.start} is not UTF-8)") from None
    except OSError as exc:
        raise YamlFileError(source, f"cannot read: {exc.strerror or exc}") from None
    return parse_yaml(text, source)
