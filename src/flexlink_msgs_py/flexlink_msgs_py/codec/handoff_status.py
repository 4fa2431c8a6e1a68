"""A controller's latched status on ``controller_handoff``, as data (pure: no ROS import).

:mod:`flexlink_msgs_py.codec.convert` turns it into a ``diagnostic_msgs/DiagnosticStatus`` and
back; :class:`flexlink_control.node.handover.HandoverLedger` reasons on it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ControllerStatus"]


@dataclass(frozen=True)
class ControllerStatus:
    """A controller's latched status: its node name, whether it is active, the last state
    stamp it answered [ns] (−1: none yet), and the controller plugin it hosts ('' from a
    node that does not say: the recorder and report then name the node)."""

    name: str
    active: bool
    last_answered_ns: int
    controller: str = ""
