"""Declaring node parameters once: type, description, units and valid range.

Shared by every flexlink node (ros2_controllers' style: each parameter is declared
once with a descriptor and validated when read or set). Parameters are declared with
dynamic typing so that YAML integers given for a float (``[1, 1.4]``) are accepted and
coerced; the validators below enforce the real type.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

__all__ = [
    "MODES",
    "ParameterError",
    "as_float",
    "as_float_list",
    "as_int",
    "as_int_list",
    "as_str",
    "declare",
    "declare_mode",
]


class ParameterError(ValueError):
    """A node parameter is missing, of the wrong type, or out of its range."""


def declare(
    node: Node,
    name: str,
    default: Any,
    description: str,
    *,
    units: str = "",
    read_only: bool = True,
    float_range: tuple[float, float] | None = None,
    int_range: tuple[int, int] | None = None,
) -> Any:
    """Declare ``name`` with a descriptor and return its value (override or default)."""
    text = f"{description} [{units}]" if units else description
    descriptor = ParameterDescriptor(name=name, description=text, read_only=read_only, dynamic_typing=True)
    if float_range is not None:
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=float_range[0], to_value=float_range[1])
        ]
        descriptor.additional_constraints = f"in [{float_range[0]:g}, {float_range[1]:g}]"
    if int_range is not None:
        descriptor.integer_range = [IntegerRange(from_value=int_range[0], to_value=int_range[1], step=1)]
        descriptor.additional_constraints = f"in [{int_range[0]}, {int_range[1]}]"
    return node.declare_parameter(name, default, descriptor).value


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"parameter '{name}' must be a number, got {value!r}")
    return float(value)


def as_float(name: str, value: Any, lo: float = -math.inf, hi: float = math.inf) -> float:
    x = _number(name, value)
    if not (math.isfinite(x) and lo <= x <= hi):
        raise ParameterError(f"parameter '{name}' must be finite and in [{lo:g}, {hi:g}], got {value!r}")
    return x


def as_float_list(
    name: str, value: Any, length: int | None = None, lo: float = -math.inf, hi: float = math.inf
) -> list[float]:
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise ParameterError(f"parameter '{name}' must be a list of numbers, got {value!r}")
    if length is not None and len(value) != length:
        raise ParameterError(f"parameter '{name}' must have {length} entries, got {len(value)}")
    return [as_float(f"{name}[{i}]", v, lo, hi) for i, v in enumerate(value)]


def as_int(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ParameterError(f"parameter '{name}' must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


def as_int_list(name: str, value: Any, lo: int, hi: int) -> list[int]:
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise ParameterError(f"parameter '{name}' must be a list of integers, got {value!r}")
    return [as_int(f"{name}[{i}]", v, lo, hi) for i, v in enumerate(value)]


def as_str(name: str, value: Any, choices: Sequence[str] | None = None) -> str:
    if not isinstance(value, str):
        raise ParameterError(f"parameter '{name}' must be a string, got {value!r}")
    if choices is not None and value not in choices:
        raise ParameterError(f"parameter '{name}' must be one of {', '.join(choices)}, got {value!r}")
    return value


MODES = ("realtime", "lockstep")


def declare_mode(node: Node, description: str = "timing mode: realtime | lockstep") -> str:
    """The ``mode`` parameter every flexlink node has (it selects timing and QoS)."""
    return as_str("mode", declare(node, "mode", "realtime", description), MODES)
