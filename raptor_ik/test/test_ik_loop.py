import numpy as np
import pytest

from raptor_dynamics.model import RaptorModel
from raptor_ik.ik_loop import IKLoop, MAX_CATCH_UP
from raptor_ik.rate_ik import RateIK

RATE = 100.0
#: Clear of singularities and joint limits.
Q0 = np.array([0.0, -1.2, -0.5, -0.02, -np.pi / 2, 0.0])
X = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])


@pytest.fixture
def model() -> RaptorModel:
    return RaptorModel.default()


def make_loop(model: RaptorModel, revise: float = 0.02, resync: float = 0.2) -> IKLoop:
    return IKLoop(
        RateIK(model, q0=Q0), RATE, twist_timeout=0.1, resync_threshold=resync, revise_twist=revise
    )


def test_no_step_before_the_ik_exists():
    loop = IKLoop(None, RATE, 0.1, 0.2, 0.02)
    assert loop.tick(0.0, Q0) is None
    assert loop.set_twist(X, 'raptor_base', 0.0) is False


def test_a_stale_twist_holds_and_a_fresh_one_moves(model):
    loop = make_loop(model)
    loop.set_twist(X, 'raptor_base', 0.0)
    assert not loop.tick(0.01, Q0).stale
    assert loop.tick(0.2, Q0).stale


def test_a_late_tick_catches_up_in_periods_and_drops_what_is_beyond_the_cap(model):
    loop = make_loop(model, resync=0.0)
    loop.tick(0.0, Q0)
    loop.tick(0.035, Q0)
    assert loop.counts['catch_up_steps'] == 3
    loop.tick(0.035 + MAX_CATCH_UP + 0.05, Q0)
    assert loop.counts['dropped_time_ms'] == 50


def test_a_deviating_arm_resyncs_the_ik(model):
    loop = make_loop(model)
    loop.tick(0.0, Q0)
    step = loop.tick(0.01, Q0 + np.array([0.3, 0, 0, 0, 0, 0]))
    assert loop.counts['resyncs_automatic'] == 1
    assert step.q[0] == pytest.approx(0.3, abs=1e-3)


def test_a_changed_twist_revises_the_current_step_as_if_it_had_been_there(model):
    loop, reference = make_loop(model), make_loop(model)
    loop.tick(0.0, Q0)
    reference.tick(0.0, Q0)
    loop.tick(0.01, Q0)  # stale: no twist yet
    assert loop.set_twist(X, 'raptor_base', 0.012)
    revised, remaining = loop.revise(0.012)
    reference.set_twist(X, 'raptor_base', 0.0)
    expected = reference.tick(0.01, Q0)
    np.testing.assert_allclose(revised.q, expected.q)
    np.testing.assert_allclose(revised.qd, expected.qd)
    assert np.max(np.abs(revised.qd)) > 0.0
    assert remaining == pytest.approx(0.008)
    assert loop.counts['revised_setpoints'] == 1


def test_small_changes_late_twists_and_revise_zero_wait_for_the_tick(model):
    loop = make_loop(model)
    loop.set_twist(X, 'raptor_base', 0.0)
    loop.tick(0.0, Q0)
    assert not loop.set_twist(X + 0.01, 'raptor_base', 0.001)  # below revise_twist
    assert loop.set_twist(-X, 'raptor_base', 0.002)  # a reversal
    assert not loop.set_twist(-X, 'raptor_base', 0.0105)  # the tick is due anyway
    off = make_loop(model, revise=0.0)
    off.tick(0.0, Q0)
    assert not off.set_twist(X, 'raptor_base', 0.001)


def test_a_change_of_frame_revises(model):
    loop = make_loop(model)
    loop.set_twist(X, 'raptor_base', 0.0)
    loop.tick(0.0, Q0)
    assert loop.set_twist(X, 'raptor_tool', 0.001)


def test_the_defaults_stop_the_tool_within_20_mm_of_the_last_twist(model):
    """Joystick lost at full stick on one axis (0.2 m/s).

    The tool stops within 20 mm of where the last twist found it (twist_timeout at that speed plus
    the ramp-down).
    """
    from raptor_ik.dls_ik_node import SPECS
    from raptor_teleop.teleop_params import MAPPING_PARAMS

    defaults = {s.name: s.default for s in SPECS}
    speed = next(p[1] for p in MAPPING_PARAMS if p[0] == 'scale_linear.x')
    loop = IKLoop(RateIK(model, q0=Q0), defaults['rate'], defaults['twist_timeout'], 0.0)
    period, twist = (
        1.0 / defaults['rate'],
        np.array([-speed, 0.0, 0.0, 0.0, 0.0, 0.0]),
    )  # towards the base
    t, last_twist, step = 0.0, 0.5, None
    positions = []
    while t < 2.0:
        if (
            t <= last_twist and round(t / period) % 2 == 0
        ):  # twists at 50 Hz until the joystick is lost
            loop.set_twist(twist, 'raptor_base', t)
        step = loop.tick(t, loop.ik.q)
        positions.append((t, model.fk(step.q)[:3, 3]))
        t += period
    k = next(i for i, (s, _) in enumerate(positions) if s >= last_twist)
    at_loss, final = positions[k][1], positions[-1][1]
    assert speed == pytest.approx(0.2)
    assert np.linalg.norm(at_loss - positions[k - 1][1]) / period == pytest.approx(
        speed, rel=0.02
    )  # full speed
    assert np.max(np.abs(step.qd)) == 0.0
    assert 0.0 < np.linalg.norm(final - at_loss) <= 0.020


def test_the_setpoint_leads_an_arm_that_stopped_following_by_at_most_follow_error(model):
    """Issue 29, 4b: the controller stalls, the plant brakes; joint_states stay fresh.

    With follow_error the loop stops integrating once the commanded joints are that far ahead of
    the braked arm (plus the ramp-down); without it the setpoint runs on with the stick.
    """
    leads = {}
    for bound in (0.0, 0.05):
        loop = IKLoop(RateIK(model, q0=Q0), RATE, 0.1, 0.2, 0.02, follow_error=bound)
        arm, lead = Q0.copy(), []
        for i in range(300):  # 3 s; the arm follows for 1 s, then stays braked
            t = i / RATE
            loop.set_twist(X, 'raptor_base', t)
            step = loop.tick(t, arm)
            if t < 1.0:
                arm = step.q.copy()
            else:
                lead.append(float(np.abs(step.q - arm).max()))
        leads[bound] = (max(lead), loop.counts['follow_hold_cycles'])
    assert leads[0.0][1] == 0 and leads[0.0][0] > 0.1  # on to the resync at 0.2 rad
    assert leads[0.05][0] < 0.06 and leads[0.05][1] > 150
    # a following arm never holds
    loop = IKLoop(RateIK(model, q0=Q0), RATE, 0.1, 0.2, 0.02, follow_error=0.05)
    arm = Q0.copy()
    for i in range(100):
        loop.set_twist(X, 'raptor_base', i / RATE)
        arm = loop.tick(i / RATE, arm).q.copy()
    assert loop.counts['follow_hold_cycles'] == 0 and not loop.lagging


def test_an_arm_left_behind_resyncs_and_an_arm_that_follows_late_does_not_hold(model):
    """follow_error's hold does not stick, and a lagging but following arm is not held.

    An arm that stays more than follow_error behind (held against an obstacle) gets the
    setpoint back after FOLLOW_RESYNC_AFTER; an arm that follows 40 ms late (the loop delay and
    the state's age at 100 Hz) at the fastest default stick never trips the default bound.
    """
    from raptor_ik.dls_ik_node import SPECS
    from raptor_teleop.teleop_params import MAPPING_PARAMS

    bound = next(s.default for s in SPECS if s.name == 'follow_error')
    loop = IKLoop(RateIK(model, q0=Q0), RATE, 0.1, 0.0, 0.02, follow_error=bound)
    held, lead = Q0.copy(), []
    for i in range(300):  # 3 s against an obstacle at Q0
        loop.set_twist(X * 2.0, 'raptor_base', i / RATE)
        lead.append(float(np.abs(loop.tick(i / RATE, held).q - held).max()))
    assert loop.counts['resyncs_lagging'] >= 2
    assert max(lead) < bound + 0.02 and min(lead[100:]) < 0.005  # back at the arm, then on
    speed = next(p[1] for p in MAPPING_PARAMS if p[0] == 'scale_linear.x')
    loop = IKLoop(RateIK(model, q0=Q0), RATE, 0.1, 0.0, 0.02, follow_error=bound)
    late = [Q0.copy()] * 4
    for i in range(300):
        loop.set_twist(np.array([speed, 0.0, 0.0, 0.0, 0.0, 0.0]), 'raptor_base', i / RATE)
        late.append(loop.tick(i / RATE, late[-4]).q.copy())
    assert loop.counts['follow_hold_cycles'] == 0
