"""Lifecycle glue shared by every controller node (the ros2_control way).

A controller node is a managed node around a pure law (:mod:`flexlink_control.interface`):

* **unconfigured → configure**: the law is built from the parameters, the inputs it
  needs are subscribed (``state_estimate`` or ``sim/true_state``; ``joint_states``;
  ``strain``), the command publisher is created. An inactive controller already follows
  the inputs, so it can take over at once.
* **activate**: the law is reset (integrals, inverse-kinematics iterates), then the
  controller answers every new input stamp with one ``effort_controller/commands``
  message, starting with the newest one it has that nobody has answered.
* **deactivate**: it stops answering.

Each controller keeps its status latched on ``controller_handoff`` (active or inactive,
and the last state stamp it answered). A controller being activated while another
still says "active" waits for that one's "inactive" before it answers, and then answers
only the stamps after the other's last one: so a switch never answers a step twice nor
skips one, whatever the order in which the messages arrive. (If the other never says
"inactive" within ``handoff_timeout``, it takes over with a warning.)

Only one controller is active at a time: ``scripts/switch_controller.py`` deactivates
the active one and activates the next. In lockstep, the simulator waits for the answer
to its step, so the switch costs no step and no step gets two answers; in real time the
simulator holds the last command (zero-order hold) while the switch happens.

Inputs with the same stamp are joined (an exact-time synchroniser) before the law runs.
On sim time, a jump of ``/clock`` (backwards, or forwards by more than 0.1 s) makes the
old stamps meaningless: the controller forgets what it and its peers answered and its
pending inputs, resets the law's internal states, and answers the new time from its
first stamp (without this it would wait, commanding nothing, until the new time passed
the old one).
Invalid messages are rejected with a diagnostic; gains and limits can be set at run
time and are refused with a reason when invalid. If the law fails or returns a
non-finite torque, the node commands zero torque and reports it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from flexlink_msgs_py import convert, names, qos, topics
from flexlink_msgs_py.clock_jumps import describe_jump, watch_clock_jumps
from flexlink_msgs_py.lockstep import MatchGate
from flexlink_msgs_py.ros_parameters import (
    ParameterError,
    as_float,
    as_float_list,
    as_int,
    as_str,
    declare,
    declare_mode,
)
from flexlink_sim.node_model import declare_model

from .interface import Controller, Reference, Sample

__all__ = ["INITIAL_STATES", "STATE_TOPICS", "ControllerNode"]

STATE_TOPICS = topics.STATE_SOURCES
INITIAL_STATES = ("active", "inactive", "unconfigured")
_MAX_PENDING = 64  # stamps waiting for their other inputs
_CLOCK_JUMP_FORWARD_S = 0.1  # a forward jump of sim time larger than this resets, as one backwards


class ControllerNode(LifecycleNode):
    """Base class: a subclass declares its gains and builds its law.

    Subclasses set :attr:`gain_parameters` (names of its run-time settable parameters,
    declared in their ``__init__`` before calling :meth:`start`) and implement
    :meth:`make_law` and :meth:`make_gains`.
    """

    gain_parameters: ClassVar[tuple[str, ...]] = ()

    def __init__(self, name: str, **kwargs: Any):
        super().__init__(name, **kwargs)
        self.model = declare_model(self, "the model the controller believes in")
        n = self.model.n_links
        self.lockstep = declare_mode(self) == "lockstep"
        self.state_source = as_str(
            "state_source",
            declare(self, "state_source", "truth", "where the full state comes from: estimate | truth"),
            tuple(STATE_TOPICS),
        )
        self.setpoint = np.array(
            as_float_list(
                "setpoint",
                declare(
                    self,
                    "setpoint",
                    [0.0] * n,
                    "θ_d when no joint_reference is received",
                    units="rad",
                    read_only=False,
                ),
                n,
            )
        )
        self.max_effort = np.array(
            as_float_list(
                "max_effort",
                declare(
                    self,
                    "max_effort",
                    [100.0] * n,
                    "command saturation per joint",
                    units="N m",
                    read_only=False,
                ),
                n,
                1e-12,
            )
        )
        self.required_subscribers = as_int(
            "lockstep_command_subscribers",
            declare(
                self,
                "lockstep_command_subscribers",
                1,
                "lockstep: matched subscribers the command topic needs before the first answer",
                int_range=(0, 100),
            ),
            0,
            100,
        )
        self.initial_state = as_str(
            "initial_state",
            declare(
                self, "initial_state", "active", "state reached at start: active | inactive | unconfigured"
            ),
            INITIAL_STATES,
        )
        self.law: Controller | None = None
        self.active = False
        self.reference: Reference | None = None
        self.latest: tuple[int, Sample] | None = None
        self.last_answered: int | None = None
        self.peers: dict[str, convert.ControllerStatus] = {}
        self.handoff_timeout = as_float(
            "handoff_timeout",
            declare(
                self,
                "handoff_timeout",
                2.0 if self.lockstep else 0.005,
                "on activation, how long to wait for an active controller to stop "
                "(lockstep 2 s: no step may be answered twice; real time 5 ms: the commands must flow)",
                units="s",
                float_range=(0.0, 60.0),
            ),
            0.0,
            60.0,
        )
        self._awaiting_handoff = False  # active, holding until the active one says it stopped
        self.counters = {
            "commands": 0,
            "rejected_inputs": 0,
            "rejected_references": 0,
            "saturated": 0,
            "law_errors": 0,
            "activations": 0,
            "double_answers": 0,
            "time_jumps": 0,
        }
        self._pending: dict[int, dict[str, Any]] = {}
        self._entities: list[Any] = []
        self.joint_names = names.joint_names(n)
        self.coordinate_names = names.coordinate_names(self.model.params.modes_per_link)
        self.first_answer: int | None = None  # the first stamp answered since activation
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._handoff_timer: Any = None
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.STATUS_QOS)
        self.create_timer(1.0, self.on_status_timer, clock=self._steady)
        self.clock_jumps = watch_clock_jumps(self, self.on_clock_jump, _CLOCK_JUMP_FORWARD_S)

    @property
    def lifecycle_state(self) -> tuple[int, str]:
        """(id, label) of the current primary state, e.g. ``(3, "active")``
        (lifecycle_msgs/State ids); rclpy has no public getter."""
        state_id, label = self._state_machine.current_state
        return int(state_id), str(label)

    # -- for subclasses ---------------------------------------------------------------
    def make_gains(self, values: Mapping[str, Any]) -> Any:
        """Validated gains from parameter values (raise ParameterError or ValueError)."""
        raise NotImplementedError

    def make_law(self, gains: Any) -> Controller:
        raise NotImplementedError

    def configure_extra(self) -> None:
        """Extra subscriptions of a subclass (created on configure)."""

    def start(self) -> None:
        """Validate run-time parameter changes from now on and reach ``initial_state``;
        call at the end of the subclass's ``__init__``, after its declarations."""
        self.add_on_set_parameters_callback(self.on_set_parameters)
        if self.initial_state != "unconfigured":
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise ParameterError(f"{self.get_name()}: configure failed (see the log)")
            if self.initial_state == "active":
                self.trigger_activate()

    def gain_values(self, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
        values = {name: self.get_parameter(name).value for name in self.gain_parameters}
        values.update(overrides or {})
        return values

    # -- lifecycle --------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.law = self.make_law(self.make_gains(self.gain_values()))
        except (ParameterError, ValueError) as exc:
            self.get_logger().error(f"configure: {exc}")
            return TransitionCallbackReturn.FAILURE
        command_qos = qos.LOCKSTEP_QOS if self.lockstep else qos.COMMAND_QOS
        self.command_pub = self.create_lifecycle_publisher(
            Float64MultiArray, topics.EFFORT_COMMANDS, command_qos
        )
        self.handoff_pub = self.create_publisher(DiagnosticStatus, topics.CONTROLLER_HANDOFF, qos.HANDOFF_QOS)
        self.gate = MatchGate(self, [(self.command_pub, self.required_subscribers if self.lockstep else 0)])
        state_qos = qos.state_qos(self.lockstep)
        self._kinds: list[str] = []
        if "state" in self.law.inputs:
            self._subscribe("state", STATE_TOPICS[self.state_source], self.coordinate_names, state_qos)
        if "joints" in self.law.inputs:
            self._subscribe("joints", topics.JOINT_STATES, self.joint_names, state_qos)
        if "strain" in self.law.inputs:
            self._subscribe("strain", topics.STRAIN, self.strain_gauges(), state_qos)
        self._entities += [
            self.create_subscription(
                JointTrajectory, topics.JOINT_REFERENCE, self.on_reference, qos.COMMAND_QOS
            ),
            self.create_subscription(
                DiagnosticStatus, topics.CONTROLLER_HANDOFF, self.on_handoff, qos.HANDOFF_QOS
            ),
            self.handoff_pub,
        ]
        self.configure_extra()
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        assert self.law is not None
        self.law.reset()
        result = super().on_activate(state)
        self.active = True
        self.counters["activations"] += 1
        self.first_answer = None
        self.publish_status()
        if self.others_active():
            # wait for the active one's "inactive" (on_handoff), at most handoff_timeout
            self._awaiting_handoff = True
            self._handoff_timer = self.create_timer(
                self.handoff_timeout, self.on_handoff_timeout, clock=self._steady
            )
        else:
            self.start_answering()
        return result

    def others_active(self) -> list[str]:
        return sorted(name for name, st in self.peers.items() if st.active)

    def start_answering(self) -> None:
        """Answer the newest unanswered stamp, then every new one."""
        self._stop_handoff_timer()
        self._awaiting_handoff = False
        self.get_logger().info(f"active after stamp {self.floor()}")
        if self.latest is not None and self._unanswered(self.latest[0]):
            self.gate.call(self.answer, *self.latest)

    def on_handoff_timeout(self) -> None:
        if not self.active or not self._awaiting_handoff:
            self._stop_handoff_timer()
            return
        others = self.others_active()
        text = f"{', '.join(others)} still active after {self.handoff_timeout:g} s: taking over"
        if self.lockstep:  # two answers per step would break the lockstep
            self.get_logger().warning(text)
            self.publish_diagnostics(convert.WARN, f"took over from {', '.join(others)}, still active")
        else:  # real time: a brief overlap is harmless (the simulator holds the newest command)
            self.get_logger().info(text)
        self.start_answering()

    def _stop_handoff_timer(self) -> None:
        if self._handoff_timer is not None:
            self.destroy_timer(self._handoff_timer)
            self._handoff_timer = None

    def publish_status(self) -> None:
        last = self.last_answered if self.last_answered is not None else -1
        status = convert.ControllerStatus(self.get_fully_qualified_name(), self.active, last)
        self.handoff_pub.publish(convert.controller_status(status))

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self.gate.pending = None
        self._awaiting_handoff = False
        self._stop_handoff_timer()
        self.publish_status()
        self.get_logger().info(f"inactive after stamp {self.last_answered}")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.active:
            self.active = False
            self.publish_status()
        self._teardown()
        return super().on_shutdown(state)

    def _teardown(self) -> None:
        for entity in self._entities:
            if hasattr(entity, "publish"):
                self.destroy_publisher(entity)
            else:
                self.destroy_subscription(entity)
        if getattr(self, "command_pub", None) is not None:
            self.destroy_lifecycle_publisher(self.command_pub)
            self.command_pub = None
        self._entities = []
        self._pending.clear()
        self.law = None
        self.latest = None

    # -- inputs -----------------------------------------------------------------------
    def strain_gauges(self) -> list[str]:
        """Names of the gauge used for each joint's strain (subclasses that use strain)."""
        return names.gauge_names(range(self.model.n_links))

    def _subscribe(self, kind: str, topic: str, wanted: list[str], profile: Any) -> None:
        def on_message(msg: JointState) -> None:
            self.on_input(kind, msg, wanted)

        self._entities.append(self.create_subscription(JointState, topic, on_message, profile))
        self._kinds.append(kind)

    def on_input(self, kind: str, msg: JointState, wanted: list[str]) -> None:
        try:
            sample = convert.read_joint_state(msg, wanted)
        except convert.ConversionError as exc:
            self.counters["rejected_inputs"] += 1
            self.publish_diagnostics(convert.WARN, f"rejected {kind} input: {exc}")
            return
        stamp = sample.stamp_ns
        if self.latest is not None and stamp <= self.latest[0]:
            return  # older than what we have (or a duplicate): one answer per new stamp
        parts = self._pending.setdefault(stamp, {})
        parts[kind] = sample
        if len(parts) < len(self._kinds):
            if len(self._pending) > _MAX_PENDING:
                del self._pending[min(self._pending)]
            return
        for old in [s for s in self._pending if s <= stamp]:
            del self._pending[old]
        self.on_sample(stamp, self._join(stamp, parts))

    def _join(self, stamp: int, parts: Mapping[str, Any]) -> Sample:
        n, t = self.model.n_links, stamp * 1e-9
        strain = parts["strain"].position if "strain" in parts else None
        if "state" in parts:
            q, qd = parts["state"].position, parts["state"].velocity
            return Sample(t, q[:n], qd[:n], q=q, qd=qd, strain=strain)
        joints = parts["joints"]
        return Sample(t, joints.position, joints.velocity, strain=strain)

    def on_sample(self, stamp: int, sample: Sample) -> None:
        self.latest = (stamp, sample)
        if self.active and not self._awaiting_handoff and self._unanswered(stamp):
            # lockstep: the answer waits until every command subscriber is matched
            self.gate.call(self.answer, stamp, sample)

    @property
    def handoff_stamp(self) -> int | None:
        """The last stamp any other controller answered (from their latched statuses)."""
        answered = [st.last_answered_ns for st in self.peers.values() if st.last_answered_ns >= 0]
        return max(answered) if answered else None

    def floor(self) -> int:
        """Stamps up to this one are answered (by us or by the controller before us)."""
        known = [s for s in (self.last_answered, self.handoff_stamp) if s is not None]
        return max(known) if known else -1

    def _unanswered(self, stamp: int) -> bool:
        return stamp > self.floor()

    def on_clock_jump(self, delta_s: float) -> None:
        """Sim time jumped: start over on the new time (see the module docstring)."""
        if self.latest is None and self.last_answered is None and not self._pending:
            return  # nothing was built on the old time
        self.latest = None
        self._pending.clear()
        self.last_answered = None
        self.first_answer = None
        self.peers = {n: dataclasses.replace(st, last_answered_ns=-1) for n, st in self.peers.items()}
        if getattr(self, "gate", None) is not None:
            self.gate.pending = None
        if self.law is not None:
            self.law.reset()
            self.publish_status()
        self.counters["time_jumps"] += 1
        self.publish_diagnostics(convert.WARN, f"{describe_jump(delta_s)}: answering the new time afresh")

    def on_handoff(self, msg: DiagnosticStatus) -> None:
        try:
            status = convert.read_controller_status(msg)
        except convert.ConversionError as exc:
            self.counters["rejected_inputs"] += 1
            self.publish_diagnostics(convert.WARN, f"rejected {exc}")
            return
        if status.name == self.get_fully_qualified_name():
            return
        self.peers[status.name] = status
        stamp = status.last_answered_ns
        if stamp < 0:
            self._handoff_received()
            return
        if self.active and self.first_answer is not None and stamp >= self.first_answer:
            # another controller answered a stamp we answered too (it was active with us)
            self.counters["double_answers"] += 1
            self.publish_diagnostics(convert.WARN, f"{status.name} also answered stamp {stamp}")
        self._handoff_received()

    def _handoff_received(self) -> None:
        if self.active and self._awaiting_handoff and not self.others_active():
            self.start_answering()

    def on_reference(self, msg: JointTrajectory) -> None:
        try:
            self.reference = Reference(*convert.read_joint_reference(msg, self.joint_names))
        except (convert.ConversionError, ValueError) as exc:
            self.counters["rejected_references"] += 1
            self.publish_diagnostics(convert.WARN, f"rejected joint_reference: {exc}")

    # -- the answer -------------------------------------------------------------------
    def answer(self, stamp: int, sample: Sample) -> None:
        if not self.active or not self._unanswered(stamp) or self.law is None:
            return
        reference = self.reference or Reference.setpoint(self.setpoint)
        try:
            tau = self.law.compute(sample, reference).tau
            if not np.all(np.isfinite(tau)):
                raise ValueError(f"non-finite torque {tau}")
        except (ValueError, np.linalg.LinAlgError) as exc:
            self.counters["law_errors"] += 1
            self.publish_diagnostics(convert.ERROR, f"control law failed, commanding zero torque: {exc}")
            tau = np.zeros(self.model.n_links)
        clipped = np.clip(tau, -self.max_effort, self.max_effort)
        if np.any(clipped != tau):
            self.counters["saturated"] += 1
        self.command_pub.publish(convert.effort_command(clipped))
        self.last_answered = stamp
        if self.first_answer is None:
            self.first_answer = stamp
        self.counters["commands"] += 1

    # -- parameters and status --------------------------------------------------------
    def on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        n = self.model.n_links
        setpoint, max_effort = self.setpoint, self.max_effort
        overrides = {p.name: p.value for p in params if p.name in self.gain_parameters}
        try:
            for p in params:
                if p.name == "setpoint":
                    setpoint = np.array(as_float_list("setpoint", p.value, n))
                elif p.name == "max_effort":
                    max_effort = np.array(as_float_list("max_effort", p.value, n, 1e-12))
            gains = self.make_gains(self.gain_values(overrides)) if overrides else None
        except (ParameterError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.setpoint, self.max_effort = setpoint, max_effort
        if gains is not None and self.law is not None:
            self.law.gains = gains  # type: ignore[attr-defined]
        return SetParametersResult(successful=True)

    def publish_diagnostics(self, level: bytes, message: str) -> None:
        values: dict[str, object] = dict(self.counters)
        values["state"] = self.lifecycle_state[1]
        status = convert.diagnostic_status(self.get_fully_qualified_name(), level, message, values)
        self.diag_pub.publish(convert.diagnostic_array(self.get_clock().now().nanoseconds, [status]))

    def on_status_timer(self) -> None:
        if self.law is None:
            text = "unconfigured"
        elif not self.active:
            text = "inactive"
        else:
            text = "running" if self.counters["commands"] else f"waiting for state ({self._waiting_on()})"
        self.publish_diagnostics(convert.OK, text)

    def _waiting_on(self) -> str:
        """What an active controller that has not answered yet has seen, for its status."""
        subs = [e for e in self._entities if hasattr(e, "get_publisher_count")][: len(self._kinds)]
        seen = ", ".join(f"{s.topic_name}: {s.get_publisher_count()} publishers" for s in subs)
        latest = "none" if self.latest is None else str(self.latest[0])
        held = self.gate.pending is not None
        pending = f"; answer held for {self.required_subscribers} command subscribers" if held else ""
        return f"{seen}; newest stamp {latest}{pending}"
