"""Trajectory interpolation against the closed-form polynomials, and the schedule that
replaces one trajectory by the next."""

from __future__ import annotations

import numpy as np
import pytest

from flexlink_control.laws.protocol import Reference
from flexlink_control.reference.trajectory import (
    ReferenceSchedule,
    Trajectory,
    TrajectoryError,
    quintic_rest_to_rest,
)


def derivatives(f, t, h=1e-5):
    return (f(t + h) - f(t - h)) / (2 * h), (f(t + h) - 2 * f(t) + f(t - h)) / h**2


def test_positions_only_interpolate_linearly_and_hold_the_last_point():
    traj = Trajectory.build(
        2.0, [1.0, 3.0], [[0.0, 1.0], [2.0, -1.0]], initial=Reference.setpoint(np.array([1.0, 1.0]))
    )
    assert traj.kind == "linear"
    r = traj.sample(2.5)  # from the initial reference (1, 1) to the first point over 1 s
    np.testing.assert_allclose(r.theta, [0.5, 1.0])
    np.testing.assert_allclose(r.theta_dot, [-1.0, 0.0])
    r = traj.sample(4.0)  # halfway along the second segment
    np.testing.assert_allclose(r.theta, [1.0, 0.0])
    np.testing.assert_allclose(r.theta_dot, [1.0, -1.0])
    np.testing.assert_allclose(r.theta_ddot, 0.0)
    end = traj.sample(9.0)
    np.testing.assert_allclose(end.theta, [2.0, -1.0])
    np.testing.assert_allclose(end.theta_dot, 0.0)
    before = traj.sample(1.0)
    np.testing.assert_allclose(before.theta, [1.0, 1.0])


def test_velocities_make_the_cubic_through_the_points_with_those_slopes():
    """p(τ) = a + bτ + cτ² + dτ³ from p, ṗ at both ends, solved here as a linear system."""
    t0, t1, p0, v0, p1, v1 = 0.5, 2.0, 0.3, -0.4, 1.7, 0.9
    traj = Trajectory.build(0.0, [t0, t1], [[p0], [p1]], velocities=[[v0], [v1]])
    assert traj.kind == "cubic"
    A = np.array(
        [[1, t0, t0**2, t0**3], [0, 1, 2 * t0, 3 * t0**2], [1, t1, t1**2, t1**3], [0, 1, 2 * t1, 3 * t1**2]]
    )
    c = np.linalg.solve(A, [p0, v0, p1, v1])
    for tau in np.linspace(t0, t1, 7)[:-1]:
        r = traj.sample(tau)
        assert r.theta[0] == pytest.approx(c[0] + c[1] * tau + c[2] * tau**2 + c[3] * tau**3, abs=1e-12)
        assert r.theta_dot[0] == pytest.approx(c[1] + 2 * c[2] * tau + 3 * c[3] * tau**2, abs=1e-12)
        assert r.theta_ddot[0] == pytest.approx(2 * c[2] + 6 * c[3] * tau, abs=1e-11)


def test_accelerations_make_the_quintic_and_the_derivatives_are_its_own():
    t = [0.4, 1.0, 2.2]
    p = [[0.0, 1.0], [0.5, 0.2], [-0.3, 0.4]]
    v = [[0.1, 0.0], [1.0, -2.0], [0.0, 0.3]]
    a = [[0.0, 1.0], [-3.0, 0.5], [2.0, 0.0]]
    traj = Trajectory.build(1.0, t, p, v, a)
    assert traj.kind == "quintic"
    for k in range(3):  # each point is met with its position, velocity, acceleration
        r = traj.sample(1.0 + t[k] - (1e-12 if k == 2 else 0.0))
        np.testing.assert_allclose(r.theta, p[k], atol=1e-9)
        np.testing.assert_allclose(r.theta_dot, v[k], atol=1e-9)
        np.testing.assert_allclose(r.theta_ddot, a[k], atol=1e-8)
    for tau in (1.6, 2.1, 2.9):  # inside the segments the rates are the position's derivatives
        d1, d2 = derivatives(lambda s: traj.sample(s).theta, tau)
        np.testing.assert_allclose(traj.sample(tau).theta_dot, d1, atol=1e-6)
        np.testing.assert_allclose(traj.sample(tau).theta_ddot, d2, atol=1e-4)


def test_the_rest_to_rest_quintic_is_minimum_jerk():
    traj = quintic_rest_to_rest(1.0, np.array([0.0, 1.0]), np.array([1.0, -1.0]), 2.0)
    for t in (1.3, 2.0, 2.7):
        s = (t - 1.0) / 2.0
        shape = 10 * s**3 - 15 * s**4 + 6 * s**5
        np.testing.assert_allclose(traj.sample(t).theta, [shape, 1.0 - 2.0 * shape], atol=1e-12)
        rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / 2.0
        np.testing.assert_allclose(traj.sample(t).theta_dot, [rate, -2.0 * rate], atol=1e-12)
    np.testing.assert_allclose(traj.sample(3.0).theta_dot, 0.0, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"times": [], "positions": np.zeros((0, 2))}, "at least one point"),
        ({"times": [1.0, 1.0], "positions": [[0, 0], [1, 1]]}, "increase strictly"),
        ({"times": [-1.0], "positions": [[0, 0]]}, ">= 0"),
        ({"times": [1.0], "positions": [[0, np.nan]]}, "positions must be finite"),
        ({"times": [1.0], "positions": [[0, 0, 0]]}, "the current reference has 2 joints"),
        ({"times": [1.0, 2.0], "positions": [[0, 0]]}, "positions: need 2"),
        ({"times": [1.0], "positions": [[0, 0]], "velocities": [[0]]}, "velocities: need 1 × 2"),
        ({"times": [1.0], "positions": [[0, 0]], "accelerations": [[0, 0]]}, "need velocities"),
    ],
)
def test_a_bad_trajectory_is_refused_and_the_current_motion_goes_on(kwargs, message):
    schedule = ReferenceSchedule(Reference.setpoint(np.zeros(2)))
    schedule.follow(0.0, [1.0], [[1.0, 1.0]])
    before = schedule.sample(0.5)
    with pytest.raises(TrajectoryError, match=message):
        schedule.follow(0.25, **kwargs)
    np.testing.assert_array_equal(schedule.sample(0.5).theta, before.theta)


def test_a_new_trajectory_replaces_the_old_one_from_its_start_and_starts_where_it_was():
    schedule = ReferenceSchedule(Reference.setpoint(np.zeros(1)))
    schedule.follow(0.0, [2.0], [[2.0]])  # 1 rad/s for 2 s
    schedule.follow(1.0, [1.0], [[0.0]])  # from t = 1: back to 0 in 1 s
    np.testing.assert_allclose(schedule.sample(0.5).theta, [0.5])  # the first, before the second starts
    np.testing.assert_allclose(schedule.sample(1.0).theta, [1.0])  # the second starts where the first was
    np.testing.assert_allclose(schedule.sample(1.5).theta, [0.5])
    np.testing.assert_allclose(schedule.sample(5.0).theta, [0.0])
    schedule.set_point(Reference.setpoint(np.array([3.0])), at=6.0)
    np.testing.assert_allclose(schedule.sample(6.0).theta, [3.0])


def test_a_move_starts_from_the_measured_angles_at_the_first_sample():
    """move_duration: the set-point is reached by a quintic from where the arm is, from
    max(t₀, move_start); a later set-point change is a move too."""
    schedule = ReferenceSchedule(Reference.setpoint(np.array([1.0, -1.0])), move_duration=2.0, move_start=0.5)
    first = schedule.sample(0.1, np.array([0.2, 0.0]))  # begins: hold 0.2, 0 until 0.5
    np.testing.assert_allclose(first.theta, [0.2, 0.0])
    mid = schedule.sample(1.5)
    np.testing.assert_allclose(mid.theta, [0.6, -0.5])  # halfway in time is halfway: symmetric quintic
    np.testing.assert_allclose(schedule.sample(2.5).theta, [1.0, -1.0])
    np.testing.assert_allclose(schedule.sample(2.5).theta_dot, 0.0, atol=1e-12)
    schedule.set_point(Reference.setpoint(np.array([0.0, 0.0])), at=3.0)
    np.testing.assert_allclose(schedule.sample(4.0).theta, [0.5, -0.5])
    np.testing.assert_allclose(schedule.sample(5.0).theta, [0.0, 0.0])


def test_a_shaped_schedule_steps_from_the_arm_and_a_plain_one_is_followed_as_given():
    from flexlink_control.reference.shaping import design

    shaper = design("zv", [(1.0, 0.0)])  # halves 0.5 s apart
    shaped = ReferenceSchedule(Reference.setpoint(np.array([1.0])), shaper)
    np.testing.assert_allclose(shaped.sample(2.0, np.array([0.0])).theta, [0.5])  # the first half now
    np.testing.assert_allclose(shaped.sample(2.25).theta, [0.5])
    np.testing.assert_allclose(shaped.sample(2.5).theta, [1.0])
    plain = ReferenceSchedule(Reference.setpoint(np.array([1.0])))
    np.testing.assert_allclose(plain.sample(2.0, np.array([0.0])).theta, [1.0])
    # a trajectory scheduled before the first sample is what a moving schedule follows
    moving = ReferenceSchedule(Reference.setpoint(np.array([1.0])), move_duration=1.0)
    moving.follow(0.0, [1.0], [[3.0]])
    np.testing.assert_allclose(moving.sample(0.5, np.array([0.0])).theta, [2.0])


def schedule_values(**changes):
    base = {
        "setpoint": [0.0, 0.0],
        "shaper": "",
        "shaper_modes": 1,
        "move_duration": 0.0,
        "move_start": 0.0,
        "waypoint_times": [],
        "waypoint_positions": [],
    }
    return {**base, **changes}


def test_waypoints_as_parameters_are_followed_from_the_measured_angles():
    from flexlink_control.node.spec import reference_schedule

    from ...conftest import model_of

    model = model_of("deluca")
    values = schedule_values(
        waypoint_times=[1.0, 2.0], waypoint_positions=[0.4, 0.2, 0.4, -0.2], move_start=1.0
    )
    schedule = reference_schedule(model, values)
    np.testing.assert_allclose(schedule.sample(0.0, np.array([0.2, 0.0])).theta, [0.2, 0.0])
    np.testing.assert_allclose(schedule.sample(1.5).theta, [0.3, 0.1])  # linear from the measured angles
    np.testing.assert_allclose(schedule.sample(2.5).theta, [0.4, 0.0])
    np.testing.assert_allclose(schedule.sample(9.0).theta, [0.4, -0.2])


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"waypoint_times": [1.0], "waypoint_positions": [0.4]}, "needs 2 angles per waypoint"),
        ({"waypoint_times": [2.0, 1.0], "waypoint_positions": [0, 0, 0, 0]}, "increase strictly"),
        ({"waypoint_times": [1.0], "waypoint_positions": [0, 0], "move_duration": 1.0}, "give one way"),
        ({"shaper": "zv", "shaper_modes": 5}, "5 modes wanted, the arm has 4"),
    ],
)
def test_move_parameters_that_do_not_fit_are_refused(changes, message):
    from flexlink_control.node.spec import reference_schedule
    from flexlink_msgs_py.parameters.table import ParameterError

    from ...conftest import model_of

    with pytest.raises(ParameterError, match=message):
        reference_schedule(model_of("deluca"), schedule_values(**changes))
