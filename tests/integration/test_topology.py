"""Each node subscribes and publishes exactly what its pure topology function says, in
each configuration: the launcher's lockstep counts are derived from those functions, so a
node that gained a subscription without its function would silently stall a start."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import pytest

from flexlink_control.suite.registry import CONTROLLERS, NODES

#: what every rclpy node (or lifecycle node) holds besides its own topics
INFRASTRUCTURE = {"/rosout", "/parameter_events"}


def _own(names: list[str]) -> list[str]:
    return sorted(n for n in names if n not in INFRASTRUCTURE and not n.endswith("/transition_event"))


def _resolved(topics: tuple[str, ...]) -> list[str]:
    return sorted(t if t.startswith("/") else f"/{t}" for t in topics)


CASES: list[tuple[str, dict[str, Any]]] = [
    ("simulator", {"mode": "lockstep"}),
    ("simulator", {"mode": "realtime"}),
    ("estimator", {"measurements": "joints"}),
    ("estimator", {"measurements": "joints+strain", "use_sim_time": True, "mode": "lockstep"}),
    ("recorder", {"topics": ["joint_states", "/clock", "state_estimate"], "use_sim_time": True}),
    *[
        (info.node, {"controller": info.name, "state_source": source, "use_sim_time": sim_time})
        for info in CONTROLLERS.values()
        for source, sim_time in (("truth", False), ("estimate", True))
    ],
]


@pytest.mark.parametrize(("node", "params"), CASES, ids=[f"{n}-{i}" for i, (n, _) in enumerate(CASES)])
def test_a_nodes_entities_are_its_topology(ros, tmp_path: Path, node: str, params: dict[str, Any]):
    info = NODES[node]
    params = dict(params)
    if node == "recorder":
        params["bag"] = str(tmp_path / "bag")
    factory = getattr(importlib.import_module(info.module), info.cls)
    n = ros.add(factory, {"preset": "deluca", **params})
    sim_time = bool(params.get("use_sim_time", False))
    io = info.topology(params, sim_time)
    assert _own([s.topic_name for s in n.subscriptions]) == _resolved(io.subscriptions)
    assert _own([p.topic_name for p in n.publishers]) == _resolved(io.publishes)
    if node == "recorder":
        n.close()


@pytest.mark.parametrize("lockstep", [False, True], ids=["realtime", "lockstep"])
def test_commands_are_kept_for_a_reader_that_stalls(ros, tmp_path: Path, lockstep: bool):
    """The QoS that keeps every command in a bag (docs/reliability.md): in real time the
    controllers' command writers keep the last 1000 (keep-last 10 lost one of 120 001 in
    240 s at 500 Hz) and the recorder's readers of commands keep all; in lockstep both keep all."""
    from rclpy.qos import HistoryPolicy, ReliabilityPolicy

    from flexlink_msgs_py import topics

    mode = {"mode": "lockstep", "use_sim_time": True} if lockstep else {}
    info = CONTROLLERS["sliding_mode"]
    factory = getattr(importlib.import_module(NODES[info.node].module), NODES[info.node].cls)
    controller = ros.add(factory, {"preset": "deluca", "controller": info.name, **mode})
    recorder_info = NODES["recorder"]
    recorder_cls = getattr(importlib.import_module(recorder_info.module), recorder_info.cls)
    wanted = [topics.JOINT_COMMAND, topics.EFFORT_COMMANDS, topics.JOINT_REFERENCE]
    recorder = ros.add(recorder_cls, {"bag": str(tmp_path / "bag"), "topics": wanted, **mode})
    try:
        (writer,) = [p for p in controller.publishers if p.topic_name == f"/{topics.JOINT_COMMAND}"]
        assert writer.qos_profile.reliability == ReliabilityPolicy.RELIABLE
        if lockstep:
            assert writer.qos_profile.history == HistoryPolicy.KEEP_ALL
        else:
            assert writer.qos_profile.history == HistoryPolicy.KEEP_LAST
            assert writer.qos_profile.depth >= 1000
        for topic in wanted:
            (reader,) = [s for s in recorder.subscriptions if s.topic_name == f"/{topic}"]
            assert reader.qos_profile.reliability == ReliabilityPolicy.RELIABLE, topic
            assert reader.qos_profile.history == HistoryPolicy.KEEP_ALL, topic
    finally:
        recorder.close()
