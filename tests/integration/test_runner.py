"""The one main() of every node: a configuration error is one line and exit 2; a bug is a
traceback and a non-zero exit, never disguised as a configuration error."""

from __future__ import annotations

import subprocess
import sys

import pytest

from flexlink_control.registry import NODES

PROGRAM = """
import sys
from flexlink_msgs_py.runner import run_node
from flexlink_msgs_py.param_table import ParameterError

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
    "node", ["simulator", "estimator", "inverse_dynamics_controller", "force_controller"]
)
def test_each_node_refuses_a_bad_parameter_with_one_line(node):
    info = NODES[node]
    out = subprocess.run(
        [sys.executable, "-m", info.module, "--ros-args", "-p", "preset:=deluca", "-p", "mode:=fast"],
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
