"""A :class:`~flexlink_msgs_py.parameters.table.ParamTable` on an rclpy node.

:func:`declare_table` declares every row once, with a descriptor built from the row
(description with units, read-only unless the row is ``dynamic``, the range where ROS can
express it, and the constraint in words), then validates the values the node was given.
:class:`NodeParameters` holds the validated values and judges every later set request
with the same table: an invalid value is refused with the reason and never applied, a
read-only one (the safety envelope, everything but set-points and gains) is refused by
rclpy, and each accepted change is logged with its new value.

Parameters are declared with dynamic typing, so YAML integers given for a float
(``[1, 1.4]``) are accepted and coerced; the table enforces the real type.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from flexlink_msgs_py.errors import ConfigurationError
from flexlink_msgs_py.parameters.table import LOCKED, LOCKED_REASON, Param, ParameterError, ParamTable, Sizes

__all__ = [
    "NodeParameters",
    "ParameterError",
    "declare_table",
    "descriptor",
    "given_parameters",
    "undeclared_overrides",
]


def descriptor(param: Param) -> ParameterDescriptor:
    """The ROS descriptor of one table row."""
    text = f"{param.description} [{param.units}]" if param.units else param.description
    d = ParameterDescriptor(
        name=param.name,
        description=text,
        read_only=not param.dynamic,
        dynamic_typing=True,
        additional_constraints=param.constraint,
    )
    closed = param.bound.closed_finite
    if closed is not None and param.kind == "float":
        d.floating_point_range = [FloatingPointRange(from_value=closed[0], to_value=closed[1])]
    if closed is not None and param.kind == "int":
        d.integer_range = [IntegerRange(from_value=int(closed[0]), to_value=int(closed[1]), step=1)]
    return d


def declare_table(node: Node, table: ParamTable, sizes: Sizes) -> dict[str, Any]:
    """Declare every row of ``table`` on ``node`` and return the validated values.

    Raises:
        ParameterError: a value given to the node (override, parameter file) is invalid.
    """
    given = {}
    for p in table:
        try:
            given[p.name] = node.declare_parameter(p.name, p.default_value(sizes), descriptor(p)).value
        except InvalidParameterValueException as exc:
            # rclpy applies the descriptor's range first: say it as the table says it
            found = re.match(r"Invalid parameter value \((.*)\) for parameter", str(exc.args[0]))
            got = f", got {found.group(1)}" if found else ""
            raise ParameterError(f"parameter {p.name!r} must be {p.constraint}{got}") from None
    return table.validate(given, sizes)


def given_parameters(node: Node) -> dict[str, Any]:
    """The values given to ``node`` at start (``-p``, parameter files), by name, declared
    or not; lists as lists. (rclpy keeps them in a private attribute, which public API
    does not expose before a parameter is declared; without it the result is empty.)"""
    overrides = getattr(node, "_parameter_overrides", {})
    out = {}
    for name, param in overrides.items():
        value = param.value if isinstance(param, Parameter) else param
        out[name] = value if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") else list(value)
    return out


def undeclared_overrides(node: Node) -> list[str]:
    """A warning for each parameter given to ``node`` (``-p``, a parameter file) that it
    does not declare, naming the closest declared one: ROS ignores them silently. Call it
    once every parameter is declared."""
    overrides = given_parameters(node)
    declared = list(node.get_parameters_by_prefix(""))
    out = []
    for name in sorted(overrides):
        if node.has_parameter(name):
            continue
        close = difflib.get_close_matches(name, declared, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else f" (see {node.get_name()} --help)"
        out.append(f"parameter {name!r} is not a parameter of this node and is ignored{hint}")
    return out


class NodeParameters:
    """The validated values of a node's table, kept valid on every set request.

    Args:
        on_change: called with the validated changes before they are accepted; it may
            raise :class:`ParameterError` (or another ``ConfigurationError``) to refuse them.
    """

    def __init__(
        self,
        node: Node,
        table: ParamTable,
        sizes: Sizes,
        on_change: Callable[[dict[str, Any]], None] | None = None,
    ):
        self.table = table
        self.sizes = dict(sizes)
        self._logger = node.get_logger()
        self.values = declare_table(node, table, sizes)
        self._on_change = on_change
        node.add_on_set_parameters_callback(self.on_set_parameters)
        for warning in undeclared_overrides(node):
            node.get_logger().warning(warning)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    @property
    def locked(self) -> bool:
        """The node's ``locked`` parameter (:data:`~flexlink_msgs_py.parameters.table.LOCKED`),
        False for a node without it."""
        return bool(self.values.get(LOCKED.name, False))

    def on_set_parameters(self, params: list[Parameter[Any]]) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in self.table}
        if not changes:
            return SetParametersResult(successful=True)
        if self.locked:
            text = f"{LOCKED_REASON}: refused {', '.join(f'{k}={v!r}' for k, v in changes.items())}"
            self._logger.warning(text)
            return SetParametersResult(successful=False, reason=LOCKED_REASON)
        try:
            validated = self.table.validate_update(changes, self.values, self.sizes)
            if self._on_change is not None:
                self._on_change(validated)
        except ConfigurationError as exc:  # the table's verdict, or the core's on the new values
            return SetParametersResult(successful=False, reason=str(exc))
        self.values.update(validated)
        for name, value in validated.items():  # who steers a running suite is on the record
            self._logger.info(f"parameter {name!r} set to {value!r} at run time")
        return SetParametersResult(successful=True)
