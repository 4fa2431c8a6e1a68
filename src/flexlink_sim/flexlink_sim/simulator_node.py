"""The simulator node: the arm model behind the topics a real arm's sensors give.

Publishes joint_states, strain, sim/true_state, end_effector, contact_wrench, arm_marker,
/clock and /diagnostics; subscribes effort_controller/commands (DESIGN.md §3–4).

* ``mode: realtime``: a wall-clock timer steps the arm at ``rate_hz`` with the latest
  command held. Past ``command_timeout`` the watchdog applies zero torque and reports
  WARN; it recovers when commands return. Header stamps are the node's clock (wall
  time); /clock carries the simulated time.
* ``mode: lockstep``: step k's measurements are published (stamps = /clock = k·dt), and
  the next command received answers them and advances the arm. The run starts once a
  command publisher is matched and every topic in ``lockstep_required_topics`` has a
  subscriber; nothing is ever republished, so the same run gives the same data.

A rejected command (wrong length, non-finite) is never applied: the last valid command
stays held and the rejection is counted and reported. A diverging state stops the
integration with an ERROR diagnostic; the node stays up and ``~/reset`` restores x0.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker

from flexlink_msgs_py import convert, names, qos, topics
from flexlink_msgs_py.ros_parameters import (
    ParameterError,
    as_float,
    as_float_list,
    as_int,
    as_int_list,
    as_str,
    declare,
    declare_mode,
)
from flexlink_msgs_py.runner import run_node

from .contact import ContactSurface
from .latency import LatencyHistogram
from .modes import ModeShapeError
from .node_model import declare_model
from .params import PresetError
from .simulator import Disturbance, MeasurementNoise, SimConfig, Simulator

__all__ = ["SimulatorNode", "main"]

_NS = 1_000_000_000


class SimulatorNode(Node):
    """See the module docstring. Raises ParameterError/PresetError on a bad configuration."""

    def __init__(self, name: str = "simulator", **kwargs: object):
        super().__init__(name, **kwargs)  # type: ignore[arg-type]
        self.model = declare_model(self, "robot preset name or parameter file path", report_warnings=True)
        n, N = self.model.n_links, self.model.n_coordinates
        self.mode = declare_mode(self)
        self.lockstep = self.mode == "lockstep"
        rate = as_float(
            "rate_hz",
            declare(self, "rate_hz", 1000.0, "control/step rate", units="Hz", float_range=(1.0, 20000.0)),
            1.0,
            20000.0,
        )
        substeps = as_int(
            "integration_substeps",
            declare(self, "integration_substeps", 1, "RK4 steps per control period", int_range=(1, 1000)),
            1,
            1000,
        )
        self.duration = as_float(
            "duration",
            declare(
                self, "duration", 0.0, "stop after this simulated time (0: run until shut down)", units="s"
            ),
            0.0,
        )
        q0 = np.zeros(N)
        qd0 = np.zeros(N)
        q0[:n] = as_float_list(
            "initial_positions",
            declare(self, "initial_positions", [0.0] * n, "initial joint angles θ(0)", units="rad"),
            n,
        )
        q0[n:] = as_float_list(
            "initial_modes",
            declare(self, "initial_modes", [0.0] * (N - n), "initial modal coordinates v(0)", units="m"),
            N - n,
        )
        qd0[:n] = as_float_list(
            "initial_velocities",
            declare(self, "initial_velocities", [0.0] * n, "initial joint rates", units="rad/s"),
            n,
        )
        dist = {
            key: np.array(
                as_float_list(
                    f"disturbance_{key}",
                    declare(self, f"disturbance_{key}", [0.0] * n, f"joint disturbance {text}", units=units),
                    n,
                )
            )
            for key, text, units in (
                ("constant", "constant part c", "N m"),
                ("amplitude", "cosine amplitude a", "N m"),
                ("frequency", "cosine frequency ω", "rad/s"),
                ("phase", "cosine phase φ", "rad"),
                ("noise_std", "Gaussian noise std, held per period", "N m"),
            )
        }
        gauge_links = as_int_list(
            "gauge_links",
            declare(self, "gauge_links", list(range(n)), "link (0-based) of each strain gauge"),
            0,
            n - 1,
        )
        gauge_x = as_float_list(
            "gauge_positions",
            declare(
                self,
                "gauge_positions",
                [0.0] * n,
                "abscissa of each gauge along its link (0 = base)",
                units="m",
            ),
            len(gauge_links),
            0.0,
        )
        gauges = tuple(zip(gauge_links, gauge_x, strict=True))
        G = len(gauges)

        def noise(key: str, count: int, units: str) -> np.ndarray:
            return np.array(
                as_float_list(
                    key,
                    declare(self, key, [0.0] * count, f"measurement noise std ({key})", units=units),
                    count,
                    0.0,
                )
            )

        sensor_noise = MeasurementNoise(
            position=noise("noise_position_std", n, "rad"),
            velocity=noise("noise_velocity_std", n, "rad/s"),
            strain=noise("noise_strain_std", G, "1/m"),
            strain_rate=noise("noise_strain_rate_std", G, "1/(m s)"),
        )
        contact = None
        contact_enabled = declare(self, "contact_enabled", False, "compliant surface (5.47) on or off")
        if not isinstance(contact_enabled, bool):
            raise ParameterError(
                f"parameter 'contact_enabled' must be true or false, got {contact_enabled!r}"
            )
        if contact_enabled:
            contact = ContactSurface(
                point=np.array(
                    as_float_list(
                        "contact_point",
                        declare(self, "contact_point", [0.6, 0.0], "a point p_e of the surface", units="m"),
                        2,
                    )
                ),
                normal=np.array(
                    as_float_list(
                        "contact_normal",
                        declare(self, "contact_normal", [1.0, 0.0], "inward normal η of the surface"),
                        2,
                    )
                ),
                stiffness=as_float(
                    "contact_stiffness",
                    declare(self, "contact_stiffness", 1000.0, "surface stiffness K_e", units="N/m"),
                    1e-9,
                ),
                damping=as_float(
                    "contact_damping",
                    declare(self, "contact_damping", 0.0, "surface damping", units="N s/m"),
                    0.0,
                ),
            )
        max_effort = as_float_list(
            "max_effort",
            declare(
                self, "max_effort", [100.0] * n, "actuator saturation per joint", units="N m", read_only=False
            ),
            n,
            1e-12,
        )
        self.command_timeout = as_float(
            "command_timeout",
            declare(
                self,
                "command_timeout",
                0.05,
                "watchdog: zero torque after this command age (realtime)",
                units="s",
                read_only=False,
                float_range=(1e-4, 60.0),
            ),
            1e-4,
            60.0,
        )
        self.resend_after = as_float(
            "lockstep_resend_s",
            declare(
                self,
                "lockstep_resend_s",
                1.0,
                "lockstep: re-send step k's messages while its answer has not come for this long "
                "(a sample can be lost to a subscriber while discovery settles); 0: never",
                units="s",
                float_range=(0.0, 60.0),
            ),
            0.0,
            60.0,
        )
        self.config = SimConfig(
            dt=1.0 / rate,
            substeps=substeps,
            x0=np.concatenate([q0, qd0]),
            max_effort=np.array(max_effort),
            gauges=gauges,
            disturbance=Disturbance(**dist),
            noise=sensor_noise,
            contact=contact,
            max_abs_coordinate=as_float(
                "max_abs_coordinate",
                declare(self, "max_abs_coordinate", 1e3, "divergence bound on |v|"),
                1e-12,
            ),
            max_abs_rate=as_float(
                "max_abs_rate", declare(self, "max_abs_rate", 1e4, "divergence bound on |q̇|"), 1e-12
            ),
            seed=as_int("seed", declare(self, "seed", 0, "seed of every noise source"), 0, 2**63 - 1),
        )
        try:
            self.sim = Simulator(self.model, self.config)
        except ValueError as exc:
            raise ParameterError(str(exc)) from exc
        self.frame_id = as_str("frame_id", declare(self, "frame_id", "base_link", "frame of the arm's base"))
        decimation = as_int(
            "marker_decimation",
            declare(
                self,
                "marker_decimation",
                0,
                "publish arm_marker every k steps; 0: about 30 Hz (a view needs no more, and each "
                "marker costs ~0.2 ms of the step)",
                int_range=(0, 100000),
            ),
            0,
            100000,
        )
        self.marker_decimation = decimation or max(1, round(rate / 30.0))
        self.required_subscribers = _subscriber_counts(
            declare(
                self,
                "lockstep_subscribers",
                [""],
                "lockstep: 'topic=count' subscribers each published topic needs before step 0",
            )
        )

        self.joint_names = names.joint_names(n)
        self.coordinate_names = names.coordinate_names(self.model.params.modes_per_link)
        self.gauge_names = names.gauge_names(gauge_links)
        state = qos.state_qos(self.lockstep)
        command = qos.LOCKSTEP_QOS if self.lockstep else qos.COMMAND_QOS
        self.pub = {
            topics.JOINT_STATES: self.create_publisher(JointState, topics.JOINT_STATES, state),
            topics.STRAIN: self.create_publisher(JointState, topics.STRAIN, state),
            topics.TRUE_STATE: self.create_publisher(JointState, topics.TRUE_STATE, state),
            topics.END_EFFECTOR: self.create_publisher(PointStamped, topics.END_EFFECTOR, state),
            topics.CONTACT_WRENCH: self.create_publisher(WrenchStamped, topics.CONTACT_WRENCH, state),
            topics.ARM_MARKER: self.create_publisher(
                Marker, topics.ARM_MARKER, qos.marker_qos(self.lockstep)
            ),
            topics.CLOCK: self.create_publisher(Clock, topics.CLOCK, qos.LOCKSTEP_QOS),
            topics.DIAGNOSTICS: self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.STATUS_QOS),
        }
        self.command_sub = self.create_subscription(
            Float64MultiArray, topics.EFFORT_COMMANDS, self.on_command, command
        )
        self.create_service(Trigger, "~/reset", self.on_reset)
        self.add_on_set_parameters_callback(self.on_set_parameters)

        self.command = np.zeros(n)
        self.last_command_wall: float | None = None
        self.watchdog_tripped = False
        self.counters = {
            "steps": 0,
            "rejected_commands": 0,
            "watchdog_trips": 0,
            "missed_periods": 0,
            "late_commands": 0,
            "commanded_steps": 0,
            "unexpected_commands": 0,
            "lockstep_resends": 0,
        }
        # real time: a step is late when no command arrived between the previous step's
        # publication and its tick; the latency of a command is its arrival minus the
        # publication of the newest state (Float64MultiArray carries no stamp, so a late
        # answer to an older state is timed against the newer one: a lower bound)
        self.latency = LatencyHistogram()
        self.window_latency = LatencyHistogram()  # since the last progress line (a trend)
        self._window_late = 0
        self._published_wall: float | None = None
        self._command_since_publish = False
        self.last_rejection = ""
        self.done = False
        self.finishing: float | None = None  # wall time the last step was published
        self.started = False
        self.awaiting_command = False
        self._last_tick: float | None = None
        self._wall_start = time.monotonic()
        self.create_timer(1.0, self.on_status_timer)
        self._last_step: list[tuple[str, object]] = []  # lockstep: what step k sent, to re-send
        self._last_sent = 0.0
        if self.lockstep:
            self._start_timer = self.create_timer(0.01, self.on_lockstep_start)
            if self.resend_after > 0:
                self.create_timer(min(0.1, self.resend_after), self.on_lockstep_resend_timer)
        else:
            self.create_timer(self.config.dt, self.on_realtime_tick)
        self.get_logger().info(
            f"{self.model.params.name}: {n} links, modes {list(self.model.params.modes_per_link)}, "
            f"{self.mode} at {rate:g} Hz" + (f", {self.duration:g} s" if self.duration else "")
        )

    # -- commands -----------------------------------------------------------------
    def on_command(self, msg: Float64MultiArray) -> None:
        try:
            tau = convert.read_effort_command(msg, self.model.n_links)
        except convert.ConversionError as exc:
            self.counters["rejected_commands"] += 1
            self.last_rejection = str(exc)
            self.publish_diagnostics(convert.WARN, f"rejected command: {exc}")
            tau = None
        if tau is not None:
            self.command = tau
            self.last_command_wall = time.monotonic()
            if not self.lockstep and self._published_wall is not None:
                self.latency.add(self.last_command_wall - self._published_wall)
                self.window_latency.add(self.last_command_wall - self._published_wall)
                self._command_since_publish = True
        if self.lockstep:
            if not self.awaiting_command:
                self.counters["unexpected_commands"] += 1
                return
            self.awaiting_command = False
            if self.finishing is not None:
                self._finish()  # the answer to the last step: recorded, not applied
                return
            self.advance(self.command)  # a rejected answer holds the last valid command

    # -- lockstep -----------------------------------------------------------------
    def on_lockstep_start(self) -> None:
        if self.started:
            return
        if self.command_sub.get_publisher_count() < 1:
            return
        if any(self.pub[t].get_subscription_count() < c for t, c in self.required_subscribers.items()):
            return
        self.started = True
        self._start_timer.cancel()
        self.get_logger().info("lockstep: controller matched, starting")
        self.publish_step()

    # -- real time ----------------------------------------------------------------
    def on_realtime_tick(self) -> None:
        now = time.monotonic()
        if self._last_tick is not None and now - self._last_tick > 1.5 * self.config.dt:
            self.counters["missed_periods"] += int((now - self._last_tick) / self.config.dt - 0.5)
        self._last_tick = now
        if not self.started:
            self.started = True
            self.publish_step()
            return
        if self.last_command_wall is None:  # no controller yet: zero torque, not a watchdog trip
            self.advance(np.zeros(self.model.n_links))
            return
        self.counters["commanded_steps"] += 1  # steps since the first command: what can be late
        if not self._command_since_publish:
            self.counters["late_commands"] += 1
        fresh = now - self.last_command_wall <= self.command_timeout
        if not fresh and not self.watchdog_tripped:
            self.watchdog_tripped = True
            self.counters["watchdog_trips"] += 1
            self.publish_diagnostics(
                convert.WARN, f"watchdog: no command for {self.command_timeout:g} s, applying zero torque"
            )
        elif fresh and self.watchdog_tripped:
            self.watchdog_tripped = False
            self.publish_diagnostics(convert.OK, "watchdog: commands are back")
        self.advance(self.command if fresh else np.zeros(self.model.n_links))

    # -- stepping and publishing --------------------------------------------------
    def advance(self, tau: np.ndarray) -> None:
        if self.done:
            return
        was_diverged = self.sim.diverged is not None
        self.sim.step(tau)
        self.counters["steps"] += 1
        if self.sim.diverged is not None and not was_diverged:
            self.get_logger().error(f"integration stopped: {self.sim.diverged}")
            self.publish_diagnostics(convert.ERROR, f"integration stopped: {self.sim.diverged}")
        if self.duration and self.sim.time >= self.duration - 0.5 * self.config.dt:
            self.finishing = time.monotonic()
            self.publish_step()
            if not self.lockstep:
                self._finish()
            return
        self.publish_step()

    def _finish(self) -> None:
        self.done = True
        wall = time.monotonic() - self._wall_start
        c = self.counters
        timing = ""
        if not self.lockstep:
            lat = self.latency.summary_us()
            timing = (
                f", late commands {c['late_commands']} of {c['commanded_steps']} steps since the first, "
                f"command latency p50 {lat['p50_us']} µs "
                f"p99 {lat['p99_us']} µs max {lat['max_us']} µs ({lat['count']} commands)"
            )
        elif c["lockstep_resends"]:
            timing = f", lockstep re-sends {c['lockstep_resends']}"
        self.get_logger().info(
            f"done: {self.sim.time:g} s simulated in {wall:.2f} s wall "
            f"({self.sim.time / wall:.2f}× real time); steps {c['steps']}, "
            f"missed periods {c['missed_periods']}, watchdog trips {c['watchdog_trips']}, "
            f"rejected commands {c['rejected_commands']}{timing}"
        )

    def publish_step(self) -> None:
        """Step k's topics. joint_states and strain (the sensors) always go out; the
        others only while someone subscribes: their messages cost ~10–30 µs each to build
        and send, of a 1 ms period (a subscriber matched later gets them from then on,
        as it would anyway)."""
        sim_ns = round(self.sim.time * _NS)
        stamp = sim_ns if self.lockstep else self.get_clock().now().nanoseconds
        idx = self.model.index
        meas = self.sim.measure()
        q, qd = self.sim.x[idx.q], self.sim.x[idx.qd]
        pub = self.pub
        sent: list[tuple[str, object]] = []  # lockstep: kept for a re-send
        keep = self.lockstep

        def send(topic: str, msg: object) -> None:
            pub[topic].publish(msg)
            if keep:
                sent.append((topic, msg))

        if pub[topics.CLOCK].get_subscription_count() or self.lockstep:
            send(topics.CLOCK, convert.clock(sim_ns))
        if pub[topics.TRUE_STATE].get_subscription_count():
            send(topics.TRUE_STATE, convert.joint_state(stamp, self.coordinate_names, q, qd))
        send(
            topics.STRAIN,
            convert.joint_state(
                stamp, self.gauge_names, meas.strain, meas.strain_rate, frame_id=self.frame_id
            ),
        )
        tip_wanted = pub[topics.END_EFFECTOR].get_subscription_count() > 0
        force_wanted = pub[topics.CONTACT_WRENCH].get_subscription_count() > 0
        if tip_wanted or force_wanted:
            p, force = self.sim.tip()
            if tip_wanted:
                send(topics.END_EFFECTOR, convert.point_stamped(stamp, self.frame_id, p))
            if force_wanted:
                send(topics.CONTACT_WRENCH, convert.wrench_stamped(stamp, self.frame_id, force))
        if (
            self.sim.step_index % self.marker_decimation == 0
            and pub[topics.ARM_MARKER].get_subscription_count()
        ):
            points = self.model.kinematics.link_points(q, 16)
            send(topics.ARM_MARKER, convert.arm_marker(stamp, self.frame_id, points))
        if self.lockstep:
            self.awaiting_command = True
        # joint_states last: in lockstep it is what a controller answers
        send(
            topics.JOINT_STATES,
            convert.joint_state(
                stamp, self.joint_names, meas.position, meas.velocity, self.sim.applied_effort
            ),
        )
        self._published_wall = self._last_sent = time.monotonic()
        self._command_since_publish = False
        if self.lockstep:
            self._last_step = sent

    def on_lockstep_resend_timer(self) -> None:
        """Lockstep, no answer to step k for ``lockstep_resend_s``: send step k again, the
        same messages. Measured: a suite split over two launchers stalled at step 0 in 3 of
        6 runs, because one controller never got the first estimate, though its subscription
        saw the estimator's publisher; neither a reader-side start barrier nor another
        executor stopped it. The nodes downstream take each stamp once (the estimator
        re-sends its estimate for a repeated stamp, a controller answers a stamp once), and
        the recorder drops the repeats, so a re-send changes no data."""
        if not self.started or not self.awaiting_command or self.done or not self._last_step:
            return
        now = time.monotonic()
        if now - self._last_sent < self.resend_after:
            return
        for topic, msg in self._last_step:
            self.pub[topic].publish(msg)
        self._last_sent = now
        self.counters["lockstep_resends"] += 1
        self.publish_diagnostics(
            convert.WARN,
            f"lockstep: no answer to step {self.sim.step_index} for {self.resend_after:g} s, re-sent it",
        )

    # -- status, reset, parameters --------------------------------------------------
    def status_values(self) -> dict[str, object]:
        wall = time.monotonic() - self._wall_start
        return {
            **self.counters,
            "sim_time_s": f"{self.sim.time:.6f}",
            "real_time_factor": f"{self.sim.time / wall:.3f}" if wall > 0 else "0",
            "watchdog_tripped": self.watchdog_tripped,
            **{f"command_latency_{k}": "" if v is None else v for k, v in self.latency.summary_us().items()},
            "diverged": self.sim.diverged or "",
            "last_rejection": self.last_rejection,
            "mode": self.mode,
        }

    def publish_diagnostics(self, level: bytes, message: str) -> None:
        status = convert.diagnostic_status(
            f"{self.get_fully_qualified_name()}",
            level,
            message,
            self.status_values(),
            hardware_id=self.model.params.name,
        )
        self.pub[topics.DIAGNOSTICS].publish(
            convert.diagnostic_array(self.get_clock().now().nanoseconds, [status])
        )

    def on_status_timer(self) -> None:
        if self.finishing is not None and not self.done and time.monotonic() - self.finishing > 2.0:
            self.get_logger().warning("no answer to the last step within 2 s")
            self._finish()
        if self.sim.diverged is not None:
            self.publish_diagnostics(convert.ERROR, f"integration stopped: {self.sim.diverged}")
        elif self.watchdog_tripped:
            self.publish_diagnostics(convert.WARN, "watchdog tripped: zero torque")
        else:
            self.publish_diagnostics(convert.OK, "running" if self.started else "waiting for a controller")
        if self.started and not self.done:
            wall = time.monotonic() - self._wall_start
            line = f"t = {self.sim.time:.2f} s ({self.sim.time / wall:.2f}× real time)"
            if not self.lockstep:  # this period's late steps and command latency: a trend
                late = self.counters["late_commands"] - self._window_late
                p99 = self.window_latency.percentile(99)
                line += f", last period: {late} late steps, latency p99 "
                line += "—" if p99 is None else f"{p99 * 1e6:.0f} µs"
                self._window_late = self.counters["late_commands"]
                self.window_latency = LatencyHistogram()
            self.get_logger().info(line)

    def flush(self, timeout_s: float = 2.0) -> None:
        """Wait until reliable subscribers have acknowledged everything published."""
        for pub in self.pub.values():
            pub.wait_for_all_acked(Duration(seconds=timeout_s))

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.sim.reset()
        self.command = np.zeros(self.model.n_links)
        response.success = True
        response.message = f"state reset to x0 at t = {self.sim.time:g} s"
        self.publish_diagnostics(convert.OK, response.message)
        return response

    def on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        n = self.model.n_links
        updates: dict[str, object] = {}
        try:
            for p in params:
                if p.name == "max_effort":
                    updates["max_effort"] = np.array(as_float_list(p.name, p.value, n, 1e-12))
                elif p.name == "command_timeout":
                    updates["command_timeout"] = as_float(p.name, p.value, 1e-4, 60.0)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if "max_effort" in updates:
            self.sim.config = self.config = dataclasses.replace(self.config, max_effort=updates["max_effort"])
        if "command_timeout" in updates:
            self.command_timeout = float(updates["command_timeout"])  # type: ignore[arg-type]
        return SetParametersResult(successful=True)


def _subscriber_counts(entries: object) -> dict[str, int]:
    """Parse ``["joint_states=2", "/clock=1"]``; only topics this node publishes."""
    if not isinstance(entries, list):
        raise ParameterError(f"parameter 'lockstep_subscribers' must be a list of strings, got {entries!r}")
    published = set(topics.SIMULATOR_TOPICS)
    counts: dict[str, int] = {}
    for entry in entries:
        if entry == "":
            continue
        topic, sep, count = str(entry).partition("=")
        if not sep or topic not in published or not count.isdigit():
            raise ParameterError(
                f"parameter 'lockstep_subscribers': {entry!r} is not 'topic=count' for a published topic "
                f"({', '.join(sorted(published))})"
            )
        counts[topic] = int(count)
    return counts


def main(args: list[str] | None = None) -> int:
    return run_node(
        SimulatorNode,
        "simulator",
        (ParameterError, PresetError, ModeShapeError),
        args=args,
        until=lambda node: node.done,
        before_destroy=lambda node: node.flush(),
    )


if __name__ == "__main__":
    raise SystemExit(main())
