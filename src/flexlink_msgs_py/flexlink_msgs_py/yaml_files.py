"""The suite's YAML files (robot files, experiments, sweeps), read one way (pure: no ROS import).

* **Scalars as the nodes read them.** A node reads its ``--params-file`` with ROS 2's
  ``rcl_yaml_param_parser`` (libyaml), which types each plain (unquoted) value itself:
  ``y``/``yes``/``true``/``on`` … a bool, then a whole C ``strtol`` (base 0: ``0x1F``,
  octal ``017``) an integer, then a whole ``strtod`` without a range error (``2.0e0``,
  ``1e5``, ``-.5``, ``inf``, ``0x1p3``) a double, else a string (``1_000``, ``1e400``,
  ``~``, ``1:20``). PyYAML follows YAML 1.1 instead, where ``2.0e0`` and ``-.5`` are
  strings, ``1_000`` and ``1:20`` (sexagesimal) are numbers and ``~`` is null, so a robot
  file the simulator accepted was refused by the loader ("must be a number"), and the
  other way round. :func:`parse_yaml` reads every value by the node's rules
  (``scalars="ros"``); keys stay strings, a quoted value is a string, an explicit tag
  (``!!float 1``) is kept, and an empty value is ``None`` (the node refuses it:
  "No value"). ``scalars="yaml"`` is plain YAML with YAML 1.2's floats (a rosbag2
  ``metadata.yaml``, which rosbags writes with ruamel's 1.2), ``scalars="pyyaml"`` PyYAML's
  own 1.1 (what PyYAML's ``safe_dump`` wrote: it leaves ``1e5`` and ``y`` unquoted).
* **One line per error**, with the file, the line and the column: PyYAML's own message
  takes 5–8 lines with the offending text drawn under it.
"""

from __future__ import annotations

import math
import re
import sys
from decimal import Decimal
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal

import yaml

from flexlink_msgs_py.errors import ConfigurationError

__all__ = ["Loader", "RosLoader", "YamlFileError", "parse_yaml", "read_yaml", "ros_scalar"]

Scalars = Literal["ros", "yaml", "pyyaml"]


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

_TRUE = frozenset(["y", "Y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON"])
_FALSE = frozenset(["n", "N", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF"])
_INT64 = (-(2**63), 2**63 - 1)
# what a whole C strtol(s, &end, 0) takes: a sign, then hex (0x…), octal (0…) or decimal
_STRTOL = re.compile(r"[+-]?(?:0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)")
# what a whole C strtod takes (glibc): decimal, hex, inf/infinity, nan, nan(chars)
_STRTOD_DEC = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_STRTOD_HEX = re.compile(r"[+-]?0[xX](?:[0-9a-fA-F]+\.?[0-9a-fA-F]*|\.[0-9a-fA-F]+)(?:[pP][+-]?[0-9]+)?")
_STRTOD_WORD = re.compile(r"([+-]?)(?:(inf(?:inity)?)|nan(?:\([0-9A-Za-z_]*\))?)", re.IGNORECASE)
_YAML_SPECIALS = frozenset(s + w for s in ("", "+", "-") for w in (".inf", ".Inf", ".INF")) | frozenset(
    (".nan", ".NaN", ".NAN")
)


def _strtod(text: str) -> float | None:
    """``strtod``'s value of the whole ``text``; None where it stops early or sets ERANGE
    (glibc: an overflow, or a value below the smallest normal double that it rounds)."""
    if (word := _STRTOD_WORD.fullmatch(text)) is not None:
        return float(f"{word.group(1)}{'inf' if word.group(2) else 'nan'}")
    hexadecimal = _STRTOD_HEX.fullmatch(text) is not None
    if not (hexadecimal or _STRTOD_DEC.fullmatch(text)):
        return None
    try:
        value = float.fromhex(text if "p" in text.lower() else text + "p0") if hexadecimal else float(text)
    except OverflowError:
        return None
    if math.isinf(value):
        return None
    if abs(value) < sys.float_info.min:  # tiny: ERANGE unless exact (0 from zeros, or an exact subnormal)
        digits = re.split("[pPeE]", text)[0].lstrip("+-")[2 if hexadecimal else 0 :]
        if value == 0.0:
            return value if set(digits) <= set("0.") else None
        exact = Fraction(Decimal(text)) if not hexadecimal else _hex_fraction(text)
        return value if Fraction(value) == exact else None
    return value


def _hex_fraction(text: str) -> Fraction:
    """The exact value of a C hex float (``-0x1.8p-1070``), one of subnormal size."""
    mantissa, _, exponent = text.lstrip("+-")[2:].lower().partition("p")
    whole, _, fraction = mantissa.partition(".")
    value = Fraction(int(whole + fraction, 16)) * Fraction(2) ** (int(exponent or "0") - 4 * len(fraction))
    return -value if text.startswith("-") else value


def ros_scalar(text: str) -> bool | int | float | str:
    """A plain (unquoted) YAML value as ``rcl_yaml_param_parser`` types it (module docstring):
    a bool, an int64, a double or the text itself."""
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    if _STRTOL.fullmatch(text):
        digits = text.lstrip("+-")
        base = 16 if digits[:2] in ("0x", "0X") else 8 if len(digits) > 1 and digits[0] == "0" else 10
        value = int(digits, base) * (-1 if text[0] == "-" else 1)
        if _INT64[0] <= value <= _INT64[1]:
            return value
    if text in _YAML_SPECIALS:
        return float(text.replace(".", ""))
    number = _strtod(text)
    return text if number is None else number


_ROS_TAG = "tag:flexlink,2026:ros-scalar"  # a plain value without a tag of its own


class RosLoader(yaml.SafeLoader):  # type: ignore[misc]  # PyYAML ships no types here
    """PyYAML's safe loader where every plain value without a tag is typed by
    :func:`ros_scalar`, as the nodes type it; mapping keys stay strings."""

    def resolve(self, kind: type, value: Any, implicit: tuple[bool, bool]) -> str:
        if kind is yaml.ScalarNode and implicit[0]:
            return _ROS_TAG
        return str(super().resolve(kind, value, implicit))

    def construct_document(self, node: yaml.Node) -> Any:
        _keys_as_strings(node, set())
        return super().construct_document(node)


def _keys_as_strings(node: yaml.Node, seen: set[int]) -> None:
    if id(node) in seen:  # an alias
        return
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            if key.tag == _ROS_TAG:
                key.tag = "tag:yaml.org,2002:str"
            _keys_as_strings(value, seen)
    elif isinstance(node, yaml.SequenceNode):
        for item in node.value:
            _keys_as_strings(item, seen)


def _construct_ros_scalar(loader: RosLoader, node: yaml.ScalarNode) -> Any:
    text = loader.construct_scalar(node)
    return None if text == "" else ros_scalar(text)


RosLoader.add_constructor(_ROS_TAG, _construct_ros_scalar)

_LOADERS: dict[str, type[yaml.SafeLoader]] = {"ros": RosLoader, "yaml": Loader, "pyyaml": yaml.SafeLoader}


def parse_yaml(text: str, source: str, scalars: Scalars = "ros") -> Any:
    """The document in ``text`` (from ``source``, for the message); its values typed as the
    nodes type them (``scalars="ros"``, the module docstring) or as plain YAML (``"yaml"``,
    ``"pyyaml"``).

    Raises:
        YamlFileError: ``source: line L, column C: problem`` on one line."""
    try:
        return yaml.load(text, Loader=_LOADERS[scalars])
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        what = " ".join(str(p) for p in (exc.context, exc.problem) if p)
        raise YamlFileError(source, f"{where}not valid YAML: {what}") from None
    except yaml.YAMLError as exc:
        raise YamlFileError(source, f"not valid YAML: {' '.join(str(exc).split())}") from None


def read_yaml(path: Path, scalars: Scalars = "ros") -> Any:
    """The document in the file ``path`` (``scalars``: :func:`parse_yaml`).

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
    return parse_yaml(text, source, scalars)
