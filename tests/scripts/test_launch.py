"""scripts/launch.py: the suite as separate processes and in one process."""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml
from in_process import launch_here
from ros_harness import fresh_domain_id
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from flexlink_control.suite import wiring
from flexlink_msgs_py.bag.reader import read_run
from flexlink_msgs_py.runtime import proc_stats
from flexlink_sim.model.params import preset_path

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ("-m", "flexlink_control.cli.launch")
SEED = ROOT / "experiments" / "seed_5_2_5_1_inverse_dynamics.yaml"
REQUIRED = ["/joint_states", "/strain", "/sim/true_state", "/joint_command", "/clock"]
TYPESTORE = get_typestore(Stores.ROS2_KILTED)


def _domain() -> str:
    """The test's own domain (tests/conftest.py); a module fixture, set up before it, takes one."""
    return os.environ.get("ROS_DOMAIN_ID") or str(fresh_domain_id())


def launch(*args: str, timeout: float = 120.0, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, *LAUNCH, *args, "--domain-id", _domain()],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
        cwd=cwd,
    )


def bag_data(path: Path, namespace: str = "") -> dict[str, list[str]]:
    """Per topic, the messages' content in canonical form (deserialised), /diagnostics left out:
    it reports wall-clock figures. Raw bytes may differ in CDR end padding between the
    intra-process and inter-process paths, so content is compared, not bytes. Topics are
    keyed without the suite's ``namespace``, and node names in messages lose it too; a topic
    outside it fails the test."""
    out: dict[str, list[str]] = {}
    with Reader(path) as reader:
        for conn in reader.connections:
            assert conn.topic.startswith(namespace + "/"), (conn.topic, namespace)
            topic = conn.topic.removeprefix(namespace)
            if topic == "/diagnostics":
                continue
            out[topic] = [  # controller_handoff names its nodes fully qualified
                repr(TYPESTORE.deserialize_cdr(d, conn.msgtype)).replace(f"name='{namespace}/", "name='/")
                for _, _, d in reader.messages(connections=[conn])
            ]
    return out


@pytest.fixture(scope="module")
def multi_process_bag(tmp_path_factory) -> Path:
    bag = tmp_path_factory.mktemp("launch") / "bag"
    out = launch(str(SEED), "--lockstep", "--duration", "1", "--bag", str(bag), "--form", "processes")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "done in" in out.stdout
    return bag


def test_multi_process_run_writes_an_mcap_bag_with_the_required_topics(multi_process_bag):
    assert (multi_process_bag / "metadata.yaml").is_file()
    assert any(p.suffix == ".mcap" for p in multi_process_bag.iterdir())
    data = bag_data(multi_process_bag)
    for topic in REQUIRED:
        assert topic in data, sorted(data)
    assert len(data["/joint_states"]) == 1001
    assert len(data["/clock"]) == 1001
    assert len(data["/joint_command"]) == 1001  # the last step is answered too


def test_repeated_and_host_runs_give_the_same_data(multi_process_bag, tmp_path):
    """The same suite forked (the fixture's), exec'd (a new interpreter per node) and in the
    host: the same bag."""
    again, inproc = tmp_path / "again", tmp_path / "inproc"
    out = launch(
        str(SEED),
        "--lockstep",
        "--duration",
        "1",
        "--bag",
        str(again),
        "--form",
        "processes",
        "--start",
        "exec",
    )
    assert out.returncode == 0, out.stderr
    out = launch(str(SEED), "--lockstep", "--duration", "1", "--bag", str(inproc), "--form", "host")
    assert out.returncode == 0, out.stderr
    reference = bag_data(multi_process_bag)
    assert bag_data(again) == reference
    assert bag_data(inproc) == reference


@pytest.mark.unit  # nothing starts: launch.main in this process
def test_bad_experiment_files_are_clear_errors(tmp_path, capfd):
    bad = tmp_path / "bad.yaml"
    bad.write_text(SEED.read_text().replace("setpoint:", "set_point:"))
    out = launch_here(capfd, str(bad), "--lockstep")
    assert out.returncode == 2
    assert "experiment.set_point: unknown key" in out.stderr
    assert "Traceback" not in out.stderr
    missing = launch_here(capfd, str(tmp_path / "absent.yaml"))
    assert missing.returncode == 2
    assert "no such file" in missing.stderr


@pytest.mark.parametrize(
    ("content", "line"),
    [
        (
            lambda text: text.replace("rate_hz: 1000.0", "rate_hz: abc"),
            "experiment.rate_hz: must be a number, got 'abc'",
        ),
        (lambda text: text.replace("  setpoint: [1.0, 1.4]", "  setpoint: [1.0, 1.4"), ": line 11, column "),
        (lambda text: text.encode() + b"\xff\xfe", "not a text file (byte "),
        (None, "is a directory, not a file"),
    ],
    ids=["type", "yaml", "binary", "directory"],
)
@pytest.mark.unit  # nothing starts: launch.main in this process
def test_an_experiment_file_s_error_is_one_line_in_plain_words(tmp_path, capfd, content, line):
    """Before: ``expected (<class 'int'>, <class 'float'>), got 'abc'``, 5-8 lines of a YAML
    error, a UnicodeDecodeError or IsADirectoryError traceback."""
    bad = tmp_path / "bad.yaml"
    if content is None:
        bad.mkdir()
    else:
        made = content(SEED.read_text())
        bad.write_bytes(made) if isinstance(made, bytes) else bad.write_text(made)
    out = launch_here(capfd, str(bad), "--lockstep")
    assert out.returncode == 2, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert line in out.stderr
    assert out.stderr.startswith(f"launch: {bad}")


@pytest.mark.parametrize("form", [("--form", "processes"), ("--form", "host")], ids=["processes", "host"])
def test_a_relative_robot_file_resolves_against_the_experiment_file(tmp_path, form):
    """``preset: ../robots/arm.yaml`` is the file beside the experiment's folder, whatever
    the current directory; a missing one is one line and exit 2 before anything starts."""
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "arm.yaml").write_text(preset_path("book").read_text())
    (tmp_path / "experiments").mkdir()
    exp = tmp_path / "experiments" / "arm.yaml"
    exp.write_text(SEED.read_text().replace("preset: book", "preset: ../robots/arm.yaml"))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = launch(str(exp), "--lockstep", "--duration", "0.2", *form, cwd=elsewhere)
    assert out.returncode == 0, out.stderr
    missing = tmp_path / "experiments" / "missing.yaml"
    missing.write_text(SEED.read_text().replace("preset: book", "preset: ../robots/absent.yaml"))
    out = launch(str(missing), "--lockstep", "--duration", "0.2", *form, cwd=elsewhere)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "experiment.preset" in lines[0]
    assert str(tmp_path / "robots" / "absent.yaml") in lines[0]
    assert "no such preset or file" in lines[0]
    assert "launch:" not in out.stdout  # nothing was started


def _children_of_launch(marker: str, domain: str | None = None) -> list[int]:
    """Processes whose command line has ``marker``, started in this test's ROS domain
    (``domain``, default: the test's own, tests/conftest.py): those of a test running
    beside it on another pytest-xdist worker are not this test's. An exec'd node has the
    domain in its environment; a forked one (node_processes) in its process title."""
    wanted = f"ROS_DOMAIN_ID={domain or os.environ['ROS_DOMAIN_ID']}"
    pids = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                environ = (proc / "environ").read_bytes().decode(errors="replace").split("\0")
            except OSError:
                continue
            argv = proc_stats.command_line(int(proc.name)) or []
            if any(marker in a for a in argv) and (wanted in environ or wanted in argv):
                pids.append(int(proc.name))
    return pids


@pytest.mark.parametrize("form", ["processes", "host"])
def test_a_node_failing_at_start_stops_the_suite_with_a_nonzero_exit(tmp_path, form):
    # a value only the node's core refuses (what a table refuses, launch.py refuses before
    # anything starts: test_a_bad_table_value_is_refused_before_anything_starts)
    bad = tmp_path / "bad_parameter.yaml"
    bad.write_text(
        SEED.read_text() + "  simulator:\n    contact_enabled: true\n    contact_normal: [0.0, 0.0]\n"
    )
    out = launch(str(bad), "--lockstep", "--duration", "1", "--bag", str(tmp_path / "bag"), "--form", form)
    assert "contact normal must be a finite non-zero 2-vector" in out.stderr
    assert "Traceback" not in out.stderr
    if form == "processes":
        assert out.returncode == 1, out.stderr
        assert "exited with 2" in out.stderr
    else:  # the host's node: one line, exit 2, as a node of its own would
        assert out.returncode == 2, out.stderr
        assert "launch: simulator: " in out.stderr
    assert _children_of_launch("flexlink_launch_") == []


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_ctrl_c_stops_every_child_and_closes_the_bag(tmp_path, mode):
    """Once the recorder reports recording /joint_states, Ctrl-C must leave a closed,
    readable bag and no child process, and end the run there: in lockstep the host's
    last delivery used to run the rest of the run (every step to the 600 s) first."""
    bag = tmp_path / "bag"
    proc = subprocess.Popen(
        [
            sys.executable,
            *LAUNCH,
            str(SEED),
            *(["--lockstep"] if mode == "lockstep" else []),
            "--duration",
            "600",
            "--bag",
            str(bag),
            "--domain-id",
            os.environ["ROS_DOMAIN_ID"],  # the test's own: _children_of_launch looks there
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        # as at a terminal: a shell without job control runs background jobs (such as a
        # CI script started with &) with SIGINT ignored, and children inherit that
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 60
        while not any("recording /joint_states" in line for line in lines):
            assert time.monotonic() < deadline, "".join(lines)
            assert proc.poll() is None, "".join(lines)
            time.sleep(0.05)
        time.sleep(0.5)  # record for a while
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
    finally:  # a 600 s real-time suite left running would load every later test
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=30)
    reader.join(timeout=10)
    assert proc.returncode == 130, "".join(lines)
    assert _children_of_launch("flexlink_launch_") == []
    data = bag_data(bag)
    assert len(data["/joint_states"]) > 100
    assert len(data["/joint_states"]) < 600_001 // 2  # stopped where it was: not run to the end


def test_kalman_experiment_runs_the_estimator_in_both_forms_with_the_same_data(tmp_path):
    """§5.3.4.1 on Kalman estimates: four nodes in lockstep; processes and one process agree."""
    kf = ROOT / "experiments" / "seed_5_3_4_1_inverse_dynamics_kf.yaml"
    procs, inproc = tmp_path / "procs", tmp_path / "inproc"
    out = launch(str(kf), "--lockstep", "--duration", "0.5", "--bag", str(procs), "--form", "processes")
    assert out.returncode == 0, out.stdout + out.stderr
    out = launch(str(kf), "--lockstep", "--duration", "0.5", "--bag", str(inproc), "--form", "host")
    assert out.returncode == 0, out.stdout + out.stderr
    data = bag_data(procs)
    for topic in ("/state_estimate", "/vibration_modes", "/state_covariance"):
        assert len(data[topic]) == 501, topic
    assert len(data["/joint_command"]) == 501
    assert bag_data(inproc) == data


def _fifo_allowed() -> bool:
    import os

    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    except PermissionError:
        return False
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return True


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--sched-fifo", "200"], "--sched-fifo must be in 1..99"),
        (["--namespace", "arm1"], "--namespace 'arm1': Invalid namespace: namespace must be absolute"),
        (["--namespace", "/arm-1"], "must not contain characters other than alphanumerics"),
    ],
)
@pytest.mark.unit  # nothing starts: launch.main in this process
def test_a_bad_option_is_refused_before_anything_starts(option, message, capfd):
    out = launch_here(capfd, str(SEED), *option, "--duration", "0.1")
    assert out.returncode == 2
    assert message in out.stderr
    assert "Traceback" not in out.stderr
    assert "launch: seed" not in out.stdout  # nothing was started


@pytest.mark.realtime
@pytest.mark.skipif(not _fifo_allowed(), reason="this user may not use SCHED_FIFO (no root/CAP_SYS_NICE)")
@pytest.mark.parametrize("form", [["--form", "processes"], ["--form", "host"]])
def test_sched_fifo_runs_every_node_under_the_real_time_policy(form):
    """Every node process (or, in the host, its loop thread: the launcher's main thread) runs
    under SCHED_FIFO: the policy field of /proc/<pid>/stat, read while the suite runs."""
    proc = subprocess.Popen(
        [sys.executable, *LAUNCH, str(SEED), "--sched-fifo", "10", "--duration", "3", *form,
         "--domain-id", str(fresh_domain_id())],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        policies: dict[int, int] = {}
        deadline = time.monotonic() + 60
        while proc.poll() is None and time.monotonic() < deadline:
            for pid in [proc.pid, *proc_stats.children(proc.pid)]:
                try:
                    policies[pid] = int((Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split())[38])
                except (OSError, IndexError, ValueError):
                    continue
            time.sleep(0.2)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, out
    nodes = [pid for pid in policies if pid != proc.pid] if "processes" in form else [proc.pid]
    assert nodes, "no node process was seen"
    assert all(policies[pid] == 1 for pid in nodes), policies  # 1 = SCHED_FIFO


@pytest.mark.parametrize("apart", ["domains", "namespaces"])
def test_two_suites_at_once_do_not_cross_talk(multi_process_bag, tmp_path, apart):
    """The seed's run beside a deluca run, at the same time, on one machine, each in its own
    ROS_DOMAIN_ID, or both in one domain under their own namespaces (the seed's in one
    process, deluca's as processes): the seed's bag equals the one recorded alone (lockstep
    is deterministic, so one foreign message would show), and deluca's holds exactly its
    own 1001 steps. Under namespaces every topic, /clock and /diagnostics included, is
    inside the suite's namespace, and every diagnostic comes from the suite's own nodes."""
    other = ROOT / "experiments" / "deluca_energy.yaml"
    shared = fresh_domain_id()
    suites = {"seed": (SEED, ["--form", "host"]), "deluca": (other, [])}
    runs = []
    for name, (experiment, extra) in suites.items():
        cmd = [sys.executable, *LAUNCH, str(experiment), "--lockstep", "--duration", "1"]
        cmd += ["--bag", str(tmp_path / name), *extra]
        if apart == "domains":
            cmd += ["--domain-id", str(fresh_domain_id())]
        else:
            cmd += ["--domain-id", str(shared), "--namespace", f"/{name}"]
        runs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
    for proc in runs:
        out, _ = proc.communicate(timeout=180)
        assert proc.returncode == 0, out
    ns = {name: (f"/{name}" if apart == "namespaces" else "") for name in suites}
    seed = bag_data(tmp_path / "seed", ns["seed"])
    assert seed == bag_data(multi_process_bag)
    deluca = bag_data(tmp_path / "deluca", ns["deluca"])
    assert len(deluca["/joint_states"]) == 1001  # a leak from the other suite would add 1001
    assert len(deluca["/clock"]) == 1001
    assert len(deluca["/joint_command"]) == 1001
    assert deluca != seed
    if apart == "namespaces":
        for name in suites:
            with Reader(tmp_path / name) as reader:
                diag = [c for c in reader.connections if c.topic == f"/{name}/diagnostics"]
                assert diag, [c.topic for c in reader.connections]
                sources = {
                    status.name
                    for _, _, raw in reader.messages(connections=diag)
                    for status in TYPESTORE.deserialize_cdr(raw, diag[0].msgtype).status
                }
            assert sources
            assert all(s.startswith(f"/{name}/") for s in sources), sources
        run = read_run(tmp_path / "deluca")  # what report.py reads, namespace or not
        assert run.experiment["namespace"] == "/deluca"
        assert len(run.command_t) == 1001
        assert {"/clock", "/diagnostics"} <= set(run.topics)
        assert run.diagnostics


def test_a_suite_split_over_two_launchers_records_every_step(tmp_path):
    """The two-machine recipe on one host: one launcher with the simulator and the
    recorder, another with the estimator and the controllers, in one domain. Lockstep
    closes the loop through both: every step is on the bag. Before the simulator re-sent
    unanswered steps, 3 of 6 such runs stalled at step 0. The control side ends on SIGINT
    with exit 0.
    """
    chain = ROOT / "experiments" / "seed_5_3_4_2_sliding_mode.yaml"
    domain = str(fresh_domain_id())
    base = [sys.executable, *LAUNCH, str(chain), "--lockstep", "--duration", "0.5", "--domain-id", domain]
    base += ["--bag", str(tmp_path / "bag")]  # both sides: the controllers wait for the recorder's readers
    control = subprocess.Popen(
        [*base, "--only", "estimator", "controllers"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        # as at a terminal: a shell without job control starts background jobs (a CI
        # script run with &) with SIGINT ignored, and launch.py then keeps ignoring it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        robot = subprocess.run(
            [*base, "--only", "simulator", "recorder"],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
    finally:
        control.send_signal(signal.SIGINT)
        try:
            control_out, _ = control.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            control.kill()  # its children get SIGTERM with it: no suite left behind
            control.communicate()
            raise
    assert robot.returncode == 0, robot.stdout + robot.stderr
    assert control.returncode == 0, control_out
    assert "stopped after" in control_out
    data = bag_data(tmp_path / "bag")
    for topic in ("/sim/true_state", "/joint_states", "/state_estimate", "/joint_command"):
        assert len(data[topic]) == 501, (topic, len(data[topic]))


@pytest.mark.unit  # nothing starts: launch.main in this process (--print-params)
def test_each_side_of_a_split_suite_has_the_whole_suites_parameters(tmp_path, capfd):
    """Both sides of a split suite given the same options compute each node's parameters
    as one launcher of the whole suite does: the control side's controllers count the
    recorder's readers among their command subscribers, so none of their commands is sent
    before the recorder's reader is matched on their side too (a split bag once lacked its
    first 16 commands). --bag on the side without the recorder is no error, even once the
    recorder's side has made the directory."""
    chain = ROOT / "experiments" / "seed_5_3_4_2_sliding_mode.yaml"
    bag = tmp_path / "bag"
    base = [str(chain), "--lockstep", "--bag", str(bag), "--print-params"]
    whole = launch_here(capfd, *base, str(tmp_path / "whole"))
    assert whole.returncode == 0, whole.stderr
    bag.mkdir()  # the robot side has started
    control = launch_here(capfd, *base, str(tmp_path / "control"), "--only", "estimator", "controllers")
    assert control.returncode == 0, control.stderr
    files = sorted(p.name for p in (tmp_path / "control").iterdir())
    everything = sorted(p.name for p in (tmp_path / "whole").iterdir())
    assert files == [f for f in everything if f not in ("simulator.yaml", "recorder.yaml")]
    for name in files:
        assert (tmp_path / "control" / name).read_text() == (tmp_path / "whole" / name).read_text(), name
    values = yaml.safe_load((tmp_path / "control" / "sliding_mode_controller.yaml").read_text())
    assert values["/**"]["ros__parameters"]["lockstep_command_subscribers"] == 2  # simulator, recorder
    robot = launch_here(capfd, *base, str(tmp_path / "robot"), "--only", "simulator", "recorder")
    assert robot.returncode == 2
    assert f"--bag {bag} exists already" in robot.stderr


@pytest.mark.unit  # nothing starts: launch.main in this process
def test_only_refuses_a_part_the_suite_does_not_have(capfd):
    out = launch_here(capfd, str(SEED), "--only", "estimator", "--duration", "0.1")
    assert out.returncode == 2
    assert "--only estimator: not part of this suite" in out.stderr
    assert "Traceback" not in out.stderr


def test_print_params_runs_the_same_suite_by_hand(multi_process_bag, tmp_path):
    """--print-params writes the parameter files and prints commands; run as printed (the
    venv form, each its own process), they record the bag launch.py records."""
    bag, files = tmp_path / "bag", tmp_path / "params"
    out = launch(str(SEED), "--lockstep", "--duration", "1", "--bag", str(bag), "--print-params", str(files))
    assert out.returncode == 0, out.stderr
    assert not bag.exists()  # nothing started
    assert sorted(p.name for p in files.iterdir()) == [
        "fastdds_profile.xml",  # the writers' heartbeat launch.py gives its processes
        "inverse_dynamics_controller.yaml",
        "recorder.yaml",
        "simulator.yaml",
    ]
    lines = out.stdout.splitlines()
    (export,) = [line for line in lines if line.startswith("export ")]
    exported = dict(item.split("=", 1) for item in shlex.split(export)[1:])
    assert exported["FASTDDS_DEFAULT_PROFILES_FILE"] == str((files / "fastdds_profile.xml").resolve())
    env = dict(os.environ, **exported)
    ros2 = [line for line in lines if line.startswith("ros2 run ")]
    assert [line.split()[2:4] for line in ros2] == [
        ["flexlink_msgs_py", "recorder"],
        ["flexlink_control", "inverse_dynamics"],
        ["flexlink_sim", "simulator"],
    ]
    scripts = str(Path(sys.executable).parent)
    commands = [shlex.split(line) for line in lines if line.startswith(scripts)]
    assert [Path(c[0]).name for c in commands] == ["recorder", "inverse_dynamics", "simulator"]
    children = [
        subprocess.Popen(c, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for c in commands
    ]
    try:
        assert children[-1].wait(timeout=120) == 0, children[-1].stderr.read()
        wiring.drain(children[0])
        for child in children[:-1]:
            child.send_signal(signal.SIGINT)
            assert child.wait(timeout=30) == 0
    finally:
        for child in children:
            if child.poll() is None:
                child.kill()
                child.wait()
    assert bag_data(bag) == bag_data(multi_process_bag)


@pytest.mark.parametrize("form", [["--form", "processes"], ["--form", "host"]], ids=["processes", "host"])
@pytest.mark.unit  # nothing starts: launch.main in this process
def test_a_bad_table_value_is_refused_before_anything_starts(tmp_path, form, capfd):
    """Every node's values are checked against its table first: one line, exit 2 (in one
    process the node used to raise its ParameterError as a traceback)."""
    bad = tmp_path / "bad_parameter.yaml"
    bad.write_text(SEED.read_text() + "  simulator:\n    max_abs_rate: -5.0\n")
    out = launch_here(capfd, str(bad), "--lockstep", "--duration", "1", *form)
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip() == "launch: simulator: parameter 'max_abs_rate' must be > 0, got -5.0"
    assert out.stdout == ""  # nothing started


@pytest.mark.parametrize(
    ("edit", "line"),
    [
        (
            ("    kd: [0.1, 0.1]", "    kd: [0.1, 0.1]\n    kpp: [5.0, 5.0]"),
            "launch: inverse_dynamics_controller: 'kpp' is not a parameter of this node; did you mean 'kp'?",
        ),
        (
            ("", "  simulator:\n    command_timout: 0.1\n"),
            "launch: simulator: 'command_timout' is not a parameter of this node; "
            "did you mean 'command_timeout'?",
        ),
    ],
    ids=["gain", "simulator"],
)
@pytest.mark.unit  # nothing starts: launch.main in this process
def test_a_typo_in_an_experiment_s_parameters_is_exit_2_with_the_closest_name(tmp_path, capfd, edit, line):
    """Before, the node warned that the parameter was ignored and ran on its default, exit 0."""
    old, new = edit
    text = SEED.read_text()
    assert old in text
    bad = tmp_path / "typo.yaml"
    bad.write_text(text.replace(old, new, 1) if old else text + new)
    out = launch_here(capfd, str(bad), "--lockstep", "--duration", "1")
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip() == line
    assert out.stdout == ""


@pytest.mark.unit  # nothing starts: launch.main in this process
def test_a_max_effort_beyond_the_actuator_limit_is_refused_before_anything_starts(tmp_path, capfd):
    """The safety envelope against the arm (the seed's book preset: 100 N m per joint)."""
    bad = tmp_path / "too_strong.yaml"
    bad.write_text(SEED.read_text() + "  simulator:\n    max_effort: [1.0e+308, 1.0]\n")
    out = launch_here(capfd, str(bad), "--lockstep", "--duration", "1")
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip() == (
        "launch: simulator: parameter 'max_effort': max_effort may not exceed the robot's "
        "actuator_limit (joint 1: 1e+308 > 100 N m)"
    )
    assert out.stdout == ""


@pytest.mark.realtime
def test_a_run_that_does_not_keep_real_time_ends_with_a_warning(tmp_path):
    """20 kHz in real time: no Python loop here keeps that. The simulator says so on
    /diagnostics every second and at the end, and launch.py ends with the figures. Half a
    simulated second is 10 000 steps: a loop that keeps its status timer (1 Hz, wall
    clock) from firing would need under 100 µs a step, where the host's tick takes ~450 µs
    (bench.py's lockstep p50)."""
    exp = tmp_path / "fast.yaml"
    exp.write_text(
        (ROOT / "experiments" / "deluca_energy.yaml")
        .read_text()
        .replace("rate_hz: 1000.0", "rate_hz: 20000.0")
    )
    bag = tmp_path / "bag"
    out = launch(str(exp), "--duration", "0.5", "--bag", str(bag))
    assert out.returncode == 0, out.stdout + out.stderr
    (line,) = [x for x in out.stderr.splitlines() if x.startswith("launch: WARNING: ")]
    assert line.startswith("launch: WARNING: the run was not real time: 0.")
    assert " periods missed (" in line
    assert " overloaded seconds; " in line
    warnings = [d.message for d in read_run(bag).diagnostics if d.name == "/simulator" and d.level == 1]
    assert any(m.startswith("not keeping real time: ") for m in warnings), warnings
    assert any(m.startswith("the run did not keep real time: ") for m in warnings), warnings


def test_a_run_that_keeps_real_time_has_no_warning(tmp_path):
    summary = tmp_path / "summary.json"
    summary.write_text(
        '{"real_time_kept": true, "steps": 1000, "missed_periods": 0, "real_time_factor": 1.0}'
    )
    assert wiring.load_warning(summary) is None
    summary.write_text(
        '{"real_time_kept": false, "steps": 600, "missed_periods": 400, "real_time_factor": 0.6}'
    )
    text = wiring.load_warning(summary)
    assert text is not None
    assert text.startswith("the run was not real time: 0.60× real time, 400 of 1000 periods missed (40 %)")
    summary.write_text('{"diverged": "state is not finite", "diverged_at_s": 3.418, "sim_time_s": 4.0}')
    assert (
        wiring.load_warning(summary)
        == "the integration diverged and stopped at t = 3.418 s: state is not finite"
    )
    summary.write_text("{")
    assert "unreadable" in (wiring.load_warning(summary) or "")


@pytest.mark.host_in_process
def test_a_diverged_run_is_said_in_the_log_on_diagnostics_at_the_end_and_exits_0(tmp_path, capfd):
    """§5.2.5.2's energy law on the book's model diverges (README, 'What the seed gets
    wrong'): the simulator stops integrating and says so with an ERROR in its log and on
    /diagnostics, launch.py's last line says when and why, and the exit status is 0 (a
    run that diverges is a result, several shipped experiments do on purpose; docs/realtime.md)."""
    bag = tmp_path / "bag"
    exp = ROOT / "experiments" / "seed_5_2_5_2_energy.yaml"
    out = launch_here(capfd, str(exp), "--lockstep", "--form", "host", "--duration", "4", "--bag", str(bag))
    assert out.returncode == 0, out.stdout + out.stderr
    logged = [x for x in (out.stdout + out.stderr).splitlines() if "integration stopped" in x]
    assert any("[ERROR]" in x and "simulator" in x for x in logged), out.stdout + out.stderr
    (last,) = [x for x in out.stderr.splitlines() if x.startswith("launch: WARNING: ")]
    # when it diverged, not when the run ended (4 s: before, the summary said the end)
    assert last.startswith("launch: WARNING: the integration diverged and stopped at t = 3.4"), last
    assert any("integration stopped at t = 3.4" in x for x in logged), logged
    errors = [d for d in read_run(bag).diagnostics if d.name == "/simulator" and d.level == 2]
    assert errors, "no ERROR of the simulator on /diagnostics"
    assert errors[0].message.startswith("integration stopped: ")
