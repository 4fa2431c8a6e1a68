"""numpy ⇄ message conversions: round trips, and every malformed input rejected."""

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from flexlink_msgs_py import names, topics
from flexlink_msgs_py.codec import convert as c

JOINTS = ["joint1", "joint2"]


def test_names_follow_the_design():
    assert names.joint_names(2) == JOINTS
    assert names.mode_names([2, 2]) == ["link1_mode1", "link1_mode2", "link2_mode1", "link2_mode2"]
    assert names.coordinate_names([1]) == ["joint1", "link1_mode1"]
    assert names.gauge_names([0, 1, 1]) == ["link1_gauge1", "link2_gauge1", "link2_gauge2"]
    assert names.state_names([1])[-1] == "link1_mode1_rate"
    assert topics.TOPIC_TYPES[topics.EFFORT_COMMANDS] == "std_msgs/msg/Float64MultiArray"
    assert all(
        not t.startswith("/") for t in topics.TOPIC_TYPES if t not in (topics.CLOCK, topics.DIAGNOSTICS)
    )


def test_time_round_trip():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 123_456_789_012):
        assert c.time_to_ns(c.ns_to_time(ns)) == ns
    with pytest.raises(c.ConversionError):
        c.ns_to_time(-1)


def test_joint_state_round_trip_and_reordering():
    msg = c.joint_state(5_000_000, JOINTS, np.array([0.1, 0.2]), np.array([1.0, 2.0]), np.array([3.0, 4.0]))
    s = c.read_joint_state(msg, JOINTS)
    assert s.stamp_ns == 5_000_000
    np.testing.assert_array_equal(s.position, [0.1, 0.2])
    np.testing.assert_array_equal(s.effort, [3.0, 4.0])
    r = c.read_joint_state(msg, ["joint2", "joint1"])
    np.testing.assert_array_equal(r.velocity, [2.0, 1.0])
    np.testing.assert_array_equal(r.effort, [4.0, 3.0])
    extra = c.joint_state(0, [*JOINTS, "joint3"], np.zeros(3), np.zeros(3))
    assert c.read_joint_state(extra, JOINTS).effort is None  # subsets read by name


def bad_joint_states():
    def js(name, pos, vel, eff=()):
        m = JointState()
        m.name, m.position, m.velocity, m.effort = name, list(pos), list(vel), list(eff)
        return m

    return [
        ("missing", js(["joint1"], [0.0], [0.0])),
        ("positions", js(JOINTS, [0.0], [0.0, 0.0])),
        ("efforts", js(JOINTS, [0.0, 0.0], [0.0, 0.0], [1.0])),
        ("non-finite", js(JOINTS, [np.nan, 0.0], [0.0, 0.0])),
        ("non-finite", js(JOINTS, [0.0, 0.0], [np.inf, 0.0])),
        ("duplicate", js(["joint1", "joint1"], [0.0, 0.0], [0.0, 0.0])),
        ("missing", js([], [], [])),
    ]


@pytest.mark.parametrize(("message", "msg"), bad_joint_states())
def test_bad_joint_states_are_rejected(message, msg):
    with pytest.raises(c.ConversionError, match=message):
        c.read_joint_state(msg, JOINTS)


def test_effort_command_round_trip_and_rejections():
    np.testing.assert_array_equal(
        c.read_effort_command(c.effort_command(np.array([0.5, -1.0])), 2), [0.5, -1.0]
    )
    for data in ([], [1.0], [1.0, 2.0, 3.0], [np.nan, 0.0], [0.0, -np.inf]):
        msg = Float64MultiArray(data=data)
        with pytest.raises(c.ConversionError):
            c.read_effort_command(msg, 2)


def test_covariance_round_trip():
    labels = names.state_names([1])
    P = np.arange(16, dtype=float).reshape(4, 4)
    back, got = c.read_covariance(c.covariance_array(P, labels))
    np.testing.assert_array_equal(back, P)
    assert got == labels
    with pytest.raises(c.ConversionError):
        c.covariance_array(P, labels[:3])


def test_geometry_round_trips():
    np.testing.assert_array_equal(
        c.read_point(c.point_stamped(0, "base", np.array([0.3, -0.2]))), [0.3, -0.2]
    )
    np.testing.assert_array_equal(
        c.read_wrench_force(c.wrench_stamped(0, "base", np.array([1.0, 2.0]))), [1, 2]
    )
    ref = WrenchStamped()
    ref.wrench.force.x = 2.0
    np.testing.assert_array_equal(c.read_force_reference(ref), [2.0, 0.0])
    ref.wrench.force.z = 1.0
    with pytest.raises(c.ConversionError, match="planar"):
        c.read_force_reference(ref)
    ref.wrench.force.z, ref.wrench.force.y = 0.0, np.nan
    with pytest.raises(c.ConversionError, match="non-finite"):
        c.read_force_reference(ref)


def test_marker_is_a_line_strip_through_the_points():
    pts = np.array([[0.0, 0.0], [0.5, 0.01], [1.0, 0.02]])
    m = c.arm_marker(7, "base", pts)
    assert m.type == m.LINE_STRIP
    assert [(p.x, p.y) for p in m.points] == [tuple(p) for p in pts]
    assert c.time_to_ns(m.header.stamp) == 7


def reference(joint_names, positions, velocities=(), accelerations=()):
    msg = JointTrajectory()
    msg.joint_names = joint_names
    point = JointTrajectoryPoint()
    point.positions, point.velocities, point.accelerations = (
        list(positions),
        list(velocities),
        list(accelerations),
    )
    msg.points = [point]
    return msg


def test_joint_reference_reads_the_first_point_by_name():
    th, thd, thdd = c.read_joint_reference(reference(["joint2", "joint1"], [1.4, 1.0], [0.2, 0.1]), JOINTS)
    np.testing.assert_array_equal(th, [1.0, 1.4])
    np.testing.assert_array_equal(thd, [0.1, 0.2])
    np.testing.assert_array_equal(thdd, [0.0, 0.0])


@pytest.mark.parametrize(
    "msg",
    [
        JointTrajectory(joint_names=JOINTS),
        reference(JOINTS, [1.0]),
        reference(JOINTS, [1.0, 2.0], [0.1]),
        reference(["joint1", "jointX"], [1.0, 2.0]),
        reference(JOINTS, [1.0, np.nan]),
    ],
)
def test_bad_joint_references_are_rejected(msg):
    with pytest.raises(c.ConversionError):
        c.read_joint_reference(msg, JOINTS)


def test_diagnostics():
    status = c.diagnostic_status("sim", c.WARN, "watchdog", {"rejected": 3})
    array = c.diagnostic_array(10, [status])
    assert array.status[0].level == c.WARN
    assert array.status[0].values[0].key == "rejected"
    assert array.status[0].values[0].value == "3"


def test_controller_status_round_trip_with_and_without_the_plugin_name():
    from flexlink_msgs_py.codec.handoff_status import ControllerStatus

    for status in (
        ControllerStatus("/energy_controller", True, 5, "energy"),
        ControllerStatus("/someone", False, -1),  # a node that does not say its plugin
    ):
        assert c.read_controller_status(c.controller_status(status)) == status
    msg = c.controller_status(ControllerStatus("/x", True, 1))
    msg.values[0].value = "-2"
    with pytest.raises(c.ConversionError, match="last_answered_ns -2 < -1"):
        c.read_controller_status(msg)
