"""Every node a suite can run: its default name, its class, its table and its topology.

Plain data (no ROS import): the one map from a node to its class, used by the suite
wiring (:mod:`flexlink_control.suite.wiring`), ``scripts/switch_controller.py``, the docs
generator and the tests.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial
from typing import Any

from flexlink_control.laws import plugins
from flexlink_control.node import spec as controller_spec
from flexlink_estimation.node import spec as estimator_spec
from flexlink_msgs_py.bag import recorder_spec
from flexlink_msgs_py.parameters.table import ParamTable
from flexlink_msgs_py.topology import Topology
from flexlink_sim.node import spec as simulator_spec

__all__ = ["CONTROLLERS", "NODES", "ControllerInfo", "NodeInfo"]


@dataclass(frozen=True)
class NodeInfo:
    """A node of the suite.

    Attributes:
        node: its default node name (the launcher's, and the key of :data:`NODES`).
        module / cls: where its ``rclpy`` class lives (imported only to run it).
        table: its parameter table.
        topology: its topology from its parameter values and whether it runs on sim time.
    """

    node: str
    module: str
    cls: str
    table: ParamTable
    topology: Callable[[Mapping[str, Any], bool], Topology]

    @property
    def identity(self) -> dict[str, Any]:
        """Parameters the node needs to know what it is (a controller: its plugin's name)."""
        return {}


@dataclass(frozen=True)
class ControllerInfo(NodeInfo):
    """A controller: ``name`` is what experiments and ``--controller`` call it."""

    name: str = ""

    @property
    def inputs(self) -> frozenset[str]:
        return plugins.get(self.name).inputs

    @property
    def identity(self) -> dict[str, Any]:
        return {"controller": self.name}


def _controller(plugin: plugins.ControllerPlugin) -> ControllerInfo:
    return ControllerInfo(
        node=plugin.node,
        module=plugin.module,
        cls=plugin.cls,
        table=controller_spec.table(plugin.name),
        topology=partial(controller_spec.topology, plugin.name),
        name=plugin.name,
    )


#: every controller plugin that loaded (:mod:`flexlink_control.laws.plugins`), by name
CONTROLLERS: dict[str, ControllerInfo] = {name: _controller(p) for name, p in plugins.plugins().items()}

NODES: dict[str, NodeInfo] = {
    "recorder": NodeInfo(
        "recorder",
        "flexlink_msgs_py.bag.recorder_node",
        "RecorderNode",
        recorder_spec.PARAMETERS,
        recorder_spec.topology,
    ),
    **{c.node: c for c in CONTROLLERS.values()},
    "estimator": NodeInfo(
        "estimator",
        "flexlink_estimation.node.estimator_node",
        "EstimatorNode",
        estimator_spec.PARAMETERS,
        estimator_spec.topology,
    ),
    "simulator": NodeInfo(
        "simulator",
        "flexlink_sim.node.simulator_node",
        "SimulatorNode",
        simulator_spec.PARAMETERS,
        lambda values, sim_time: simulator_spec.topology(values),
    ),
}
