"""Setpoint rules of the controller: one point, multi-point ZOH, staleness, hold, rejection."""

import numpy as np
import pytest

from raptor_control.setpoint import HOLD, Point, SETPOINT, SetpointTracker, TRAJECTORY

NAMES = [f'raptor_joint{i}' for i in range(1, 7)]
LO, HI = -np.full(6, 2.0), np.full(6, 2.0)


def tracker(timeout: float = 0.5) -> SetpointTracker:
    return SetpointTracker(NAMES, LO, HI, np.full(6, 1.0), 50.0, timeout)


def test_hold_first_measured_position_until_a_setpoint():
    tr = tracker()
    q0 = np.full(6, 0.3)
    q, qd, qdd = tr.desired(0.0, 10.0, q0)
    assert tr.mode == HOLD and np.allclose(q, q0) and not qd.any() and not qdd.any()
    # Latched, not following the measurement (a drift within hold_recapture = 0.05 rad; beyond
    # that the hold is re-latched, see test_hold_recaptures_when_the_arm_was_moved_away).
    q, _, _ = tr.desired(0.1, 10.1, q0 + 0.04)
    assert np.allclose(q, q0) and tr.recaptures == 0


def test_one_point_reordered_valid_until_receipt_plus_timeout():
    tr = tracker(0.5)
    names = NAMES[::-1]
    pos = np.arange(6) * 0.1
    assert tr.accept(names, [Point(pos, [], [], 0.0)], stamp=0.0, receipt=100.0) is None
    q, qd, qdd = tr.desired(5.0, 100.4, np.zeros(6))
    assert tr.mode == SETPOINT and np.allclose(q, pos[::-1]) and not qd.any() and not qdd.any()
    measured = np.full(6, 0.05)
    q, _, _ = tr.desired(5.1, 100.51, measured)
    assert tr.mode == HOLD and np.allclose(q, measured)


@pytest.mark.parametrize('stamp,time_from_start', [(0.0, 0.01), (99.99, 0.0)])
def test_one_point_in_either_form_is_the_desired_state_from_receipt(stamp, time_from_start):
    """Check dls_ik's form and the stamped form with time_from_start zero.

    dls_ik's form: stamp zero, start on receipt, reached one IK period later, as a
    joint_trajectory_controller accepts it.
    """
    tr = tracker(0.5)
    pos, vel = np.full(6, 0.2), np.full(6, 0.1)
    assert (
        tr.accept(NAMES, [Point(pos, vel, [], time_from_start)], stamp=stamp, receipt=100.0)
        is None
    )
    q, qd, _ = tr.desired(5.0, 100.0, np.zeros(6))
    assert tr.mode == SETPOINT and np.allclose(q, pos) and np.allclose(qd, vel)
    tr.desired(5.0, 100.51, np.zeros(6))
    assert tr.mode == HOLD


def test_multi_point_with_stamp_zero_starts_on_receipt():
    tr = tracker(0.2)
    pts = [Point(np.full(6, 0.1 * i), [], [], 0.5 * i) for i in (1, 2)]
    assert tr.accept(NAMES, pts, stamp=0.0, receipt=50.0) is None
    assert np.allclose(tr.desired(50.6, 50.6, np.zeros(6))[0], 0.1) and tr.mode == TRAJECTORY
    assert np.allclose(tr.desired(51.1, 51.1, np.zeros(6))[0], 0.2)
    tr.desired(51.3, 51.3, np.zeros(6))
    assert tr.mode == HOLD


def test_multi_point_zero_order_hold_on_state_time():
    tr = tracker(0.2)
    pts = [
        Point(np.full(6, 0.1 * i), np.full(6, 0.01 * i), np.full(6, 0.001 * i), 0.5 * i)
        for i in (1, 2, 3)
    ]
    assert tr.accept(NAMES, pts, stamp=10.0, receipt=0.0) is None
    q, _, _ = tr.desired(10.4, 0.0, np.full(6, -0.1))
    assert tr.mode == HOLD and np.allclose(q, -0.1)  # not started yet
    for t, i in ((10.5, 1), (10.99, 1), (11.0, 2), (11.6, 3), (11.7, 3)):
        q, qd, qdd = tr.desired(t, 0.0, np.zeros(6))
        assert tr.mode == TRAJECTORY
        assert (
            np.allclose(q, 0.1 * i) and np.allclose(qd, 0.01 * i) and np.allclose(qdd, 0.001 * i)
        )
    q, _, _ = tr.desired(11.71, 0.0, np.full(6, 0.29))
    assert tr.mode == HOLD and np.allclose(q, 0.29)


@pytest.mark.parametrize(
    'names, points, reason',
    [
        (NAMES, [Point(np.zeros(7), [], [], 0.0)], 'positions: 7 values for 6 joint names'),
        (NAMES[:5], [Point(np.zeros(5), [], [], 0.0)], "joints missing: ['raptor_joint6']"),
        (NAMES[:5] + ['raptor_joint1'], [Point(np.zeros(6), [], [], 0.0)], 'named twice'),
        (NAMES, [], 'no points'),
        (NAMES, [Point(np.zeros(5), [], [], 0.0)], 'positions'),
        (NAMES, [Point([np.nan] + [0.0] * 5, [], [], 0.0)], 'NaN'),
        (NAMES, [Point(np.zeros(6), np.zeros(3), [], 0.0)], 'velocities'),
        (NAMES, [Point(np.full(6, 2.5), [], [], 0.0)], 'outside its limits'),
        (NAMES, [Point(np.zeros(6), np.full(6, 1e300), [], 0.0)], 'beyond its limit 1 rad/s'),
        (NAMES, [Point(np.zeros(6), [0, 0, 1.01, 0, 0, 0], [], 0.0)], 'raptor_joint3 at 1.0100'),
        (
            NAMES,
            [Point(np.zeros(6), np.zeros(6), [0, 0, 0, 0, 0, -1e6], 0.0)],
            'beyond its limit 50 rad/s^2',
        ),
        (NAMES, [Point(np.zeros(6), [], np.zeros(6), 0.0)], 'accelerations without velocities'),
        (NAMES, [Point(np.zeros(6), [], [], 0.0, effort=np.ones(6))], 'effort values'),
        (NAMES, [Point(np.zeros(6), [], [], -0.1)], 'negative'),
        (NAMES, [Point(np.zeros(6), [], [], 1.0), Point(np.zeros(6), [], [], 1.0)], 'increasing'),
    ],
)
def test_rejected_setpoints_change_nothing(names, points, reason):
    tr = tracker()
    assert tr.accept(NAMES, [Point(np.full(6, 0.2), [], [], 0.0)], 0.0, 0.0) is None
    assert reason in tr.accept(names, points, 0.0, 0.0)
    q, _, _ = tr.desired(0.0, 0.1, np.zeros(6))
    assert tr.mode == SETPOINT and np.allclose(q, 0.2)


def test_hold_recaptures_when_the_arm_was_moved_away():
    tr = tracker()
    tr.desired(0.0, 0.0, np.zeros(6))
    q, _, _ = tr.desired(0.1, 0.1, np.full(6, 0.04))
    assert np.allclose(q, 0.0) and tr.recaptures == 0
    moved = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    q, _, _ = tr.desired(0.2, 0.2, moved)
    assert np.allclose(q, moved) and tr.recaptures == 1 and tr.mode == HOLD


def test_other_joints_in_a_setpoint_are_ignored():
    tr = tracker()
    assert (
        tr.accept(['raptor_jaw', *NAMES], [Point([0.05, *np.full(6, 0.2)], [], [], 0.0)], 0.0, 0.0)
        is None
    )
    q, _, _ = tr.desired(0.0, 0.1, np.zeros(6))
    assert np.allclose(q, 0.2)


def test_after_a_gap_the_desired_position_rejoins_the_setpoint_at_a_bounded_speed():
    """Issue 29, 4b: the controller stalled, the braked arm is 0.1 rad behind the setpoint.

    The desired position starts at the arm and moves at the setpoint's speed plus rejoin_speed,
    then is the setpoint again; without the rejoin it would be the setpoint at once.
    """
    tr = SetpointTracker(NAMES, LO, HI, np.full(6, 1.0), 50.0, 0.5, rejoin_speed=0.05)
    arm = np.zeros(6)
    target, rate = np.full(6, 0.1), np.zeros(6)
    rate[0] = 0.2  # joint 1 moving on at 0.2 rad/s
    tr.rejoin(10.0, arm)
    path = []
    for i in range(300):  # 3 s of states at 100 Hz, one setpoint each
        t = 10.0 + 0.01 * i
        sp = target + rate * (t - 10.0)
        assert tr.accept(NAMES, [Point(sp, rate, [], 0.0)], stamp=0.0, receipt=t) is None
        q, qd, _ = tr.desired(t, t, arm)
        path.append((q, qd, sp))
    steps = np.diff([q for q, _, _ in path], axis=0) / 0.01
    assert np.allclose(path[0][0], arm)  # no jump at the resume
    assert np.all(np.abs(steps) <= np.abs(rate) + 0.05 + 1e-9)
    assert not tr.rejoining and np.allclose(path[-1][0], path[-1][2])  # caught up after 2 s
    assert tr.rejoins == 1
    # a stale setpoint ends the rejoin: holding the measured position
    tr.rejoin(20.0, arm)
    tr.desired(30.0, 30.0, arm)
    assert tr.mode == HOLD and not tr.rejoining


def test_the_rejoin_follows_a_setpoint_without_velocities_within_the_velocity_limits():
    """A position-only stream moving at 0.5 rad/s is caught up; the ramp never beats the limits.

    (The ramp's allowance is what the setpoint moved since the last state, not its velocity
    field, which such a stream leaves empty: read as zero, the ramp would crawl at rejoin_speed.)
    """
    limits = np.full(6, 1.0)
    limits[1] = 0.3
    tr = SetpointTracker(NAMES, LO, HI, limits, 50.0, 0.5, rejoin_speed=0.02)
    arm = np.zeros(6)
    rate = np.zeros(6)
    rate[0], rate[1] = 0.5, 0.25
    tr.rejoin(10.0, arm)
    path = []
    for i in range(300):  # 3 s at 100 Hz
        t = 10.0 + 0.01 * i
        sp = 0.02 + rate * (t - 10.0)  # 0.02 rad ahead: 1 s at rejoin_speed
        assert tr.accept(NAMES, [Point(sp, [], [], 0.0)], stamp=0.0, receipt=t) is None
        path.append(tr.desired(t, t, arm)[0])
    steps = np.abs(np.diff(path, axis=0)) / 0.01
    assert np.all(steps <= limits + 1e-9)
    assert not tr.rejoining, path[-1] - sp
