"""Every node's parameters are its table: each row's descriptor (description, units,
read-only, constraint) is what ``ros2 param describe`` shows, and a set is judged by the
same row (refused with the reason and never applied)."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest
from rclpy.parameter import Parameter

from flexlink_control.suite.registry import NODES
from flexlink_sim.node.robot_parameters import FIRST


def make(ros, node: str, tmp_path: Path, **extra: object):
    info = NODES[node]
    params: dict[str, object] = {"preset": "deluca", **info.identity, **extra}
    if node == "recorder":
        params = {"bag": str(tmp_path / "bag")}
    return ros.add(getattr(importlib.import_module(info.module), info.cls), params)


@pytest.mark.parametrize("node", list(NODES))
def test_every_row_is_declared_with_its_descriptor(ros, tmp_path, node):
    n = make(ros, node, tmp_path)
    for row in NODES[node].table:
        d = n.describe_parameter(row.name)
        assert d.description.startswith(row.description), row.name
        if row.units:
            assert d.description.endswith(f"[{row.units}]"), row.name
        assert d.read_only is (not row.dynamic), row.name
        assert d.additional_constraints == row.constraint, row.name
    if node == "recorder":
        n.close()


@pytest.mark.parametrize(
    ("node", "name", "bad", "reason", "good"),
    [
        ("inverse_dynamics_controller", "setpoint", [1.0, float("nan")], "must be finite", [0.1, 0.2]),
        # a closed range is in the ROS descriptor too: rclpy refuses it first, in its words
        ("force_controller", "ik_iterations", 5000, r"out of range\. Min: 1, Max: 1000", 20),
        ("inverse_dynamics_controller", "kp", [1.0], "must have 2 entries", [3.0, 4.0]),
        ("sliding_mode_controller", "boundary", "smooth", "one of sign, sat, tanh", "tanh"),
        ("force_controller", "force_setpoint", -1.0, ">= 0", 0.8),
    ],
)
def test_a_bad_set_is_refused_with_the_reason_and_a_good_one_applied(
    ros, tmp_path, node, name, bad, reason, good
):
    n = make(ros, node, tmp_path)
    before = n.get_parameter(name).value
    (result,) = n.set_parameters([Parameter(name, value=bad)])
    assert not result.successful
    assert re.search(reason, result.reason), result.reason
    assert n.get_parameter(name).value == before
    assert n.params[name] == (list(before) if isinstance(before, list | tuple) else before)
    (result,) = n.set_parameters([Parameter(name, value=good)])
    assert result.successful, result.reason
    assert n.params[name] == good


def test_read_only_rows_cannot_be_set(ros, tmp_path):
    n = make(ros, "estimator", tmp_path)
    for name in (*FIRST, "r_position", "measurements"):
        (result,) = n.set_parameters([Parameter(name, value=n.get_parameter(name).value)])
        assert not result.successful
        assert "read-only" in result.reason


def test_a_new_gain_reaches_the_law(ros, tmp_path):
    n = make(ros, "inverse_dynamics_controller", tmp_path)
    (result,) = n.set_parameters([Parameter("kd", value=[2.0, 3.0])])
    assert result.successful
    assert list(n.law.gains.kd) == [2.0, 3.0]
    assert list(n.law.gains.kp) == [10.5, 15.5]


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_the_safety_envelope_is_fixed_at_launch_and_set_points_are_not(ros, tmp_path, mode):
    """What an adversary tried from another process: ``command_timeout=60`` (the watchdog
    off in practice) and ``max_effort=1e308`` (saturation gone) on the simulator, and the
    controller's saturation. Over the parameter services, from a node of its own, every
    one is refused as read-only and nothing changes; a set-point may still be steered."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.node import Node

    sim = make(ros, "simulator", tmp_path, mode=mode)
    ctl = make(ros, "inverse_dynamics_controller", tmp_path, mode=mode)
    intruder = ros.add(lambda **kw: Node("intruder", **kw))

    def set_remotely(node: str, name: str, value: object):
        client = intruder.create_client(SetParameters, f"/{node}/set_parameters")
        ros.spin_until(client.service_is_ready, 10.0, f"{node}'s parameter service")
        future = client.call_async(
            SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        )
        ros.spin_until(future.done, 10.0, f"the answer of {node}")
        (result,) = future.result().results
        return result

    for node, name, value in [
        ("simulator", "command_timeout", 60.0),
        ("simulator", "max_effort", [1e308, 1e308]),
        ("inverse_dynamics_controller", "max_effort", [1e308, 1e308]),
    ]:
        before = (sim if node == "simulator" else ctl).params[name]
        result = set_remotely(node, name, value)
        assert not result.successful, (node, name)
        assert "read-only" in result.reason, result.reason
        assert (sim if node == "simulator" else ctl).params[name] == before
    assert sim.realtime.command_timeout == 0.05
    assert list(sim.config.max_effort) == [100.0, 100.0]
    assert set_remotely("inverse_dynamics_controller", "setpoint", [0.1, 0.2]).successful
    assert ctl.params["setpoint"] == [0.1, 0.2]


@pytest.mark.parametrize("node", ["simulator", "inverse_dynamics_controller"])
def test_a_max_effort_above_the_actuator_limit_is_refused_at_start(ros, tmp_path, node):
    from flexlink_msgs_py.parameters.table import ParameterError

    with pytest.raises(ParameterError, match=r"actuator_limit \(joint 1: 200 > 100 N m\)"):
        make(ros, node, tmp_path, max_effort=[200.0, 1.0])
