"""``locked`` (launch.py --locked): a run nobody may steer. Every node's parameters are
read-only, a started controller takes no lifecycle transition, and ``~/reset`` is refused;
without it the same requests are taken (so each test would fail if the lock did nothing).
The suite-level check, a switch refused by a locked suite, is in
tests/scripts/test_switch_controller.py."""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter
from ros_harness import controller_node
from std_srvs.srv import Trigger

from flexlink_estimation.node.estimator_node import EstimatorNode
from flexlink_sim.node.simulator_node import SimulatorNode

InverseDynamicsNode = controller_node("inverse_dynamics")
MODES = pytest.mark.parametrize("locked", [True, False], ids=["locked", "unlocked"])


@MODES
def test_a_locked_controller_keeps_its_gains_and_its_state(ros, locked):
    ctrl = ros.add(InverseDynamicsNode, {"preset": "book", "kp": [10.5, 15.5], "locked": locked})
    (result,) = ctrl.set_parameters([Parameter("kp", value=[1.0, 2.0])])
    assert result.successful is not locked
    assert ctrl.params["kp"] == ([10.5, 15.5] if locked else [1.0, 2.0])
    if locked:
        assert "locked" in result.reason
    ctrl.trigger_deactivate()
    assert ctrl.lifecycle_state[1] == ("active" if locked else "inactive")


@MODES
def test_a_locked_standby_cannot_be_activated(ros, locked):
    ctrl = ros.add(InverseDynamicsNode, {"preset": "book", "initial_state": "inactive", "locked": locked})
    assert ctrl.lifecycle_state[1] == "inactive"  # its initial state is reached either way
    ctrl.trigger_activate()
    assert ctrl.lifecycle_state[1] == ("inactive" if locked else "active")


@MODES
@pytest.mark.parametrize("factory", [SimulatorNode, EstimatorNode], ids=["simulator", "estimator"])
def test_a_locked_node_refuses_reset(ros, locked, factory):
    node = ros.add(factory, {"preset": "book", "mode": "lockstep", "locked": locked})
    response = node.on_reset(Trigger.Request(), Trigger.Response())
    assert response.success is not locked
    if locked:
        assert "locked" in response.message
    (result,) = node.set_parameters([Parameter("locked", value=False)])  # not even the lock
    assert not result.successful


@MODES
def test_a_locked_controller_refuses_a_reference_and_keeps_its_motion(ros, locked):
    """A joint_reference from another process steers the arm; a locked run refuses it
    with the reason (send_trajectory.py then exits 1), the experiment's set-point stands."""
    from builtin_interfaces.msg import Duration
    from rclpy.node import Node
    from ros_harness import DISCOVERY_TIMEOUT
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from flexlink_msgs_py import qos, topics

    ctrl = ros.add(InverseDynamicsNode, {"preset": "book", "setpoint": [1.0, 1.4], "locked": locked})
    sender = ros.add(Node, node_name="operator")
    pub = sender.create_publisher(JointTrajectory, topics.JOINT_REFERENCE, qos.COMMAND_QOS)
    ros.spin_until(lambda: pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "the controller's reader")
    point = JointTrajectoryPoint(positions=[0.2, -0.3], time_from_start=Duration(sec=1))
    pub.publish(JointTrajectory(joint_names=["joint1", "joint2"], points=[point]))
    counter = "rejected_references" if locked else "accepted_references"
    ros.spin_until(lambda: ctrl._counts[counter] == 1, DISCOVERY_TIMEOUT, counter)
    assert ctrl._counts["accepted_references" if locked else "rejected_references"] == 0
