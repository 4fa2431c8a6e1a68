"""The ``preset`` parameter of every node that holds a model: declared once, loaded here.

Kept apart from the pure core: it talks to a node (only through the node passed in, so
the model modules stay free of ROS).
"""

from __future__ import annotations

import warnings
from typing import Any

from flexlink_msgs_py.param_table import ParamTable
from flexlink_msgs_py.ros_parameters import declare_table

from .kernels import KERNELS
from .model import ArmModel, NonPhysicalModelWarning, build_model
from .params import load_preset

__all__ = ["FIRST", "declare_model"]


#: declared first, before the rest of a node's table: the arm's sizes come from the preset
FIRST = ("preset", "mode")


def declare_model(
    node: Any, table: ParamTable, report_warnings: bool = False, kernels: tuple[str, ...] = KERNELS
) -> tuple[ArmModel, str]:
    """Declare ``preset`` and ``mode`` of a node's ``table`` on ``node`` (an rclpy Node);
    return the model of the preset, the compiled ``kernels`` it uses attached and warm
    (:data:`flexlink_sim.kernels.KERNELS`), and the timing mode. The rest of the table is
    declared with the model's sizes (:class:`~flexlink_msgs_py.ros_parameters.NodeParameters`).

    A non-physical model (the book's M) is logged as a warning when ``report_warnings``
    (the simulator does it); other nodes load it silently, the simulator having said so.
    """
    first = declare_table(node, table.select(*FIRST), {})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonPhysicalModelWarning)
        model = build_model(load_preset(first["preset"]))
    if report_warnings:
        for w in caught:
            node.get_logger().warning(str(w.message))
    model.compile(*kernels)  # now rather than on the first step
    return model, first["mode"]
