"""The ``preset`` parameter of every node that holds a model: declared once, loaded here.

Kept apart from the pure core: it talks to a node (only through the node passed in, so
the model modules stay free of ROS).
"""

from __future__ import annotations

import warnings
from typing import Any

from flexlink_msgs_py.ros_parameters import as_str, declare

from .model import ArmModel, NonPhysicalModelWarning, build_model
from .params import load_preset

__all__ = ["declare_model"]


def declare_model(node: Any, description: str, report_warnings: bool = False) -> ArmModel:
    """Declare ``preset`` on ``node`` (an rclpy Node) and build its model.

    A non-physical model (the book's M) is logged as a warning when ``report_warnings``
    (the simulator does it); other nodes load it silently, the simulator having said so.
    """
    preset = as_str("preset", declare(node, "preset", "deluca", description))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonPhysicalModelWarning)
        model = build_model(load_preset(preset))
    if report_warnings:
        for w in caught:
            node.get_logger().warning(str(w.message))
    return model
