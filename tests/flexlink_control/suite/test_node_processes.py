"""How --form processes starts a node (flexlink_control.suite.node_processes): forked with
the node's command line, environment, session and title, or exec'd where a fork is unsafe.

Each case runs in a fresh interpreter of its own: a pytest worker has threads, and is just
the process that must not fork."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from flexlink_control.suite.node_processes import process_title
from flexlink_msgs_py.runtime import proc_stats

pytestmark = pytest.mark.process  # tier (tests/conftest.py): the process boundary, signals

#: a node's module for the tests: main() reports what its process is, then does as told
PROBE = """
import json, os, sys, time
from flexlink_msgs_py.runtime import proc_stats

def main():
    out, what = sys.argv[-2], sys.argv[-1]
    report = {
        "argv": sys.argv,
        "probe_env": os.environ.get("PROBE"),
        "leader": os.getsid(0) == os.getpid(),
        "title": proc_stats.command_line(os.getpid()),
        "node": proc_stats.node_name(os.getpid()),
        "prepared": os.path.exists(out + ".prepared"),
    }
    with open(out, "w") as f:
        json.dump(report, f)
    if what == "sleep":
        time.sleep(60)
    if what == "raise":
        raise RuntimeError("the probe failed")
    if what == "exit-message":
        sys.exit("probe: refused")
    return 3

if __name__ == "__main__":  # exec'd: python -m probe_node
    sys.exit(main())
"""


def drive(tmp_path: Path, body: str) -> dict[str, object]:
    """Run ``body`` in a fresh interpreter that can import the probe; its JSON on stdout."""
    (tmp_path / "probe_node.py").write_text(PROBE)
    code = "import json, os, signal, subprocess, sys\n"
    code += "from flexlink_control.suite.node_processes import ForkedNode, can_fork, start_node\n"
    code += textwrap.dedent(body)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env, check=False
    )
    assert out.returncode == 0, out.stdout + out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


START = """
out = sys.argv[1] if len(sys.argv) > 1 else os.path.join({tmp!r}, "report.json")
env = {{**os.environ, "PROBE": "yes", "ROS_DOMAIN_ID": "57"}}
args = ["--ros-args", "-r", "__node:=probe", out, {what!r}]
def prepare():
    open(out + ".prepared", "w").close()
"""


def test_a_forked_node_runs_main_with_its_command_line_environment_session_and_title(tmp_path):
    got = drive(
        tmp_path,
        START.format(tmp=str(tmp_path), what="return")
        + """
assert can_fork()
proc = start_node("fork", "probe_node", args, env, prepare)
print(json.dumps({"forked": isinstance(proc, ForkedNode), "rc": proc.wait(30), "again": proc.poll()}))
""",
    )
    assert got == {"forked": True, "rc": 3, "again": 3}
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["argv"] == [
        "probe_node",
        "--ros-args",
        "-r",
        "__node:=probe",
        str(tmp_path / "report.json"),
        "return",
    ]
    assert report["probe_env"] == "yes"
    assert report["leader"]  # a session of its own, as Popen(start_new_session=True)
    assert report["prepared"]  # prepare() ran in the child, before main
    assert report["node"] == "probe"  # bench.py and soak.py find it by its title
    assert report["title"][:4] == ["ROS_DOMAIN_ID=57", Path(sys.executable).name, "-m", "probe_node"]


def test_a_signal_ends_a_forked_node_as_it_ends_a_popen(tmp_path):
    got = drive(
        tmp_path,
        START.format(tmp=str(tmp_path), what="sleep")
        + """
import time
proc = start_node("fork", "probe_node", args, env, prepare)
while not os.path.exists(out):
    time.sleep(0.01)
try:
    proc.wait(timeout=0.2)
    timed_out = False
except subprocess.TimeoutExpired:
    timed_out = True
proc.terminate()
print(json.dumps({"timed_out": timed_out, "rc": proc.wait(30)}))
""",
    )
    assert got == {"timed_out": True, "rc": -15}


@pytest.mark.parametrize(
    ("what", "rc", "stderr"),
    [("raise", 1, "RuntimeError: the probe failed"), ("exit-message", 1, "probe: refused")],
)
def test_a_forked_node_that_fails_says_why_and_exits_as_an_interpreter_would(tmp_path, what, rc, stderr):
    got = drive(
        tmp_path,
        START.format(tmp=str(tmp_path), what=what)
        + """
r, w = os.pipe()
saved = os.dup(2)
os.dup2(w, 2)  # the child's stderr, as the launcher's children share its own
proc = start_node("fork", "probe_node", args, env, prepare)
code = proc.wait(30)
os.dup2(saved, 2)
os.close(w)
text = os.read(r, 65536).decode()
print(json.dumps({"rc": code, "stderr": text}))
""",
    )
    assert got["rc"] == rc
    assert stderr in str(got["stderr"])


def test_a_process_that_has_joined_a_domain_starts_exec_d_nodes(tmp_path):
    """Fast DDS's threads (its shared-memory watchdog outlives the participant) could hold
    a lock a forked child needs: such a process does not fork."""
    got = drive(
        tmp_path,
        START.format(tmp=str(tmp_path), what="return")
        + """
import rclpy
before = can_fork()
rclpy.init()
node = rclpy.create_node("joined")
node.destroy_node()
rclpy.shutdown()
proc = start_node("fork", "probe_node", args, env, prepare)
popen = isinstance(proc, subprocess.Popen)
print(json.dumps({"before": before, "after": can_fork(), "popen": popen, "rc": proc.wait(60)}))
""",
    )
    assert got == {"before": True, "after": False, "popen": True, "rc": 3}
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["argv"][0].endswith("probe_node.py")  # python -m probe_node: a new interpreter
    assert report["probe_env"] == "yes"


@pytest.mark.unit
def test_the_title_is_the_command_that_would_have_run_with_its_domain(tmp_path):
    python = Path(sys.executable).name
    title = process_title(
        "flexlink_sim.node.simulator_node", ["--ros-args", "-r", "__node:=sim"], {"ROS_DOMAIN_ID": "3"}
    )
    assert title == f"ROS_DOMAIN_ID=3 {python} -m flexlink_sim.node.simulator_node --ros-args -r __node:=sim"
    assert process_title("m", ["a b"], {}) == f"{python} -m m 'a b'"
    assert proc_stats.command_line(2**22 + 12345) is None  # no such process
