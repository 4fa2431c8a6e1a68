"""Every node that holds a model takes its robot from ``preset`` or from the ``robot.*``
parameters of a robot file given with ``--params-file`` (the file used
to be ignored silently); which one won is logged, and both is an error."""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from flexlink_control.suite.registry import NODES

ROOT = Path(__file__).resolve().parents[2]
ARM3 = ROOT / "experiments" / "robots" / "arm3.yaml"
MODEL_NODES = [name for name, info in NODES.items() if "preset" in info.table]


def node_class(name: str) -> type:
    return getattr(importlib.import_module(NODES[name].module), NODES[name].cls)


def robot_block(path: Path) -> dict[str, object]:
    """``robot.*`` overrides as rclpy makes them from the file (YAML ints in a float list
    would be refused by ROS, so the shipped files have none)."""
    robot = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]["robot"]
    return {f"robot.{k}": v for k, v in robot.items()}


@pytest.mark.unit  # a fact of the node table: nothing starts
def test_only_the_recorder_holds_no_model():
    assert sorted(set(NODES) - set(MODEL_NODES)) == ["recorder"]


@pytest.mark.parametrize("node", MODEL_NODES)
def test_each_node_takes_the_robot_from_its_robot_parameters(ros, node):
    n = ros.add(node_class(node), {**robot_block(ARM3), "mode": "lockstep", **NODES[node].identity})
    assert n.model.n_links == 3
    assert n.model.params.modes_per_link == (2, 2, 1)
    assert n.get_parameter("robot.name").value == "arm3"
    assert n.get_parameter("preset").value == ""  # it is not where the robot came from


@pytest.mark.parametrize("node", MODEL_NODES)
def test_each_node_declares_the_robot_of_its_preset_read_only(ros, node):
    """So ``ros2 param dump`` of any node gives a robot file back."""
    n = ros.add(node_class(node), {"preset": "single", "mode": "lockstep", **NODES[node].identity})
    assert n.get_parameter("robot.name").value == "single"
    assert n.get_parameter("robot.link_length").value == [0.419]
    assert n.get_parameter("robot.modes_per_link").value == [2]
    assert n.describe_parameter("robot.link_length").read_only
    result = n.set_parameters([rclpy_parameter("robot.link_length", [0.3])])[0]
    assert not result.successful


def test_a_dump_of_a_node_started_with_a_preset_is_taken_back(ros):
    """``ros2 param dump`` of such a node has ``preset`` and the preset's robot.* keys:
    they agree, so it is no conflict; a dump of a node given a robot file has preset ''."""
    from flexlink_sim.model.params import preset_path

    agreeing = {**robot_block(preset_path("single")), "preset": "single", "mode": "lockstep"}
    n = ros.add(node_class("simulator"), agreeing)
    assert n.model.n_links == 1
    dumped = {**robot_block(ARM3), "preset": "", "mode": "lockstep"}
    n = ros.add(node_class("estimator"), dumped)
    assert n.model.n_links == 3


def rclpy_parameter(name: str, value: object) -> object:
    from rclpy.parameter import Parameter

    return Parameter(name, value=value)


def run_node(node: str, *ros_args: str) -> subprocess.CompletedProcess[str]:
    identity = [arg for k, v in NODES[node].identity.items() for arg in ("-p", f"{k}:={v}")]
    return subprocess.run(
        [sys.executable, "-m", NODES[node].module, "--ros-args", *identity, *ros_args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        cwd=ROOT,
    )


def test_the_simulator_runs_the_robot_file_given_with_params_file():
    """The command line of the issue: it used to simulate deluca."""
    out = run_node("simulator", "--params-file", str(ARM3), "-p", "duration:=0.05")
    assert out.returncode == 0, out.stderr
    log = out.stdout + out.stderr
    assert "robot 'arm3', 3 links, from its robot.* parameters (14 keys); realtime at 1000 Hz" in log
    assert "deluca" not in log
    assert "is not a parameter of this node" not in log


def test_the_default_preset_is_logged_as_the_default():
    out = run_node("simulator", "-p", "duration:=0.02")
    assert out.returncode == 0, out.stderr
    assert "robot 'deluca', 2 links, from preset 'deluca' (the default)" in out.stdout + out.stderr
    out = run_node("simulator", "-p", "preset:=single", "-p", "duration:=0.02")
    assert "robot 'single', 1 links, from preset 'single';" in out.stdout + out.stderr


@pytest.mark.parametrize("node", MODEL_NODES)
def test_a_robot_file_and_a_preset_together_is_one_line_and_exit_2(node):
    out = run_node(node, "--params-file", str(ARM3), "-p", "preset:=single")
    assert out.returncode == 2, out.stderr
    (line,) = out.stderr.strip().splitlines()
    assert line.endswith(
        ": the robot is given twice: preset 'single' and 14 robot.* parameters "
        "(robot.name 'arm3'; a robot file's robot: block) that are not that preset's; give one of them"
    )


def test_a_bad_robot_parameter_is_one_line_naming_it(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(ARM3.read_text().replace("modes_per_link: [2, 2, 1]", "modes_per_link: [2, 2]"))
    out = run_node("simulator", "--params-file", str(bad), "-p", "duration:=0.02")
    assert out.returncode == 2, out.stderr
    (line,) = out.stderr.strip().splitlines()
    assert line == (
        "simulator: robot.* parameters given to the node: robot.modes_per_link: "
        "must have 3 entries (one per link), got 2"
    )
