"""The robot of every node that holds a model: from ``preset``, or from the ``robot.*``
parameters of a robot file given with ``--params-file``; declared once, loaded here.

Kept apart from the pure core: it talks to a node (only through the node passed in, so
the model modules stay free of ROS).
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor

from flexlink_msgs_py.parameters.on_node import declare_table, given_parameters
from flexlink_msgs_py.parameters.table import ParamTable
from flexlink_sim.compiled.dynamics import KERNELS, attach
from flexlink_sim.model.dynamics import ArmModel, NonPhysicalModelWarning, build_model
from flexlink_sim.model.params import (
    PresetError,
    RobotParams,
    params_from_mapping,
    preset_mapping,
    robot_keys,
)

__all__ = ["FIRST", "ROBOT_PREFIX", "declare_model", "robot_source"]


#: declared first, before the rest of a node's table: the arm's sizes come from the preset
FIRST = ("preset", "mode")
#: the prefix of the robot parameters in a parameter file (``robot:`` block, as presets are written)
ROBOT_PREFIX = "robot."
#: ``source`` of the robot parameters given to a node (in error messages)
GIVEN = "robot.* parameters given to the node"


def robot_source(given: Mapping[str, Any]) -> tuple[dict[str, Any] | None, str | None]:
    """Which robot the parameters ``given`` to a node (by name) ask for: the ``robot.*``
    keys (prefix removed) or None, and the ``preset`` or None (an empty one, as
    ``ros2 param dump`` writes for a node that had a robot file, is none).

    Raises:
        PresetError: both were given and the ``robot.*`` keys are not the preset's own
            (a dump of a node started with a preset has both, and agrees with itself).
    """
    robot = {k[len(ROBOT_PREFIX) :]: v for k, v in given.items() if k.startswith(ROBOT_PREFIX)}
    preset = str(given["preset"]) if given.get("preset") not in (None, "") else None
    if robot and preset is not None:
        try:
            own, source = preset_mapping(preset)
            own.setdefault("name", Path(source).stem)  # as declared (:func:`_declare_robot`)
        except PresetError:
            own = None
        if own is None or _normalised(own) != _normalised(robot):
            raise PresetError(
                f"the robot is given twice: preset {preset!r} and {len(robot)} robot.* parameters "
                f"(robot.name {robot.get('name', '(none)')!r}; a robot file's robot: block) that "
                "are not that preset's; give one of them"
            )
        return None, preset
    return (robot or None), preset


def declare_model(
    node: Any, table: ParamTable, report_warnings: bool = False, kernels: tuple[str, ...] = KERNELS
) -> tuple[ArmModel, str, str]:
    """Declare ``preset`` and ``mode`` of a node's ``table`` on ``node`` (an rclpy Node) and
    the robot's ``robot.*`` parameters (read-only, so ``ros2 param dump`` gives a robot
    file back); return the model, the compiled ``kernels`` it uses attached and warm
    (:data:`flexlink_sim.compiled.dynamics.KERNELS`), the timing mode, and where the robot came from
    (``robot 'arm3', 3 links, from …``: the node logs it once all its parameters are
    valid). The rest of the table is declared with the model's sizes
    (:class:`~flexlink_msgs_py.parameters.on_node.NodeParameters`).

    The robot comes from the ``robot.*`` parameters when the node was given them (a robot
    file with ``--params-file``), else from ``preset``. Both is an error, unless the
    ``robot.*`` keys are the preset's own (:func:`robot_source`).

    A non-physical model (the book's M) is logged as a warning when ``report_warnings``
    (the simulator does it); other nodes load it silently, the simulator having said so.
    """
    given = given_parameters(node)
    robot, explicit = robot_source(given)
    first_table = table.select(*FIRST)
    if robot is not None:  # ``preset`` reads empty: it is not where the robot came from
        rows = (dataclasses.replace(p, default="") if p.name == "preset" else p for p in first_table)
        first_table = ParamTable(first_table.node, tuple(rows))
    first = declare_table(node, first_table, {})
    if robot is None:
        robot, source = preset_mapping(first["preset"])
        params = params_from_mapping(robot, source)
        origin = f"preset {first['preset']!r}" + ("" if explicit is not None else " (the default)")
        if any(name.startswith(ROBOT_PREFIX) for name in given):
            origin += " (the robot.* parameters given agree with it)"
    else:
        params = params_from_mapping(robot, GIVEN, default_name="custom")
        origin = f"its robot.* parameters ({len(robot)} keys)"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonPhysicalModelWarning)
        model = build_model(params)
    if report_warnings:
        for w in caught:
            node.get_logger().warning(str(w.message))
    _declare_robot(node, robot, params)
    attach(model, *kernels)  # now rather than on the first step
    return model, first["mode"], f"robot {params.name!r}, {params.n_links} links, from {origin}"


def _declare_robot(node: Any, robot: Mapping[str, Any], params: RobotParams) -> None:
    meaning = robot_keys()
    values = dict(robot)
    values.setdefault("name", params.name)
    for key, value in values.items():
        d = ParameterDescriptor(
            name=ROBOT_PREFIX + key,
            description=f"robot: {meaning.get(key, '')} (the robot's parameters are read at start)",
            read_only=True,
            dynamic_typing=True,
        )
        node.declare_parameter(ROBOT_PREFIX + key, _ros_value(value), d)


def _normalised(robot: Mapping[str, Any]) -> dict[str, Any]:
    return {k: _ros_value(list(v) if isinstance(v, (list, tuple)) else v) for k, v in robot.items()}


def _ros_value(value: Any) -> Any:
    """A YAML value as a ROS parameter value: a list of numbers is all float unless all int."""
    if isinstance(value, list) and any(isinstance(v, float) for v in value):
        return [float(v) for v in value]
    return value
