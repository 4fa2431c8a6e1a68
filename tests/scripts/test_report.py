"""scripts/report.py: figures and metrics from bags, checked against values computed here.

Two kinds of bag: one recorded by the real suite (launch.py, lockstep, in one process),
whose metrics are recomputed here straight from the bag with rosbags; and synthetic bags
written here with analytic signals (a first-order step, a sine mode, a force run), whose
metrics have closed forms. Broken bags give a message and exit status 2, not a traceback.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from in_process import Launched, main_here
from ros_harness import fresh_domain_id
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from script_module import run_script

from flexlink_control.cli import report as report_cli
from flexlink_sim.model.params import preset_path

ROOT = Path(__file__).resolve().parents[2]

TS = get_typestore(Stores.ROS2_KILTED)
T_ = TS.types
NAMES = ["joint1", "joint2", "link1_mode1", "link1_mode2", "link2_mode1", "link2_mode2"]


def run_report(*args: str) -> Launched:
    """scripts/report.py's main() in this process (in_process.py)."""
    return main_here(report_cli.main, *args)


# -- a bag recorded by the suite ------------------------------------------------------


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """§5.3.4.2 (sliding mode on Kalman estimates, inverse dynamics on standby), 0.4 s."""
    bag = tmp_path_factory.mktemp("recorded") / "smc"
    out = run_script(
        "launch",
        str(ROOT / "experiments" / "seed_5_3_4_2_sliding_mode.yaml"),
        "--lockstep",
        "--form",
        "host",
        "--duration",
        "0.4",
        "--bag",
        str(bag),
        timeout=180,
        domain_id=fresh_domain_id(),
    )
    assert out.returncode == 0, out.stdout + out.stderr
    return bag


def read_topic(bag: Path, topic: str) -> list[tuple[int, object]]:
    with AnyReader([bag], default_typestore=TS) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages(connections=conns)]


def stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_recorded_bag_gives_every_figure_and_metrics_matching_the_bag(recorded, tmp_path):
    out = run_report(str(recorded), "--out", str(tmp_path), "--svg")
    assert out.returncode == 0, out.stderr
    run_dir = tmp_path / "seed_5_3_4_2_sliding_mode"
    for name in ("joints", "modes", "estimates", "torques", "model_term", "arm"):
        for suffix in (".png", ".svg"):
            assert (run_dir / f"{name}{suffix}").stat().st_size > 1000, name + suffix
    assert (run_dir / "arm.gif").stat().st_size > 1000
    index = (tmp_path / "index.md").read_text()
    assert "seed_5_3_4_2_sliding_mode/model_term.png" in index
    assert "seed_5_3_4_2_sliding_mode/arm.gif" in index
    (m,) = json.loads((tmp_path / "metrics.json").read_text())["runs"]
    # what the recorder stored from the experiment
    assert (m["preset"], m["controller"], m["state_source"], m["mode"]) == (
        "book",
        "sliding_mode",
        "estimate",
        "lockstep",
    )

    truth = read_topic(recorded, "/sim/true_state")
    t = np.array([stamp(s) for _, s in truth])
    q = np.array([s.position for _, s in truth])
    setpoint = np.array([1.0, 1.4])  # the experiment file's
    e = q[:, :2] - setpoint
    assert m["joints"]["final_error_rad"] == pytest.approx(e[-1], rel=1e-12)
    iae = [
        sum(0.5 * (abs(e[k, j]) + abs(e[k + 1, j])) * (t[k + 1] - t[k]) for k in range(t.size - 1))
        for j in (0, 1)
    ]
    assert m["joints"]["iae_rad_s"] == pytest.approx(iae, rel=1e-9)
    # the run is shorter than the 5 s window: the RMS is over all of it
    assert m["vibration"]["rms_last_5s"] == pytest.approx(np.sqrt(np.mean(q[:, 2:] ** 2, axis=0)), rel=1e-9)

    sent = [c for _, c in read_topic(recorded, "/joint_command")]
    commands = np.array([c.effort for c in sent])
    # each command carries the reference its law followed: here the set-point, at rest
    assert np.array_equal([c.position for c in sent], np.tile(setpoint, (len(sent), 1)))
    assert np.array_equal([c.velocity for c in sent], np.zeros((len(sent), 2)))
    assert m["torque"]["peak_Nm"] == pytest.approx(np.max(np.abs(commands), axis=0), rel=1e-12)
    assert m["torque"]["rms_Nm"] == pytest.approx(np.sqrt(np.mean(commands**2, axis=0)), rel=1e-12)

    estimates = {stamp(s): s for _, s in read_topic(recorded, "/state_estimate")}
    pairs = [(q[k, 2:], np.asarray(estimates[tk].position)[2:]) for k, tk in enumerate(t) if tk in estimates]
    true_v = np.array([p[0] for p in pairs])
    est_v = np.array([p[1] for p in pairs])
    rel = np.sqrt(np.mean((est_v - true_v) ** 2)) / np.sqrt(np.mean(true_v**2))
    assert len(pairs) >= 0.95 * t.size
    assert m["estimation"]["mode_relative_rms_error"] == pytest.approx(rel, rel=1e-9)
    assert m["diagnostics"]["rejected_commands"] == 0
    assert m["diverged"] is None


# -- synthetic bags with closed-form metrics -------------------------------------------


def header(t: float):
    ns = round(t * 1e9)
    return T_["std_msgs/msg/Header"](
        stamp=T_["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id="base_link"
    )


def joint_state(t: float, names, pos, vel, effort=()):
    return T_["sensor_msgs/msg/JointState"](
        header=header(t),
        name=list(names),
        position=np.asarray(pos, dtype=float),
        velocity=np.asarray(vel, dtype=float),
        effort=np.asarray(effort, dtype=float),
    )


def vector(x=0.0, y=0.0):
    return T_["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0)


TAU, OMEGA, AMP, DT, DURATION = 0.4, 2 * math.pi, 0.02, 0.005, 10.0
SETPOINT = [0.5, -0.25]


def write_bag(
    path: Path,
    *,
    experiment: dict | None,
    topics=None,
    force: bool = False,
    diverge_at: float | None = None,
    amp: float = AMP,
    force_reference: float | None = None,
    wall=None,
    logged=None,
    switch_at: float | None = None,
    followed_offset: list[float] | None = None,
    junk: list[tuple[str, float, bytes]] = (),
    junk_topics: tuple[str, ...] = (),
    start_at: float = 0.0,
) -> None:
    """10 s at 200 Hz: θ = θd(1 − e^{−t/τ}), every mode AMP·sin(ωt), τ = (sin t, 2 cos t),
    simulator diagnostics (missed periods 3, one watchdog trip); with ``force``, a contact
    force 0.5 + 0.01 sin(2πt) N along the normal after t = 2 s; with ``wall`` (sim time →
    wall time), stamped and logged in wall time with a /clock, as a real-time run is;
    ``logged(topic, t, log)`` moves a message's log time (a recorder that stalls); with
    ``switch_at``, a live hand-over from sliding mode to inverse dynamics then; with
    ``followed_offset`` c, the commands are joint_command answering each state and
    carrying the reference followed, θ_d = θ + c (so e = −c), and every 50th step also an
    intruder's command of effort only; ``junk`` (topic, t, bytes): those bytes logged too
    at t; ``junk_topics``: each of their messages replaced by bytes no decoder takes;
    ``start_at``: nothing before that time recorded (a recorder that matched late).
    Messages are written in log-time order, as a recorder writes them."""
    wanted = topics or [
        "/sim/true_state",
        "/joint_states",
        "/effort_controller/commands",
        "/end_effector",
        "/contact_wrench",
        "/diagnostics",
    ]
    types = {
        "/sim/true_state": "sensor_msgs/msg/JointState",
        "/joint_states": "sensor_msgs/msg/JointState",
        "/effort_controller/commands": "std_msgs/msg/Float64MultiArray",
        "/end_effector": "geometry_msgs/msg/PointStamped",
        "/contact_wrench": "geometry_msgs/msg/WrenchStamped",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
        "/force_reference": "geometry_msgs/msg/WrenchStamped",
        "/clock": "rosgraph_msgs/msg/Clock",
    }
    if force_reference is not None:
        wanted = [*wanted, "/force_reference"]
    if wall is not None:
        wanted = [*wanted, "/clock"]
    if switch_at is not None:
        wanted = [*wanted, "/controller_handoff"]
    if followed_offset is not None:
        wanted = [("/joint_command" if w == "/effort_controller/commands" else w) for w in wanted]
    types["/controller_handoff"] = "diagnostic_msgs/msg/DiagnosticStatus"
    types["/joint_command"] = "sensor_msgs/msg/JointState"
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    if experiment is not None:
        writer.set_custom_data("flexlink/experiment", yaml.safe_dump(experiment))
    conns = {topic: writer.add_connection(topic, types[topic], typestore=TS) for topic in wanted}

    pending = []

    def put(topic, t, msg):
        if topic in conns:
            if wall is not None and topic != "/clock":
                t += 2e-6  # logged after the step's /clock, which is sent after the stamp
            log = t if logged is None else logged(topic, k * DT, t)
            data = TS.serialize_cdr(msg, types[topic]) if topic not in junk_topics else JUNK
            pending.append((round(log * 1e9), len(pending), topic, data))

    for k in range(round(start_at / DT), round(DURATION / DT) + 1):
        t = k * DT
        ts = t if wall is None else wall(t)  # stamps and log times
        if wall is not None:  # the step's /clock: stamped states first, then the clock, sent and logged
            sim = T_["builtin_interfaces/msg/Time"](
                sec=round(t * 1e9) // 10**9, nanosec=round(t * 1e9) % 10**9
            )
            put("/clock", ts + 1e-6, T_["rosgraph_msgs/msg/Clock"](clock=sim))
        theta = [s * (1 - math.exp(-t / TAU)) for s in SETPOINT]
        theta_dot = [s / TAU * math.exp(-t / TAU) for s in SETPOINT]
        v = [amp * math.sin(OMEGA * t)] * 4
        vd = [amp * OMEGA * math.cos(OMEGA * t)] * 4
        tau = [math.sin(t), 2 * math.cos(t)]
        put("/sim/true_state", ts, joint_state(ts, NAMES, theta + v, theta_dot + vd))
        put("/joint_states", ts, joint_state(ts, NAMES[:2], theta, theta_dot, tau))
        layout = T_["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
        put(
            "/effort_controller/commands",
            ts,
            T_["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.array(tau)),
        )
        if followed_offset is not None:
            theta_d = np.add(theta, followed_offset)
            put("/joint_command", ts, joint_state(ts, NAMES[:2], theta_d, theta_dot, tau))
            if k % 50 == 25:
                put("/joint_command", ts, joint_state(ts, NAMES[:2], [], [], [3.0, -3.0]))
        fx = 0.5 + 0.01 * math.sin(2 * math.pi * t) if force and t >= 2.0 else 0.0
        point = T_["geometry_msgs/msg/Point"](x=0.7 + 0.1 * min(t / 2.0, 1.0), y=0.0, z=0.0)
        put("/end_effector", ts, T_["geometry_msgs/msg/PointStamped"](header=header(ts), point=point))
        wrench = T_["geometry_msgs/msg/Wrench"](force=vector(fx), torque=vector())
        put("/contact_wrench", ts, T_["geometry_msgs/msg/WrenchStamped"](header=header(ts), wrench=wrench))
        if force_reference is not None and k == round(1.0 / DT):
            wrench = T_["geometry_msgs/msg/Wrench"](force=vector(force_reference), torque=vector())
            put(
                "/force_reference",
                ts,
                T_["geometry_msgs/msg/WrenchStamped"](header=header(ts), wrench=wrench),
            )
        kv = T_["diagnostic_msgs/msg/KeyValue"]
        if switch_at is not None and k in (0, round(switch_at / DT)):
            status = T_["diagnostic_msgs/msg/DiagnosticStatus"]
            last = kv(key="last_answered_ns", value="-1")
            if k == 0:
                put(
                    "/controller_handoff",
                    ts,
                    status(
                        level=0,
                        name="/sliding_mode_controller",
                        message="active",
                        hardware_id="",
                        values=[last],
                    ),
                )
            else:
                put(
                    "/controller_handoff",
                    ts,
                    status(
                        level=0,
                        name="/sliding_mode_controller",
                        message="inactive",
                        hardware_id="",
                        values=[last],
                    ),
                )
                put(
                    "/controller_handoff",
                    ts,
                    status(
                        level=0,
                        name="/inverse_dynamics_controller",
                        message="active",
                        hardware_id="",
                        values=[last],
                    ),
                )
        if diverge_at is not None and abs(t - diverge_at) < DT / 2:
            # as the simulator does: stamped with its own (wall) clock, sim time in the values
            status = T_["diagnostic_msgs/msg/DiagnosticStatus"](
                level=2,
                name="/simulator",
                message="integration stopped: |v| > 1e3",
                hardware_id="book",
                values=[kv(key="sim_time_s", value=f"{t:.6f}")],
            )
            put(
                "/diagnostics",
                ts,
                T_["diagnostic_msgs/msg/DiagnosticArray"](header=header(1.8e9), status=[status]),
            )
        if k % 200 == 0:
            status = T_["diagnostic_msgs/msg/DiagnosticStatus"](
                level=0,
                name="/simulator",
                message="running",
                hardware_id="book",
                values=[kv(key="missed_periods", value="3"), kv(key="watchdog_trips", value="1")],
            )
            put(
                "/diagnostics",
                ts,
                T_["diagnostic_msgs/msg/DiagnosticArray"](header=header(ts), status=[status]),
            )
    for topic, t, data in junk:
        pending.append((round(t * 1e9), len(pending), topic, data))
    for log, _, topic, data in sorted(pending):
        writer.write(conns[topic], log, data)
    writer.close()


#: bytes no CDR decoder takes: a little-endian header, then a string length past the end
JUNK = b"\x00\x01\x00\x00" + b"\xff\xff\xff\x7f" + bytes(5)


def experiment(name: str, controller: dict, **extra) -> dict:
    return {"name": name, "preset": "book", "setpoint": SETPOINT, "controller": controller, **extra}


def test_synthetic_step_has_the_closed_form_metrics(tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag, experiment=experiment("step", {"name": "sliding_mode"}))
    out = run_report(str(bag), "--out", str(tmp_path / "r"), "--no-animation")
    assert out.returncode == 0, out.stderr
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    j = m["joints"]
    assert j["settling_time_s"] == pytest.approx([TAU * math.log(50)] * 2, abs=DT)
    assert j["overshoot_percent"] == [0.0, 0.0]
    exact_iae = [abs(s) * TAU * (1 - math.exp(-DURATION / TAU)) for s in SETPOINT]
    assert j["iae_rad_s"] == pytest.approx(exact_iae, rel=1e-3)
    assert j["final_error_rad"] == pytest.approx([-s * math.exp(-DURATION / TAU) for s in SETPOINT], rel=1e-9)
    assert m["vibration"]["rms_last_5s"] == pytest.approx([AMP / math.sqrt(2)] * 4, rel=1e-3)
    assert m["torque"]["peak_Nm"] == pytest.approx([1.0, 2.0], rel=1e-4)
    assert m["torque"]["rms_Nm"] == pytest.approx(
        [math.sqrt(0.5 - math.sin(20) / 40), 2 * math.sqrt(0.5 + math.sin(20) / 40)], rel=2e-3
    )
    assert m["torque"]["control_energy_N2m2s"] == pytest.approx(
        [5 - math.sin(20) / 4, 4 * (5 + math.sin(20) / 4)], rel=1e-4
    )
    assert (m["diagnostics"]["missed_periods"], m["diagnostics"]["watchdog_trips"]) == (3, 1)
    assert m["estimation"] is None
    assert m["force"] is None
    assert (tmp_path / "r" / "step" / "model_term.png").is_file()
    # --no-figures: the same metrics and index text, and no figure
    out = run_report(str(bag), "--out", str(tmp_path / "m"), "--no-figures")
    assert out.returncode == 0, out.stderr
    (bare,) = json.loads((tmp_path / "m" / "metrics.json").read_text())["runs"]
    assert bare == m
    assert not list((tmp_path / "m").rglob("*.png"))
    index = (tmp_path / "m" / "index.md").read_text()
    assert "![" not in index
    full = (tmp_path / "r" / "index.md").read_text().splitlines()
    assert "## step" in index
    assert {line for line in index.splitlines() if "generated" not in line} <= set(full)


@pytest.mark.parametrize("wall", [None, lambda t: 1.7e9 + 1.5 * t], ids=["lockstep", "real-time"])
def test_tracking_is_measured_against_the_reference_the_controller_followed(tmp_path, wall):
    """The controller's joint_command says which θ_d it followed for each state (a moving
    reference, here θ + c): the errors are −c throughout, not those to the set-point; an
    intruder's commands without a reference leave the last one held."""
    bag, c = tmp_path / "bag", [0.01, -0.02]
    write_bag(bag, experiment=experiment("followed", {"name": "energy"}), followed_offset=c, wall=wall)
    out = run_report(str(bag), "--out", str(tmp_path / "r"), "--no-figures")
    assert out.returncode == 0, out.stderr
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    j = m["joints"]
    assert j["final_error_rad"] == pytest.approx([-x for x in c], abs=1e-12)
    assert j["steady_state_error_rms_rad"] == pytest.approx([abs(x) for x in c], abs=1e-12)
    assert j["iae_rad_s"] == pytest.approx([abs(x) * DURATION for x in c], rel=1e-9)
    assert m["torque"]["peak_Nm"] == pytest.approx([3.0, 3.0])  # the intruder's commands are read too


def _metrics_of(bag: Path) -> dict:
    from flexlink_control.studies.report import compute_metrics, describe
    from flexlink_msgs_py.bag.reader import read_run

    m = compute_metrics(describe(read_run(bag)))
    return {k: v for k, v in m.items() if k not in ("bag", "skipped_messages")}


def test_junk_in_a_bag_is_left_out_counted_and_named_and_the_rest_reported_as_usual(tmp_path):
    """A foreign node in the run's domain, a corrupt sample: the recorder keeps what it got,
    the report skips what it cannot use, says so, and measures the rest as without it."""
    clean, dirty = tmp_path / "clean", tmp_path / "dirty"
    spec = experiment("junk", {"name": "energy"}, mode="lockstep")
    write_bag(clean, experiment=spec)
    layout = T_["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    three = T_["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.array([9.0, 9.0, 9.0]))
    foreign = joint_state(1.0, ["wheel_left", "wheel_right"], [1.0, 2.0], [0.0, 0.0])
    junk = [
        ("/effort_controller/commands", 1.0025, JUNK),
        ("/effort_controller/commands", 2.0025, JUNK),
        ("/effort_controller/commands", 3.0025, TS.serialize_cdr(three, "std_msgs/msg/Float64MultiArray")),
        ("/joint_states", 1.0025, TS.serialize_cdr(foreign, "sensor_msgs/msg/JointState")),
        ("/sim/true_state", 4.0025, JUNK),
        ("/diagnostics", 5.0025, JUNK),
    ]
    write_bag(dirty, experiment=spec, junk=junk)
    from flexlink_msgs_py.bag.reader import read_run

    steps = round(DURATION / DT) + 1
    run = read_run(dirty, measurements=True)
    got = {(k.topic, k.reason.split(":")[0]): (k.count, k.of) for k in run.skipped}
    assert got == {
        ("effort_controller/commands", "undecodable"): (2, steps + 3),
        ("effort_controller/commands", "of a foreign layout"): (1, steps + 3),
        ("joint_states", "of a foreign layout"): (1, steps + 1),
        ("sim/true_state", "undecodable"): (1, steps + 1),
        ("/diagnostics", "undecodable"): (1, steps // 200 + 2),
    }
    assert run.joint_states is not None
    assert run.joint_states.names == ("joint1", "joint2")
    # everything else is read as from the clean bag
    assert _metrics_of(dirty) == _metrics_of(clean)
    out = run_report(str(dirty), "--out", str(tmp_path / "r"), "--no-figures")
    assert out.returncode == 0, out.stderr
    assert "report: junk: effort_controller/commands: 2 of" in out.stdout
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    assert {(k["topic"], k["count"]) for k in m["skipped_messages"]} == {
        (topic, count) for (topic, _), (count, _) in got.items() if topic != "joint_states"
    }  # the report reads no measurements
    index = (tmp_path / "r" / "index.md").read_text()
    assert "**Left out**" in index
    assert "- sim/true_state: 1 of 2002 messages undecodable, skipped" in index
    # a topic of nothing but junk is read as absent, and said to be
    write_bag(tmp_path / "measureless", experiment=spec, junk_topics=("/joint_states",))
    run = read_run(tmp_path / "measureless", measurements=True)
    assert run.joint_states is None
    (skipped,) = run.skipped
    assert skipped.whole_topic
    assert skipped.text() == "joint_states: all 2001 messages undecodable: the topic is read as absent"


def test_junk_on_a_command_topic_names_the_publishers_sending_then(tmp_path):
    """The recorder's spans say who was sending on a command topic when junk was logged."""
    from flexlink_msgs_py.bag.reader import read_run
    from flexlink_msgs_py.bag.sources import SOURCES_KEY, Span, dump_spans

    bag = tmp_path / "bag"
    junk = [("/effort_controller/commands", 6.5, JUNK)]
    write_bag(bag, experiment=experiment("x", {"name": "energy"}), junk=junk)
    spans = [
        Span("/effort_controller/commands", "/energy_controller", 0, round(DURATION * 1e9), 2001),
        Span("/effort_controller/commands", "/foreign", 6_000_000_000, 7_000_000_000, 1),
        Span("/effort_controller/commands", "/gone", 1_000_000_000, 2_000_000_000, 5),
    ]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"]["custom_data"][SOURCES_KEY] = dump_spans(spans)
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    (skipped,) = read_run(bag).skipped
    assert skipped.publishers == ("/energy_controller", "/foreign")
    assert "(sent while /energy_controller, /foreign commanded)" in skipped.text()


def test_the_provenance_gives_each_publishers_gid_and_flags_a_name_that_changed_hands(tmp_path):
    """Two publishers commanded as /energy_controller (it was restarted, or another process
    took its name once it left): metrics.json and index.md give both GIDs and say so."""
    from flexlink_msgs_py.bag.sources import SOURCES_KEY, Span, dump_spans

    bag = tmp_path / "bag"
    write_bag(bag, experiment=experiment("x", {"name": "energy"}))
    topic, end = "/effort_controller/commands", round(DURATION * 1e9)
    spans = [
        Span(topic, "/energy_controller", 0, 4_000_000_000, 801, "01" * 16),
        Span(topic, "/energy_controller", 5_000_000_000, end, 1001, "02" * 16),
    ]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"]["custom_data"][SOURCES_KEY] = dump_spans(spans)
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    out = run_report(str(bag), "--out", str(tmp_path / "r"), "--no-figures")
    assert out.returncode == 0, out.stderr
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    assert [c["gid"] for c in m["commanded_by"]] == ["01" * 16, "02" * 16]
    assert m["names_changed_hands"] == {"/energy_controller": ["01" * 16, "02" * 16]}
    index = (tmp_path / "r" / "index.md").read_text()
    assert f"(`/energy_controller`, GID `{'01' * 16}`)" in index
    assert "**The name `/energy_controller` changed hands**: 2 publishers commanded under it" in index


def test_a_bag_whose_true_state_is_all_junk_is_one_line_and_exit_2(tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag, experiment=experiment("x", {"name": "energy"}), junk_topics=("/sim/true_state",))
    out = run_report(str(bag), "--out", str(tmp_path / "r"))
    assert out.returncode == 2, out.stdout + out.stderr
    said = "no sim/true_state message can be read: sim/true_state: all 2001 messages undecodable"
    assert said in out.stderr
    assert "Traceback" not in out.stderr


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_bag_that_starts_late_is_reported_on_the_runs_own_time_with_a_note(tmp_path, mode):
    """The recorder matched 2 s into the run: nothing is shifted to 0; settling is the run's
    own time; the report says where the bag starts."""
    bag = tmp_path / "bag"
    wall = (lambda t: 1.7e9 + 1.25 * t) if mode == "realtime" else None  # stamps in wall time
    write_bag(bag, experiment=experiment("late", {"name": "energy"}, mode=mode), start_at=2.0, wall=wall)
    from flexlink_msgs_py.bag.reader import read_run

    run = read_run(bag)
    assert run.recorded_from_s == pytest.approx(2.0, abs=1e-9)
    assert run.starts_late
    assert run.true_state.t[-1] == pytest.approx(DURATION, abs=1e-9)
    out = run_report(str(bag), "--out", str(tmp_path / "r"), "--no-figures")
    assert out.returncode == 0, out.stderr
    assert "report: late: recorded from t = 2.000 s" in out.stdout
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    assert m["recorded_from_s"] == pytest.approx(2.0, abs=1e-9)
    from flexlink_control.studies.report import LAST_WINDOW_S

    steady = [DURATION - LAST_WINDOW_S, DURATION]
    assert m["windows"]["steady_s"] == pytest.approx(steady, abs=1e-9)
    # θ = θd(1 − e^{−t/τ}), the step taken from the first recorded state θ(2 s): inside 2 %
    # of it once θd e^{−t/τ} <= 0.02 θd e^{−2/τ}, at t = 2 + τ ln 50 on the run's clock
    theta2 = [x * (1 - math.exp(-2.0 / TAU)) for x in SETPOINT]
    for j, settled in enumerate(m["joints"]["settling_time_s"]):
        band = 0.02 * abs(SETPOINT[j] - theta2[j])
        exact = -TAU * math.log(band / abs(SETPOINT[j]))
        assert exact - DT <= settled <= exact + DT, (j, settled, exact)
    assert "**Recorded from t = 2.000 s**" in (tmp_path / "r" / "index.md").read_text()


def test_a_diverged_run_is_reported_with_the_simulated_time_it_stopped(tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag, experiment=experiment("blows_up", {"name": "energy"}, mode="lockstep"), diverge_at=3.42)
    out = run_report(str(bag), "--out", str(tmp_path / "r"), "--no-figures")
    assert out.returncode == 0, out.stderr
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    assert m["diverged"] == {"t_s": pytest.approx(3.42), "reason": "|v| > 1e3"}
    assert "**diverged** at 3.42 s" in (tmp_path / "r" / "index.md").read_text()


@pytest.mark.parametrize("amp", [0.005, 0.02, 0.5])
def test_a_run_beyond_the_small_deflection_bound_is_flagged(tmp_path, amp):
    """On deluca (physical mode shapes) a link-tip slope w′(L) = Σ φ′_j(L) v_j above
    0.15 rad or a deflection w(L)/L = Σ φ_j(L) v_j / L above 0.1 is outside the model (the
    simulator's default bound, flexlink_sim.model.validity); the first sample where it is, is
    the time reported."""
    from flexlink_sim import build_model, load_preset

    kin = build_model(load_preset("deluca")).kinematics
    bag = tmp_path / "bag"
    write_bag(bag, experiment={**experiment("big", {"name": "energy"}), "preset": "deluca"}, amp=amp)
    out = run_report(str(bag), "--out", str(tmp_path / "r"), "--no-figures")
    assert out.returncode == 0, out.stderr
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    slope_per_amp = [float(np.sum(kin.shapes[i].at(kin.lengths[i], 1))) for i in (0, 1)]
    ratio_per_amp = [float(np.sum(kin.shapes[i].at(kin.lengths[i], 0))) / kin.lengths[i] for i in (0, 1)]
    validity = m["model_validity"]
    assert validity["max_tip_slope_rad"] == pytest.approx([amp * abs(c) for c in slope_per_amp], rel=1e-4)
    assert validity["max_deflection_ratio"] == pytest.approx([amp * abs(c) for c in ratio_per_amp], rel=1e-4)
    assert validity["bound"] == {"max_tip_slope_rad": 0.15, "max_deflection_ratio": 0.1}
    # the figure over its bound, the worse of the two
    worst = max(max(abs(c) for c in slope_per_amp) / 0.15, max(abs(c) for c in ratio_per_amp) / 0.1)
    if amp * worst <= 1.0:
        assert validity["left_at_s"] is None
    else:
        t = np.arange(0.0, DURATION + DT / 2, DT)
        first = t[np.flatnonzero(amp * worst * np.abs(np.sin(OMEGA * t)) > 1.0)[0]]
        assert validity["left_at_s"] == pytest.approx(first)
        assert "**left the model**" in (tmp_path / "r" / "index.md").read_text()


@pytest.mark.parametrize(
    ("setpoint", "reference", "target"), [(0.48, 0.45, 0.45), (None, None, None), (None, 0.4, 0.4)]
)
def test_the_force_target_is_the_force_reference_else_the_parameter(tmp_path, setpoint, reference, target):
    controller = {"name": "force"} if setpoint is None else {"name": "force", "force_setpoint": setpoint}
    exp = experiment("press", controller, contact={"point": [0.8, 0.0], "normal": [1.0, 0.0]})
    write_bag(tmp_path / "bag", experiment=exp, force=True, force_reference=reference)
    out = run_report(str(tmp_path / "bag"), "--out", str(tmp_path / "r"), "--no-figures")
    assert out.returncode == 0, out.stderr
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    assert m["force"]["setpoint_N"] == target
    if target is None:  # the bag does not say: no error is made up
        assert m["force"]["error_N"] is None
    else:
        assert m["force"]["error_N"] == pytest.approx(0.5 - target, abs=1e-5)


def test_a_real_time_bag_is_put_on_simulated_time_through_the_recorded_clock(tmp_path):
    """Wall stamps 1.8e9 s on, and a simulator that runs at half speed with a stall of
    0.3 s at t = 4 s: the metrics are those of the simulated signals all the same."""

    def wall(t: float) -> float:
        return 1.8e9 + 2.0 * t + (0.3 if t >= 4.0 else 0.0)

    bag = tmp_path / "bag"
    write_bag(bag, experiment={**experiment("rt", {"name": "sliding_mode"}), "mode": "realtime"}, wall=wall)
    out = run_report(str(bag), "--out", str(tmp_path / "r"), "--no-figures")
    assert out.returncode == 0, out.stderr
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    assert m["duration_s"] == pytest.approx(DURATION)
    assert m["joints"]["settling_time_s"] == pytest.approx([TAU * math.log(50)] * 2, abs=DT)
    exact_iae = [abs(s) * TAU * (1 - math.exp(-DURATION / TAU)) for s in SETPOINT]
    assert m["joints"]["iae_rad_s"] == pytest.approx(exact_iae, rel=1e-3)
    assert m["torque"]["control_energy_N2m2s"] == pytest.approx(
        [5 - math.sin(20) / 4, 4 * (5 + math.sin(20) / 4)], rel=1e-4
    )


def test_a_real_time_bag_from_a_stalling_recorder_has_no_steps_in_time(tmp_path):
    """A loaded machine: the simulator misses periods (wall stamps 2 s
    per simulated s) and the recorder stalls three times (60, 25 and 200 ms of sim time);
    when it resumes it logs the stall's true states first, then their clocks, as a
    recorder taking per-topic batches does. Every true state keeps its own step's time:
    200 Hz, strictly increasing, no sample twice, θ(t) the simulated curve."""
    from flexlink_msgs_py.bag.reader import read_run

    def wall(t: float) -> float:
        return 1.8e9 + 2.0 * t

    stalls = [(2.0, 2.06), (5.0, 5.025), (7.5, 7.7)]

    def logged(topic: str, t: float, log: float) -> float:
        for start, end in stalls:
            if start <= t < end:  # queued until the recorder resumes: states, then clocks
                return wall(end) - (5e-5 if topic == "/clock" else 1e-4) + (t - start) * 1e-7
        return log

    bag = tmp_path / "bag"
    exp = {**experiment("rt", {"name": "sliding_mode"}), "mode": "realtime"}
    write_bag(bag, experiment=exp, wall=wall, logged=logged)
    run = read_run(bag)
    t = run.true_state.t
    assert t.size == round(DURATION / DT) + 1
    np.testing.assert_allclose(np.diff(t), DT, atol=1e-9)
    theta = run.true_state.position[:, :2]
    expected = np.outer(1 - np.exp(-t / TAU), SETPOINT)
    np.testing.assert_allclose(theta, expected, atol=1e-12)
    out = run_report(str(bag), "--out", str(tmp_path / "r"), "--no-figures")
    assert out.returncode == 0, out.stderr
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    assert m["joints"]["settling_time_s"] == pytest.approx([TAU * math.log(50)] * 2, abs=DT)


def test_a_live_switch_is_read_and_named_in_the_report(tmp_path):
    from flexlink_msgs_py.bag.reader import read_run

    bag = tmp_path / "bag"
    write_bag(bag, experiment=experiment("swap", {"name": "sliding_mode"}), switch_at=4.0)
    assert read_run(bag).switches() == [(pytest.approx(4.0), "/inverse_dynamics_controller")]
    out = run_report(str(bag), "--out", str(tmp_path / "r"), "--no-figures")
    assert out.returncode == 0, out.stderr
    assert (
        "Live controller switches are marked on every time plot" in (tmp_path / "r" / "index.md").read_text()
    )


def test_the_figures_text_renders_and_no_title_is_clipped(tmp_path, monkeypatch):
    """Every figure of a run with a switch and a long name (issue 35's defects): no text
    with a combining mark (matplotlib draws θ̇'s dot apart from the θ, or not at all), the
    rate legend in mathtext, and every title inside its figure."""
    import unicodedata

    from matplotlib.text import Text

    from flexlink_control.studies import report as study

    bag = tmp_path / "bag"
    name = "sliding_mode_on_the_estimate_with_inverse_dynamics_on_standby"
    write_bag(bag, experiment=experiment(name, {"name": "sliding_mode"}), switch_at=4.0)
    figures = []
    close = study.plt.close
    monkeypatch.setattr(study.plt, "close", figures.append)
    study.report([bag], tmp_path / "r", animate=False, log=lambda *a: None)
    assert len(figures) >= 5
    labels = []
    for fig in figures:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        for text in fig.findobj(Text):
            shown = text.get_text()
            assert not any(unicodedata.combining(c) for c in shown), shown
        for ax in fig.axes:
            labels += [t.get_text() for t in (ax.get_legend().get_texts() if ax.get_legend() else [])]
            if ax.get_title():
                box = ax.title.get_window_extent(renderer)
                assert box.x0 >= 0, ax.get_title()
                assert box.x1 <= fig.bbox.x1, ax.get_title()
                assert box.y1 <= fig.bbox.y1, ax.get_title()
        close(fig)
    assert {r"$\dot{\theta}_{1}$", r"$\dot{\theta}_{2}$"} <= set(labels)
    index = (tmp_path / "r" / "index.md").read_text()
    assert "against the reference the controller followed" in index
    assert "vibration RMS, window [m; book: (5.86) units]" in index


def test_a_short_run_states_the_window_its_metrics_used(tmp_path):
    """A 10 s run: the last 5 s; the force over the last 2 s; both in the tables."""
    bag = tmp_path / "bag"
    exp = experiment("press", {"name": "force", "force_setpoint": 0.5}, contact={"point": [0.8, 0.0]})
    write_bag(bag, experiment=exp, force=True)
    out = run_report(str(bag), "--out", str(tmp_path / "r"), "--no-figures")
    assert out.returncode == 0, out.stderr
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    assert m["windows"]["steady_s"] == pytest.approx([5.0, 10.0])
    assert m["windows"]["force_s"] == pytest.approx([8.0, 10.0])
    index = (tmp_path / "r" / "index.md").read_text()
    assert "| 5–10 |" in index
    assert "N over 8–10 s" in index


def test_synthetic_force_run_gives_force_figures_and_error(tmp_path):
    bag = tmp_path / "bag"
    exp = experiment(
        "press",
        {"name": "force", "force_setpoint": 0.48},
        contact={"point": [0.8, 0.0], "normal": [1.0, 0.0], "stiffness": 1000.0},
    )
    write_bag(bag, experiment=exp, force=True)
    out = run_report(str(bag), "--out", str(tmp_path / "r"))
    assert out.returncode == 0, out.stderr
    for name in ("force.png", "tip_path.png", "arm.png", "arm.gif", "joints.png", "torques.png"):
        assert (tmp_path / "r" / "press" / name).stat().st_size > 1000, name
    (m,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    f = m["force"]
    assert f["mean_last_2s_N"] == pytest.approx(0.5, abs=1e-5)  # two whole periods of the sine
    assert f["error_N"] == pytest.approx(0.02, abs=1e-5)
    assert f["error_percent"] == pytest.approx(100 * 0.02 / 0.48, rel=1e-3)
    assert f["std_last_2s_N"] == pytest.approx(0.01 / math.sqrt(2), rel=1e-2)
    assert f["first_contact_s"] == pytest.approx(2.0)
    assert m["joints"]["settling_time_s"] == [None, None]  # the force law has no joint set-point


def test_several_bags_give_overlays_one_style_per_controller(tmp_path):
    for name, ctrl in (("a", "inverse_dynamics"), ("b", "energy")):
        write_bag(tmp_path / name, experiment=experiment(name, {"name": ctrl}))
    out = run_report(str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "r"), "--no-animation")
    assert out.returncode == 0, out.stderr
    for kind in ("joint_error", "first_modes", "torques"):
        assert (tmp_path / "r" / f"overlay_book_{kind}.png").is_file()
    assert (tmp_path / "r" / "a" / "model_term.png").is_file()  # inverse dynamics uses f̂
    assert not (tmp_path / "r" / "b" / "model_term.png").exists()  # energy has no model term
    runs = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    assert [r["name"] for r in runs] == ["a", "b"]


def test_bags_sharing_a_robot_file_overlay_under_its_stem(tmp_path):
    """A preset given as a file path (as launch.py records it: absolute) names the overlays
    by its stem; two files with one stem get two names, and nothing crashes."""
    robots = tmp_path / "robots"
    (robots / "other").mkdir(parents=True)
    for folder in (robots, robots / "other"):
        (folder / "my arm.yaml").write_text(preset_path("book").read_text())
    bags = []
    for name, folder in (("a", robots), ("b", robots), ("c", robots / "other"), ("d", robots / "other")):
        write_bag(
            tmp_path / name,
            experiment=experiment(name, {"name": "energy"}, preset=str(folder / "my arm.yaml")),
        )
        bags.append(str(tmp_path / name))
    out = run_report(*bags, "--out", str(tmp_path / "r"), "--no-animation")
    assert out.returncode == 0, out.stderr
    for label in ("my_arm", "my_arm_2"):
        for kind in ("joint_error", "first_modes", "torques"):
            assert (tmp_path / "r" / f"overlay_{label}_{kind}.png").is_file()
    assert (tmp_path / "r" / "index.md").is_file()


def test_a_bag_without_metadata_needs_the_setpoint_and_takes_it_from_the_command_line(tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag, experiment=None)
    out = run_report(str(bag), "--out", str(tmp_path / "r"))
    assert out.returncode == 2
    assert "--setpoint" in out.stderr
    assert "Traceback" not in out.stderr
    out = run_report(
        str(bag),
        "--out",
        str(tmp_path / "r"),
        "--no-figures",
        "--preset",
        "book",
        "--setpoint",
        *map(str, SETPOINT),
    )
    assert out.returncode == 0, out.stderr


@pytest.mark.parametrize(
    ("make", "message"),
    [
        ("missing_topics", "missing topic(s)"),
        ("empty_dir", "cannot read the bag"),
        ("no_such_dir", "not a rosbag2 directory"),
        ("corrupt_storage", "cannot read the bag"),
        ("killed_recorder", "rewrites what reached the disk into a new bag"),
        ("corrupt_metadata", "cannot read the bag"),
        ("wrong_preset", "preset 'single' has 3 coordinates"),
        ("malformed_metadata", "experiment metadata is malformed"),
    ],
)
def test_broken_bags_give_a_clear_message_and_exit_2(tmp_path, make, message):
    bag = tmp_path / "bag"
    if make == "missing_topics":
        write_bag(bag, experiment=experiment("x", {"name": "energy"}), topics=["/joint_states"])
        message = "missing topic(s) sim/true_state, joint_command (or effort_controller/commands)"
    elif make == "empty_dir":
        bag.mkdir()
    elif make == "corrupt_storage":
        write_bag(bag, experiment=experiment("x", {"name": "energy"}))
        (storage,) = bag.glob("*.mcap")
        data = storage.read_bytes()
        storage.write_bytes(data[: len(data) // 3])
    elif make == "killed_recorder":  # no metadata.yaml, the MCAP cut: scripts/recover_bag.py's case
        write_bag(bag, experiment=experiment("x", {"name": "energy"}))
        (bag / "metadata.yaml").unlink()
        (storage,) = bag.glob("*.mcap")
        storage.write_bytes(storage.read_bytes()[:-100])
        message = f"recorder was killed, `scripts/recover_bag.py {bag} NEW` rewrites what reached the disk"
    elif make == "corrupt_metadata":
        write_bag(bag, experiment=experiment("x", {"name": "energy"}))
        (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    elif make == "malformed_metadata":
        write_bag(bag, experiment={**experiment("x", {"name": "energy"}), "setpoint": ["up", "down"]})
    elif make == "wrong_preset":
        write_bag(bag, experiment=experiment("x", {"name": "energy"}))
        out = run_report(str(bag), "--out", str(tmp_path / "r"), "--preset", "single")
        assert out.returncode == 2
        assert "preset 'single' has 3 coordinates" in out.stderr
        assert "Traceback" not in out.stderr
        return
    out = run_report(str(bag), "--out", str(tmp_path / "r"))
    assert out.returncode == 2, out.stdout + out.stderr
    assert message in out.stderr, out.stderr
    assert "Traceback" not in out.stderr


@pytest.mark.parametrize(
    ("spans", "text"),
    [
        ([], "energy"),  # a bag without the recorder's spans: the experiment's controller
        ([("inverse_dynamics", 0.0, 2.0), ("sliding_mode", 2.001, 6.0)], "inverse_dynamics → sliding_mode"),
        ([("energy", 0.0, 8.0), ("/intruder", 1.0, 6.0)], "energy + /intruder"),
        ([("energy", 0.0, 3.0), ("energy", 4.0, 8.0)], "energy"),  # silent a while, then again
        ([("a", 0.0, 2.0), ("b", 1.99, 6.0), ("a", 6.0, 8.0)], "a → b → a"),  # a hand-over's overlap
    ],
)
def test_the_controller_column_names_who_commanded(spans, text):
    from flexlink_control.studies.report import commanded_by

    keys = ("controller", "from_s", "to_s")
    rows = [{**dict(zip(keys, s, strict=True)), "node": "/n", "commands": 1} for s in spans]
    assert commanded_by({"controller": "energy", "commanded_by": rows}) == text
