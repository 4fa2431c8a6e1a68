"""Swap the active controller of a running flexlink suite, the ros2_control way.

:func:`switch` (``scripts/switch_controller.py`` is its command line) finds the suite's
controller nodes (``inverse_dynamics_controller``, ``sliding_mode_controller``,
``energy_controller``, ``force_controller``) through their lifecycle services and
configures the target if it is unconfigured. Then it activates the target, which holds
its commands while another controller says it is active, and deactivates the active one.
That one's latched status on ``controller_handoff`` says which stamp it answered last,
and the target answers from the next. So only one controller ever commands, in lockstep
no step is lost or answered twice, and in real time the commands change hands within
about a period.

The same transitions by hand: ``ros2 lifecycle set /sliding_mode_controller activate``
then ``ros2 lifecycle set /inverse_dynamics_controller deactivate`` (the other order
works too, with a gap of two service calls in real time).

A :class:`SwitchError` carries the exit status: 1 a transition failed, 2 no such
controller in the suite.
"""

from __future__ import annotations

import os
import time
from typing import Any

import rclpy
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.experimental.events_executor import EventsExecutor

from flexlink_control.laws import plugins
from flexlink_control.suite.registry import CONTROLLERS
from flexlink_msgs_py.errors import FlexlinkError

__all__ = ["EXIT_FAILED", "EXIT_USAGE", "SwitchError", "switch"]

EXIT_FAILED, EXIT_USAGE = 1, 2
DISCOVERY_TIME = 3.0  # s: the slow discovery measured here takes ~2.7 s


#: how long a controller other than the target may take to say its state [s]
QUERY_TIMEOUT_S = 5.0


class SwitchError(FlexlinkError):
    """A controller is missing or a lifecycle transition failed."""

    def __init__(self, message: str, code: int = EXIT_FAILED):
        super().__init__(message)
        self.code = code


def _join(namespace: str, node: str) -> str:
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{node}"


def switch(to: str, namespace: str = "/", timeout: float = 10.0, log: Any = print) -> float:
    """Make ``to`` the only active controller; returns the stop→start time [s]."""
    if to not in CONTROLLERS:  # unknown, or a plugin that did not load: say which and why
        try:
            plugins.get(to)
        except plugins.PluginError as exc:
            raise SwitchError(str(exc), EXIT_USAGE) from None
    rclpy.init(args=[])
    node = rclpy.create_node(f"switch_controller_{os.getpid()}")
    executor = EventsExecutor()
    executor.add_node(node)

    def call(client: Any, request: Any, resend_s: float | None = None, within: float = timeout) -> Any:
        """The answer to ``request``; ``resend_s``: ask again that often (for a query, which
        may be asked twice: a service's reply is lost to a client whose reader the server
        has not matched yet, and is never sent again)."""
        futures = [client.call_async(request)]
        deadline = time.monotonic() + within
        asked = time.monotonic()
        while not any(f.done() for f in futures):
            now = time.monotonic()
            if now > deadline:
                raise SwitchError(f"{client.srv_name}: no answer within {within:g} s")
            if resend_s is not None and now - asked >= resend_s:
                futures.append(client.call_async(request))
                asked = now
            executor.spin_once(timeout_sec=0.01)
        return next(f for f in futures if f.done()).result()

    try:
        clients: dict[str, tuple[Any, Any]] = {
            name: (
                node.create_client(GetState, _join(namespace, info.node) + "/get_state"),
                node.create_client(ChangeState, _join(namespace, info.node) + "/change_state"),
            )
            for name, info in CONTROLLERS.items()
        }
        # Discovery sometimes takes ~2.7 s here, and each node's services are discovered
        # on their own: wait for the target, then until an active controller shows up
        # (the usual case) or, if none does, for the discovery time, so the active one
        # is never missed and left running beside the target.
        deadline = time.monotonic() + timeout
        while not clients[to][0].service_is_ready():
            if time.monotonic() > deadline:
                raise SwitchError(
                    f"no controller {_join(namespace, CONTROLLERS[to].node)} in the suite (is it loaded? "
                    "scripts/launch.py --standby NAME)",
                    EXIT_USAGE,
                )
            executor.spin_once(timeout_sec=0.05)
        settle = time.monotonic() + DISCOVERY_TIME
        states: dict[str, int] = {}
        silent: set[str] = set()
        while True:
            for name, (get, _) in clients.items():
                if name not in states and name not in silent and get.service_is_ready():
                    try:
                        # a live controller answers in milliseconds: the others' silence
                        # is not waited for as long as the target's
                        within = timeout if name == to else min(timeout, QUERY_TIMEOUT_S)
                        states[name] = call(get, GetState.Request(), 1.0, within).current_state.id
                    except SwitchError:
                        if name == to:
                            raise
                        # listed by the graph, but no answer: a participant that died
                        # without goodbye stays listed for its lease (~20 s). Not a
                        # controller that can be switched off, nor one that commands
                        silent.add(name)
                        log(f"{get.srv_name}: listed, but no answer within {within:g} s: left out")
            if any(s == State.PRIMARY_STATE_ACTIVE for n, s in states.items() if n != to):
                break
            if time.monotonic() > settle:
                break
            executor.spin_once(timeout_sec=0.05)
        log("controllers: " + ", ".join(f"{n} {_label(s)}" for n, s in states.items()))

        def transition(name: str, transition_id: int, label: str) -> None:
            change = clients[name][1]
            # each service is discovered on its own: get_state answering says nothing of
            # change_state, and a request sent before its server's reader matched is lost
            # (volatile), never answered (a CI run: "change_state: no answer within 30 s",
            # the host never saw the activation). A transition cannot be asked twice safely
            until = time.monotonic() + timeout
            while not change.service_is_ready():
                if time.monotonic() > until:
                    raise SwitchError(f"{change.srv_name}: not discovered within {timeout:g} s")
                executor.spin_once(timeout_sec=0.01)
            result = call(change, ChangeState.Request(transition=Transition(id=transition_id)))
            if not result.success:
                raise SwitchError(f"{name}: {label} failed (see its log)")

        if states[to] == State.PRIMARY_STATE_UNCONFIGURED:
            transition(to, Transition.TRANSITION_CONFIGURE, "configure")
        elif states[to] not in (State.PRIMARY_STATE_INACTIVE, State.PRIMARY_STATE_ACTIVE):
            raise SwitchError(f"{to} is {_label(states[to])}; it cannot be activated")
        active = [n for n, s in states.items() if s == State.PRIMARY_STATE_ACTIVE and n != to]
        if states[to] == State.PRIMARY_STATE_ACTIVE and not active:
            log(f"{to} is active already")
            return 0.0
        start = time.monotonic()
        # Activate first: the target sees the other still active, holds its commands and
        # waits for that one's "inactive" status, which the deactivation right after
        # publishes. Commands change hands on that one message, not on two service round
        # trips (measured here: 8-74 ms with deactivate first, under load).
        if states[to] != State.PRIMARY_STATE_ACTIVE:
            transition(to, Transition.TRANSITION_ACTIVATE, "activate")
        for name in active:
            transition(name, Transition.TRANSITION_DEACTIVATE, "deactivate")
        elapsed = time.monotonic() - start
        log(f"switched {', '.join(active) or 'nothing'} → {to} in {elapsed * 1e3:.1f} ms")
        return elapsed
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def _label(state_id: int) -> str:
    return {0: "unknown", 1: "unconfigured", 2: "inactive", 3: "active", 4: "finalized"}.get(
        state_id, f"transitioning ({state_id})"
    )
