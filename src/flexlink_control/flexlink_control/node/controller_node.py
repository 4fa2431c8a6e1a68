"""The controller node: it hosts any law plugin (:mod:`flexlink_control.laws.plugins`).

    .venv/bin/controller --ros-args -p controller:=NAME -p preset:=deluca ...
    ros2 run flexlink_control controller --ros-args -p controller:=NAME ...
    ros2 run flexlink_control inverse_dynamics ...      # the built-in laws by name

Lifecycle glue, the ros2_control way. **configure** builds
the pure law (:mod:`flexlink_control.laws.protocol`) from the table (:mod:`flexlink_control.node.spec`)
and creates what its topology names (:class:`~flexlink_control.node.io.ControllerIO`), so
an inactive controller follows the inputs. **activate** resets the law, then every new input
stamp (joined by :class:`~flexlink_control.node.torque_command.InputTracker`) gets one command, with the
reference it followed, from the newest one nobody answered
(:class:`~flexlink_control.node.handover.HandoverLedger` judges a switch). **deactivate** stops the
answers. A jump of ``/clock`` forgets the old stamps and resets the law. Bad messages and
parameter changes are refused with a reason; a law that fails commands zero torque; answers
slower than the period in real time are a WARN, all on /diagnostics (docs/controllers.md)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from flexlink_control.laws import plugins
from flexlink_control.laws.protocol import Controller, Reference, Sample
from flexlink_control.node import spec
from flexlink_control.node.handover import HandoverLedger
from flexlink_control.node.io import ControllerIO
from flexlink_control.node.torque_command import InputTracker, command_torque
from flexlink_msgs_py import names, qos, topics
from flexlink_msgs_py.codec import convert
from flexlink_msgs_py.codec.handoff_status import ControllerStatus
from flexlink_msgs_py.errors import ConfigurationError, FlexlinkError
from flexlink_msgs_py.parameters.on_node import NodeParameters, given_parameters
from flexlink_msgs_py.parameters.table import LOCKED_REASON, ParameterError, ParamTable
from flexlink_msgs_py.runtime.clock_jumps import clock_publishers, describe_jump, watch_clock_jumps
from flexlink_msgs_py.runtime.hosting import Hosting
from flexlink_msgs_py.runtime.pinning import PinnedInputs
from flexlink_msgs_py.runtime.runner import run_node
from flexlink_msgs_py.runtime.sources import parse_sources
from flexlink_msgs_py.runtime.stamps import FutureStamps
from flexlink_sim.model.params import effort_beyond_limit
from flexlink_sim.node.robot_parameters import FIRST, declare_model

__all__ = ["REFERENCE_READERS", "ControllerNode", "PluginControllerNode", "main"]

#: the reference topics a plugin may ask for (its ``references``): topic → (message type,
#: reader of the value its law's method takes)
REFERENCE_READERS: dict[str, tuple[type, Callable[[Any], Any]]] = {
    topics.FORCE_REFERENCE: (WrenchStamped, convert.read_force_reference),
}

_CLOCK_JUMP_FORWARD_S = 0.1  # a forward jump of sim time larger than this resets, as one backwards


class ControllerNode(LifecycleNode):
    """Base class: hosts a controller plugin (:mod:`flexlink_control.laws.plugins`) named by
    :attr:`controller`, else by the node's ``controller`` parameter; calls :meth:`start`
    at the end of a subclass's ``__init__``; :meth:`make_law` may be overridden."""

    controller: str = ""

    def __init__(self, name: str, hosting: Hosting | None = None, **kwargs: Any):
        super().__init__(name, **kwargs)
        if hosting is not None:  # a node of the real-time host (flexlink_msgs_py.runtime.hosting)
            hosting.join(self.get_fully_qualified_name())
        self.plugin = plugins.get(self.controller or str(given_parameters(self).get("controller", "")))
        self.controller = self.plugin.name
        unknown = set(self.plugin.references) - set(REFERENCE_READERS)
        if unknown:
            raise plugins.PluginError(
                f"controller {self.controller!r} asks for reference topics {sorted(unknown)}; "
                f"the host reads {sorted(REFERENCE_READERS)}"
            )
        table = spec.table(self.controller)
        self.model, mode, self.robot_origin = declare_model(self, table, kernels=spec.KERNELS)
        self.lockstep = mode == "lockstep"
        sizes = {"n": self.model.n_links, "lockstep": int(self.lockstep)}
        self.params = NodeParameters(self, table.without(*FIRST), sizes, self.on_parameters)
        self.ledger = HandoverLedger(self.get_fully_qualified_name(), self.controller)
        topology = spec.topology(self.controller, self.params.values)
        sources = parse_sources(self.params["input_sources"], topology.subscribes)
        warn = partial(self.publish_diagnostics, convert.WARN)
        pinned = PinnedInputs(self, sources, warn)
        self.io = ControllerIO(self, self.lockstep, Clock(clock_type=ClockType.STEADY_TIME), hosting, pinned)
        self.law: Controller | None = None
        self.inputs: InputTracker | None = None  # both built on configure
        self.schedule = spec.reference_schedule(self.model, self.params.values)  # set-point, trajectories
        self.reference_time = 0.0  # the newest input's stamp [s]: "now" of a joint_reference stamped 0
        problem = effort_beyond_limit(self.params["max_effort"], self.model.params)
        if problem is not None:
            raise ParameterError(f"parameter 'max_effort': {problem}")
        self._limit = np.array(self.params["max_effort"])
        self.future_stamps = FutureStamps(self.params["max_stamp_lead"])
        keys = (
            *("commands", "rejected_inputs", "accepted_references", "rejected_references"),
            *("saturated", "law_errors", "time_jumps", "future_inputs"),
        )
        self._counts = dict.fromkeys(keys, 0)
        self.create_timer(1.0, self.on_status_timer, clock=self.io.steady)
        self.clock_jumps = watch_clock_jumps(self, self.on_clock_jump, _CLOCK_JUMP_FORWARD_S)

    @property
    def lifecycle_state(self) -> tuple[int, str]:
        """(id, label) of the primary state, e.g. ``(3, "active")``; rclpy has no getter."""
        return int(self._state_machine.current_state[0]), str(self._state_machine.current_state[1])

    def make_law(self, gains: Any) -> Controller:
        assert self.plugin.make_law is not None
        return self.plugin.make_law(self.model, gains, self.params.values)

    def configure_extra(self) -> None:
        """The plugin's reference topics (created on configure, handed to ``io.add``); a
        subclass may add its own."""
        for topic, method in self.plugin.references.items():
            msg_type, read = REFERENCE_READERS[topic]

            def on_reference(msg: Any, topic: str = topic, read: Any = read, method: str = method) -> None:
                if self.refuses_references(topic):
                    return
                try:
                    value = read(msg)
                    if self.law is not None:
                        getattr(self.law, method)(value)
                except (FlexlinkError, ValueError) as exc:
                    self.reject("rejected_references", f"rejected {topic}: {exc}")

            self.io.add(self.create_subscription(msg_type, topic, on_reference, qos.COMMAND_QOS))

    def strain_gauges(self) -> list[str]:  # each joint's gauge: the plugin's row, else each base
        named = self.plugin.strain_gauges
        return list(self.params[named]) if named else names.gauge_names(range(self.model.n_links))

    def start(self) -> None:
        """Reach ``initial_state``; call at the end of the subclass's ``__init__``."""
        self.get_logger().info(self.robot_origin)
        initial = self.params["initial_state"]
        if initial != "unconfigured":
            self._configure_error: Exception | None = None
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                if self._configure_error is not None:
                    raise self._configure_error  # a bug, with its traceback
                raise ParameterError(f"{self.get_name()}: configure failed (see the log)")
            if initial == "active":
                self.trigger_activate()
        self._started = True

    def refused_when_locked(self, transition: str) -> bool:
        """Whether ``transition`` is refused: the suite is locked and the node has
        started (its initial state is the one it keeps; shutdown is always taken)."""
        if not (self.params.locked and getattr(self, "_started", False)):
            return False
        text = f"refused {transition}: {LOCKED_REASON}"
        self.get_logger().warning(text)
        self.publish_diagnostics(convert.WARN, text)
        return True

    def refuses_references(self, topic: str) -> bool:
        """Whether a reference on ``topic`` is refused: the suite is locked (a run nobody
        may steer; the experiment's own set-point and trajectories stand). Counted in
        ``rejected_references`` and said with the reason."""
        if not self.params.locked:
            return False
        self.reject("rejected_references", f"rejected {topic}: {LOCKED_REASON}")
        return True

    # -- lifecycle --------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.refused_when_locked("configure"):
            return TransitionCallbackReturn.FAILURE
        try:
            return self._configure(state)
        except ConfigurationError as exc:
            self.get_logger().error(f"configure: {exc}")
            self._configure_error = exc  # at start-up, start() raises it: one line, exit 2
            return TransitionCallbackReturn.FAILURE
        except Exception as exc:  # rclpy's lifecycle swallows it: start() raises it again
            self._configure_error = exc
            raise

    def _configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        law = self.law = self.make_law(spec.make_gains(self.controller, self.params.values))
        io = spec.topology(self.controller, self.params.values, self.get_parameter("use_sim_time").value)
        kinds = self.io.configure(io, law.inputs, self.strain_gauges(), self.params.values, self)
        self.inputs = InputTracker(kinds, self.model.n_links)  # 64 stamps may wait for their other inputs
        self.configure_extra()
        result = super().on_configure(state)
        # "inactive" on controller_handoff from the start: the simulator knows a standby
        # controller as a hand-over peer, and holds (not refuses) its first command if that
        # arrives before its "active" (two topics, no order between them)
        self.publish_status()
        return result

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.refused_when_locked("activate"):
            return TransitionCallbackReturn.FAILURE
        assert self.law is not None
        self.law.reset()
        result = super().on_activate(state)
        must_wait = self.ledger.activate()
        self.publish_status()
        if must_wait:  # for the active one's "inactive" (on_handoff), at most handoff_timeout
            self.io.start_timer(self.params["handoff_timeout"], self.on_handoff_timeout)
        else:
            self.start_answering()
        return result

    def start_answering(self) -> None:
        """Answer the newest unanswered stamp, then every new one."""
        self.io.stop_timer()
        self.ledger.start_answering()
        self.get_logger().info(f"active after stamp {self.ledger.floor()}")
        latest = self.inputs.latest if self.inputs is not None else None
        if latest is not None and self.ledger.unanswered(latest[0]) and self.io.gate is not None:
            self.io.gate.call(self.answer, *latest)

    def on_handoff_timeout(self) -> None:
        if not self.ledger.active or not self.ledger.awaiting_handoff:
            self.io.stop_timer()
            return
        others = ", ".join(self.ledger.others_active())
        text = f"{others} still active after {self.params['handoff_timeout']:g} s: taking over"
        if self.lockstep:  # two answers per step would break the lockstep
            self.get_logger().warning(text)
            self.publish_diagnostics(convert.WARN, f"took over from {others}, still active")
        else:  # real time: a brief overlap is harmless (the simulator holds the newest command)
            self.get_logger().info(text)
        self.start_answering()

    def publish_status(self) -> None:
        self.io.publish_status(self.ledger.status())

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.refused_when_locked("deactivate"):
            return TransitionCallbackReturn.FAILURE
        self.ledger.deactivate()
        self.io.drop_pending()
        self.io.stop_timer()
        self.publish_status()
        self.get_logger().info(f"inactive after stamp {self.ledger.last_answered}")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.refused_when_locked("cleanup"):
            return TransitionCallbackReturn.FAILURE
        self.io.teardown()
        self.law, self.inputs = None, None
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.ledger.active:
            self.ledger.deactivate()
            self.publish_status()
        self.io.teardown()
        self.law, self.inputs = None, None
        return super().on_shutdown(state)

    def reject(self, counter: str, reason: str) -> None:
        """An input message could not be read (``io`` says which and why)."""
        self._counts[counter] += 1
        self.publish_diagnostics(convert.WARN, reason)

    def accept_reference(self, start: float, times: Sequence[float]) -> None:
        """A joint_reference is scheduled: counted, and said at once on /diagnostics (what
        ``scripts/send_trajectory.py`` waits for; a refusal is said by :meth:`reject`)."""
        self._counts["accepted_references"] += 1
        text = f"accepted joint_reference: {len(times)} point(s) over {times[-1]:g} s from t = {start:.6f} s"
        self.publish_diagnostics(convert.OK, text)

    def on_sample(self, kind: str, sample: convert.JointSample) -> None:
        ahead = self.future_stamps.ahead_s(sample.stamp_ns, self.get_clock().now().nanoseconds)
        if ahead is not None:  # never answered, never remembered: later inputs go on
            self._counts["future_inputs"] += 1
            if self.future_stamps.warn_due(time.monotonic()):
                self.publish_diagnostics(
                    convert.WARN,
                    f"refused a {kind} input stamped {ahead:.6g} s ahead of this node's clock "
                    f"(max_stamp_lead {self.params['max_stamp_lead']:g} s; "
                    f"{self.future_stamps.refused} so far)",
                )
            return
        self.reference_time = sample.stamp_ns * 1e-9
        latest = None if self.inputs is None else self.inputs.offer(kind, sample.stamp_ns, sample)
        if latest is not None and self.ledger.may_answer(latest[0]) and self.io.gate is not None:
            # lockstep: the answer waits until every command subscriber is matched
            self.io.gate.call(self.answer, *latest)

    def on_clock_jump(self, delta_s: float) -> None:
        """Sim time jumped: start over on the new time (see the module docstring)."""
        held = self.inputs is not None and self.inputs.holds_anything
        if not held and self.ledger.last_answered is None:
            return  # nothing was built on the old time
        if self.inputs is not None:
            self.inputs.forget()
        self.ledger.forget()
        self.io.drop_pending()
        if self.law is not None:
            self.law.reset()
            self.publish_status()
        self._counts["time_jumps"] += 1
        jumped = describe_jump(delta_s, clock_publishers(self))
        self.publish_diagnostics(convert.WARN, f"{jumped}: answering the new time afresh")

    def on_peer(self, status: ControllerStatus) -> None:
        double, complete = self.ledger.on_peer(status)
        if double:  # another controller answered a stamp we answered too (it was active with us)
            text = f"{status.name} also answered stamp {status.last_answered_ns}"
            self.publish_diagnostics(convert.WARN, text)
        if complete:
            self.start_answering()

    def answer(self, stamp: int, sample: Sample) -> None:
        if not self.ledger.active or not self.ledger.unanswered(stamp) or self.law is None:
            return
        started = time.perf_counter()
        reference = self.schedule.sample(sample.t, sample.theta)
        command = command_torque(self.law, sample, reference, self._limit)
        if command.error is not None:
            self._counts["law_errors"] += 1
            self.publish_diagnostics(
                convert.ERROR, f"control law failed, commanding zero torque: {command.error}"
            )
        self._counts["saturated"] += command.saturated
        self._counts["commands"] += 1
        self.io.publish_command(stamp, command.tau, reference)
        self.ledger.answered(stamp)
        self.io.load.record(stamp, time.perf_counter() - started)

    # -- parameters and status --------------------------------------------------------
    def on_parameters(self, changes: dict[str, Any]) -> None:
        """Run-time changes, validated by the table; new gains are built (and checked by
        the law's own gains class) before anything is accepted."""
        if self.plugin.gain_names and self.plugin.gain_names & set(changes) and self.law is not None:
            self.law.gains = spec.make_gains(self.controller, {**self.params.values, **changes})  # type: ignore[attr-defined]
        if "setpoint" in changes:
            self.schedule.set_point(Reference.setpoint(np.array(changes["setpoint"])), self.reference_time)
        for name in set(changes) & set(self.plugin.setters):
            if self.law is not None:
                getattr(self.law, self.plugin.setters[name])(changes[name])

    def publish_diagnostics(self, level: bytes, message: str) -> None:
        values = {**self.counters, **self.io.pinned.status(), "state": self.lifecycle_state[1]}
        self.io.publish_diagnostics(level, message, values)

    @property
    def counters(self) -> dict[str, int]:
        """Every counter by name (those of ``/diagnostics``)."""
        return {**self._counts, **self.ledger.counters}

    def on_status_timer(self) -> None:
        latest = self.inputs.latest if self.inputs is not None else None
        text = self.io.status_text(self.law is not None, self.ledger.active, self._counts["commands"], latest)
        self.publish_diagnostics(*self.io.status(text))


class PluginControllerNode(ControllerNode):
    """The generic host: the plugin named by ``controller`` (the argument, else the
    ``controller`` parameter), started on construction. Its node name is ``name``, else
    the plugin's default (``<plugin>_controller``) when the plugin is known before the
    node exists (the argument, or a ``controller`` parameter override), else
    ``controller``."""

    def __init__(self, name: str = "", controller: str = "", **kwargs: Any):
        overrides = {p.name: p.value for p in kwargs.get("parameter_overrides") or ()}
        self.controller = controller or str(overrides.get("controller", ""))
        known = plugins.plugins().get(self.controller)
        super().__init__(name or (known.node if known is not None else "controller"), **kwargs)
        self.start()


def help_table(args: list[str], controller: str = "") -> ParamTable:
    """The table ``--help`` prints: the named plugin's (``controller``, or ``-p
    controller:=NAME`` after ``--ros-args``), else the rows every controller has."""
    named = (
        [controller] if controller else [a.split(":=", 1)[1] for a in args if a.startswith("controller:=")]
    )
    if named and named[-1] in plugins.plugins():
        return spec.table(named[-1])
    return spec.COMMON


def main(args: list[str] | None = None, controller: str = "") -> int:
    """Run the host; ``controller`` fixes the plugin (the per-law entry points)."""
    argv = sys.argv[1:] if args is None else args
    if controller:
        return run_node(
            lambda: PluginControllerNode(controller=controller),  # named as the plugin says
            controller,
            args=args,
            table=help_table(argv, controller),
        )
    return run_node(
        lambda: PluginControllerNode("controller"), "controller", args=args, table=help_table(argv)
    )


def inverse_dynamics() -> int:
    """``ros2 run flexlink_control inverse_dynamics``: the host with that plugin."""
    return main(controller="inverse_dynamics")


def energy() -> int:
    """``ros2 run flexlink_control energy``: the host with that plugin."""
    return main(controller="energy")


def sliding_mode() -> int:
    """``ros2 run flexlink_control sliding_mode``: the host with that plugin."""
    return main(controller="sliding_mode")


def force() -> int:
    """``ros2 run flexlink_control force``: the host with that plugin."""
    return main(controller="force")


if __name__ == "__main__":
    raise SystemExit(main())
