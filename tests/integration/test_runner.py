"""The one main() of every node: a configuration error is one line and exit 2; a bug is a
traceback and a non-zero exit, never disguised as a configuration error."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from flexlink_control.suite.registry import NODES, ControllerInfo


def node_command(node: str) -> list[str]:
    """The node as the launcher runs it: its module, and the parameters that say what it
    is (a controller: its plugin) first after ``--ros-args``."""
    info = NODES[node]
    identity = [arg for k, v in info.identity.items() for arg in ("-p", f"{k}:={v}")]
    return [sys.executable, "-m", info.module, "--ros-args", *identity]


def law_entry_point(node: str) -> list[str]:
    """A built-in controller by its own executable (``ros2 run flexlink_control <law>``)."""
    info = NODES[node]
    assert isinstance(info, ControllerInfo)
    return [str(Path(sys.executable).with_name(info.name)), "--ros-args"]


PROGRAM = """
import sys
from flexlink_msgs_py.runtime.runner import run_node
from flexlink_msgs_py.parameters.table import ParameterError

def make():
    raise {error}("{text}")

sys.exit(run_node(make, "probe", args=[]))
"""


def run(code: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120, check=False
    )


def test_a_configuration_error_is_one_line_and_exit_2():
    out = run(PROGRAM.format(error="ParameterError", text="parameter 'x' must be > 0"))
    assert out.returncode == 2
    assert out.stderr.strip() == "probe: parameter 'x' must be > 0"


@pytest.mark.parametrize("error", ["ValueError", "KeyError", "TypeError"])
def test_a_bug_shows_its_traceback(error):
    out = run(PROGRAM.format(error=error, text="shapes (2,) and (3,) not aligned"))
    assert out.returncode not in (0, 2)
    assert "Traceback (most recent call last)" in out.stderr
    assert error in out.stderr


@pytest.mark.parametrize(
    ("node", "form"),
    [
        ("simulator", node_command),
        ("estimator", node_command),
        ("inverse_dynamics_controller", node_command),
        ("force_controller", node_command),
        ("inverse_dynamics_controller", law_entry_point),
        ("force_controller", law_entry_point),
    ],
)
def test_each_node_refuses_a_bad_parameter_with_one_line(node, form):
    out = subprocess.run(
        [*form(node), "-p", "preset:=deluca", "-p", "mode:=fast"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 2, out.stderr
    assert (
        out.stderr.strip()
        .splitlines()[-1]
        .endswith("parameter 'mode' must be one of realtime, lockstep, got 'fast'")
    )


@pytest.mark.parametrize("node", sorted(NODES))
def test_each_node_s_help_lists_its_parameters_and_exits_0(node):
    """``--help`` (before ``--ros-args``) prints every parameter of the node's table with
    its type and constraint, and starts nothing."""
    info = NODES[node]
    identity = [arg for k, v in info.identity.items() for arg in ("-p", f"{k}:={v}")]  # the plugin host's
    out = subprocess.run(
        [sys.executable, "-m", info.module, "--help", "--ros-args", *identity],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("usage: ")
    for param in info.table:
        assert f"  {param.name}" in out.stdout, param.name
        if param.constraint:
            assert param.constraint in out.stdout, param.name
    assert "[INFO]" not in out.stdout + out.stderr  # no node was made


@pytest.mark.parametrize("node", ["simulator", "estimator", "sliding_mode_controller", "recorder"])
def test_each_node_refuses_an_argument_outside_ros_args(node):
    out = subprocess.run(
        [sys.executable, "-m", NODES[node].module, "--rate", "500"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 2
    (line,) = out.stderr.strip().splitlines()
    assert "unknown argument '--rate'" in line
    assert "--ros-args" in line


@pytest.mark.parametrize(
    ("node", "param", "value", "rule"),
    [
        ("simulator", "rate_hz", "-5.0", "in [1, 20000], got -5.0"),
        ("sliding_mode_controller", "lockstep_command_subscribers", "-3", "in [0, 100], got -3"),
    ],
)
def test_a_value_outside_a_declared_range_is_one_line_and_exit_2(node, param, value, rule):
    """rclpy refuses a value outside the descriptor's range before the table sees it; the
    node says it the table's way, not with rclpy's 20-line traceback."""
    out = subprocess.run(
        [*node_command(node), "-p", f"{param}:={value}"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 2, out.stderr
    (line,) = out.stderr.strip().splitlines()
    assert line.endswith(f"parameter '{param}' must be {rule}")


def test_a_misspelled_parameter_is_warned_about_with_the_closest_name():
    """ROS ignores an override nobody declares; the node says so, and what was meant.
    The simulator runs 0.05 s alone (no controller) and ends by itself."""
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            NODES["simulator"].module,
            "--ros-args",
            "-p",
            "ratehz:=500.0",
            "-p",
            "zzz:=1",
            "-p",
            "duration:=0.05",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    log = out.stdout + out.stderr
    assert "parameter 'ratehz' is not a parameter of this node and is ignored; did you mean 'rate_hz'?" in log
    assert "parameter 'zzz' is not a parameter of this node and is ignored (see simulator --help)" in log
    assert "no commands received" in log  # not "latency p50 None µs"


def test_the_recorder_warns_about_a_misspelled_parameter_too(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", NODES["recorder"].module, "--ros-args", "-p", "storag:=mcap"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 2  # no bag given
    log = out.stdout + out.stderr
    assert "parameter 'storag' is not a parameter of this node and is ignored; did you mean 'storage'?" in log
    assert log.strip().splitlines()[-1].endswith("parameter 'bag' is required")
