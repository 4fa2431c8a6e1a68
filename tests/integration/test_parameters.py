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


def make(ros, node: str, tmp_path: Path):
    info = NODES[node]
    params: dict[str, object] = {"preset": "deluca", **info.identity}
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
        ("simulator", "max_effort", [1.0, -1.0], r"'max_effort\[1\]' must be > 0", [5.0, 5.0]),
        # a closed range is in the ROS descriptor too: rclpy refuses it first, in its words
        ("simulator", "command_timeout", 100.0, "out of range Min: 0.0001, Max: 60.0", 0.2),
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
