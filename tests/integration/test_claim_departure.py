"""The command claim when its holder leaves: a simulator spun in-process over real DDS,
commanded by one node that then goes away, and by a second one after it (issue 32).

Before, a holder that had left kept the claim for good: the second node's commands were
refused for the rest of the run (a spoofer that exited held the claim for 802 steps of
zero torque). Now the simulator asks the graph, says that the holder has left, and the
claim is free again: with ``command_source: ''`` the next node to command takes it."""

from __future__ import annotations

import numpy as np
import pytest
from probe import Probe
from rclpy.node import Node
from ros_harness import DISCOVERY_TIMEOUT
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from flexlink_msgs_py import qos, topics
from flexlink_sim.node.simulator_node import SimulatorNode


class Commander(Node):
    """Sends ``effort`` on ``effort_controller/commands``: every 20 ms in real time, in
    answer to each ``joint_states`` in lockstep."""

    def __init__(self, name: str, effort: list[float], lockstep: bool, **kwargs: object) -> None:
        super().__init__(name, **kwargs)  # type: ignore[arg-type]
        profile = qos.LOCKSTEP_QOS if lockstep else qos.COMMAND_QOS
        self.pub = self.create_publisher(Float64MultiArray, topics.EFFORT_COMMANDS, profile)
        self.msg = Float64MultiArray(data=effort)
        self.gone = False  # the EventsExecutor may still deliver an event queued before it left
        if lockstep:
            state = qos.state_qos(True)
            self.create_subscription(JointState, topics.JOINT_STATES, lambda _m: self.send(), state)
        else:
            self.create_timer(0.02, self.send)

    def send(self) -> None:
        if not self.gone:
            self.pub.publish(self.msg)


def _leave(ros, node: Commander) -> None:
    """The node exits cleanly: its endpoints leave the graph at once."""
    node.gone = True
    ros.executor.remove_node(node)
    ros.nodes.remove(node)
    node.destroy_node()


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_a_holder_that_left_frees_the_claim_and_the_next_node_commands(ros, mode):
    lockstep = mode == "lockstep"
    probe = ros.add(Probe, lockstep=lockstep)
    params = {"preset": "book", "mode": mode, "command_source": "", "command_timeout": 0.5}
    if lockstep:
        params |= {"duration": 0.0, "lockstep_resend_s": 0.2}
    else:
        params |= {"rate_hz": 200.0}
    sim = ros.add(SimulatorNode, params)
    first = ros.add(Commander, name="first", effort=[0.1, 0.2], lockstep=lockstep)
    claim = sim.gate.claim
    ros.spin_until(lambda: claim.holder == "/first" and sim.counts["steps"] > 20, DISCOVERY_TIMEOUT, "/first")
    np.testing.assert_array_equal(sim.realtime.command, [0.1, 0.2])
    _leave(ros, first)
    ros.add(Commander, name="second", effort=[0.3, 0.4], lockstep=lockstep)
    # the status timer (1 s), the watchdog's trip (real time) or the re-send (lockstep) asks
    ros.spin_until(lambda: claim.holder == "/second", 3 * DISCOVERY_TIMEOUT, "the claim to /second")
    steps = sim.counts["steps"]
    ros.spin_until(lambda: sim.counts["steps"] > steps + 20, DISCOVERY_TIMEOUT, "/second's steps")
    np.testing.assert_array_equal(sim.realtime.command, [0.3, 0.4])
    assert sim.sim.applied_effort.tolist() == [0.3, 0.4]
    assert claim.departures == 1
    said = "the claim holder /first has left the graph; nobody holds the claim"
    ros.spin_until(
        lambda: any(said in s.message for s in probe.statuses()), DISCOVERY_TIMEOUT, "the departure said"
    )
    values = sim.status_values()
    assert (values["command_claim"], values["claim_departures"]) == ("/second", 1)
    # /second's commands before the departure was seen are counted refused, by name
    assert set(claim.refused) <= {"/second"}
    assert values["refused_commands"] == claim.refused.get("/second", 0)


def test_a_node_named_at_launch_keeps_the_claim_when_it_leaves_and_takes_it_up_again(ros):
    """``command_source: /first``: nobody else may command while it is gone (zero torque,
    the watchdog), and it commands again when it is back under its name."""
    probe = ros.add(Probe, lockstep=False)
    params = {"preset": "book", "mode": "realtime", "rate_hz": 200.0, "command_timeout": 0.5}
    sim = ros.add(SimulatorNode, {**params, "command_source": "/first"})
    first = ros.add(Commander, name="first", effort=[0.1, 0.2], lockstep=False)
    claim = sim.gate.claim
    ros.spin_until(lambda: sim.realtime.command.tolist() == [0.1, 0.2], DISCOVERY_TIMEOUT, "/first")
    _leave(ros, first)
    ros.add(Commander, name="second", effort=[0.3, 0.4], lockstep=False)
    ros.spin_until(lambda: claim.absent, 3 * DISCOVERY_TIMEOUT, "the departure seen")
    ros.spin_until(lambda: sim.realtime.watchdog_tripped, DISCOVERY_TIMEOUT, "the watchdog's zero torque")
    assert claim.holder == "/first"
    assert sim.status_values()["claim_holder_gone"] is True
    ros.spin_until(lambda: claim.refused.get("/second", 0) > 5, DISCOVERY_TIMEOUT, "/second refused")
    said = "the claim holder /first has left the graph; it keeps the claim (named at launch)"
    ros.spin_until(
        lambda: any(said in s.message for s in probe.statuses()), DISCOVERY_TIMEOUT, "the departure said"
    )
    ros.add(Commander, name="first", effort=[0.5, 0.6], lockstep=False)  # back, a new GID
    ros.spin_until(lambda: sim.realtime.command.tolist() == [0.5, 0.6], DISCOVERY_TIMEOUT, "/first back")
    assert not claim.absent
    assert claim.departures == 1
