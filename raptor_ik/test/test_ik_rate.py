"""Limits stage and the RateIK stepper: tracking, frames, stale stop, resync, limits."""

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from raptor_dynamics.model import RaptorModel
from raptor_ik import limits
from raptor_ik.kinematics import pose_and_jacobian, pose_error
from raptor_ik.rate_ik import RateIK, RateIKConfig, TOOL_FRAME
from raptor_ik.solvers import Reason

MODEL = RaptorModel.default()
Q_WORK = np.array([0.3, 0.5, -1.0, 0.4, -0.8, 0.2])
DT = 0.005


def test_velocity_scale_keeps_direction():
    qd = np.array([2.0, -0.5, 0.1, 0.0, 3.0, -1.0])
    lim = MODEL.velocity_limit
    k = limits.velocity_scale(qd, lim)
    assert np.max(np.abs(k * qd) / lim) == pytest.approx(1.0)
    assert limits.velocity_scale(qd * 0.01, lim) == 1.0


@settings(max_examples=2000, deadline=None)
@given(st.lists(st.floats(-10.0, 10.0), min_size=6, max_size=6))
def test_velocity_scaled_rates_never_exceed_a_limit_by_rounding(rates):
    """smc_controller refuses a setpoint one rounding step above a velocity limit."""
    qd = np.array(rates)
    lim = MODEL.velocity_limit
    k = limits.velocity_scale(qd, lim)
    assert np.all(np.abs(qd * k) <= lim)
    assert k == 1.0 or np.max(np.abs(qd * k) / lim) == pytest.approx(1.0)


def test_velocity_scale_of_a_rate_that_rounds_above_its_limit():
    qd = np.array([-4.796465730795543, 0.0, 0.0, 0.0, 0.0, 0.0])
    lim = np.full(6, 1.5)
    assert abs(qd[0]) * (1.0 / (abs(qd[0]) / 1.5)) > 1.5  # the rounding the scale must absorb
    assert abs(qd[0] * limits.velocity_scale(qd, lim)) <= 1.5


@settings(max_examples=500, deadline=None)
@given(
    st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
    st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
)
def test_acceleration_limited_rates_stay_between_the_old_and_the_new(prev, new):
    qd_prev, qd = np.array(prev), np.array(new)
    out, _ = limits.limit_acceleration(qd, qd_prev, 0.01, 5.0)
    assert np.all(out >= np.minimum(qd_prev, qd)) and np.all(out <= np.maximum(qd_prev, qd))


def test_singularity_scale_ramp():
    assert limits.singularity_scale(10.0, True, 20.0, 40.0) == 1.0
    assert limits.singularity_scale(30.0, True, 20.0, 40.0) == pytest.approx(0.5)
    assert limits.singularity_scale(50.0, True, 20.0, 40.0) == 0.0
    assert limits.singularity_scale(50.0, False, 20.0, 40.0) == 1.0


def test_acceleration_limit_and_deceleration():
    qd, clipped = limits.limit_acceleration(np.ones(6), np.zeros(6), 0.01, 10.0)
    assert clipped and np.max(np.abs(qd)) == pytest.approx(0.1)
    v = np.array([1.0, -2.0, 0, 0, 0, 0])
    w = limits.decelerate(v, 0.01, 20.0)
    np.testing.assert_allclose(w, v * 0.9)
    assert not limits.decelerate(v * 0.01, 0.01, 20.0).any()


@given(
    st.lists(st.floats(-5, 5), min_size=6, max_size=6),
    st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
)
@settings(max_examples=100, deadline=None)
def test_position_clamp_never_leaves_the_limits(qd, frac):
    q = 0.5 * (MODEL.lower + MODEL.upper) + np.asarray(frac) * 0.5 * (MODEL.upper - MODEL.lower)
    out, _ = limits.clamp_to_position_limits(
        q, np.asarray(qd), 0.01, MODEL.lower, MODEL.upper, 5.0
    )
    nxt = q + out * 0.01
    assert np.all(nxt <= MODEL.upper + 1e-12) and np.all(nxt >= MODEL.lower - 1e-12)


def run(ik, twist, seconds, dt=DT, frame='raptor_base'):
    steps = [ik.step(dt, twist, frame) for _ in range(int(round(seconds / dt)))]
    return steps


def test_closed_loop_tracks_the_integrated_twist_without_drift():
    ik = RateIK(MODEL, RateIKConfig(method='dls'), q0=Q_WORK)
    p0, R0, _ = pose_and_jacobian(MODEL, Q_WORK)
    p0, R0 = p0.copy(), R0.copy()
    twist = np.array([-0.05, -0.03, 0.02, 0.1, 0.0, -0.1])
    run(ik, twist, 2.0)
    p, R, _ = pose_and_jacobian(MODEL, ik.q)
    p_d, R_d = ik.desired_pose
    np.testing.assert_allclose(pose_error(p_d, R_d, p, R), 0.0, atol=2e-4)
    np.testing.assert_allclose(p_d - p0, twist[:3] * 2.0, atol=1e-9)


def test_open_loop_drifts_more_than_closed_loop():
    twist = np.array([0.08, 0.05, -0.04, 0.3, -0.2, 0.2])
    errs = {}
    for closed in (False, True):
        ik = RateIK(MODEL, RateIKConfig(method='dls', closed_loop=closed), q0=Q_WORK)
        run(ik, twist, 1.5, dt=0.02)
        p, R, _ = pose_and_jacobian(MODEL, ik.q)
        errs[closed] = np.linalg.norm(pose_error(*ik.desired_pose, p, R)[:3])
    assert errs[True] < 0.2 * errs[False]


def test_tool_frame_twist_is_rotated_by_the_tool_orientation():
    ik = RateIK(MODEL, q0=Q_WORK)
    p0, R0, _ = pose_and_jacobian(MODEL, Q_WORK)
    p0, R0 = p0.copy(), R0.copy()
    ik.step(DT, np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.0]), TOOL_FRAME)
    p_d, _ = ik.desired_pose
    np.testing.assert_allclose(p_d - p0, 0.1 * DT * R0[:, 2], atol=1e-12)


def test_stale_input_decelerates_with_bounded_rate_and_holds():
    cfg = RateIKConfig(stop_deceleration=10.0)
    ik = RateIK(MODEL, cfg, q0=Q_WORK)
    run(ik, np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]), 1.0)
    qd_prev = ik.qd
    assert np.abs(qd_prev).max() > 0.05
    steps = run(ik, None, 0.3)
    for s in steps:
        assert s.stale and s.result.reason is Reason.STOPPING
        assert np.max(np.abs(s.qd - qd_prev)) <= cfg.stop_deceleration * DT + 1e-12
        qd_prev = s.qd
    assert not steps[-1].qd.any()
    held = ik.q
    run(ik, None, 0.1)
    np.testing.assert_array_equal(ik.q, held)
    # fresh input again: continues from where it stopped, nothing is pulled back
    s = ik.step(DT, np.zeros(6))
    np.testing.assert_allclose(s.error, 0.0, atol=1e-12)
    assert np.abs(s.qd).max() < 1e-9


def test_resync_and_deviation():
    ik = RateIK(MODEL, q0=Q_WORK)
    run(ik, np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]), 0.5)
    measured = Q_WORK + 0.05
    assert ik.deviation(measured) > 0.01
    ik.resync(measured)
    np.testing.assert_allclose(ik.q, measured)
    assert not ik.qd.any() and ik.deviation(measured) == 0.0
    outside = MODEL.upper + 0.1
    ik.resync(outside)
    np.testing.assert_allclose(ik.q, MODEL.upper)


def test_driving_into_joint_limits_never_leaves_them_and_reports_clamped():
    q0 = np.array([1.9, 0.5, -1.0, 0.4, -0.8, 0.2])  # joint 1 close to its +2.094 limit
    ik = RateIK(MODEL, q0=q0)
    steps = run(ik, MODEL.jacobian(q0)[:, 0] * 0.5, 2.0)  # the twist of joint 1 alone at 0.5 rad/s
    qs = np.array([s.q for s in steps])
    assert np.all(qs <= MODEL.upper + 1e-12) and np.all(qs >= MODEL.lower - 1e-12)
    assert any(s.result.clamped for s in steps)
    assert steps[-1].result.reason in (
        Reason.JOINT_LIMIT,
        Reason.SINGULARITY_STOP,
        Reason.SINGULARITY_SCALED,
    )
    assert qs[:, 0].max() > MODEL.upper[0] - 0.01


@pytest.mark.parametrize('method', ['inverse', 'pinv', 'transpose', 'dls', 'adaptive_dls'])
def test_every_method_respects_rate_and_position_limits_through_the_stretch_singularity(method):
    ik = RateIK(
        MODEL, RateIKConfig(method=method), q0=np.array([0.0, 0.2, -0.6, 0.4, -1.5708, 0.0])
    )
    steps = run(ik, np.array([0.15, 0.0, 0.0, 0.0, 0.0, 0.0]), 3.0, dt=0.002)
    qd = np.array([s.qd for s in steps])
    qs = np.array([s.q for s in steps])
    assert np.all(np.isfinite(qd))
    assert np.max(np.abs(qd) / MODEL.velocity_limit) <= 1.0 + 1e-9
    assert np.all(qs <= MODEL.upper + 1e-12) and np.all(qs >= MODEL.lower - 1e-12)
    assert np.max(np.abs(np.diff(qd, axis=0))) / 0.002 <= 20.0 + 1e-6 or method == 'transpose'


def test_outputs_accelerations_as_filtered_differences():
    cfg = RateIKConfig(accel_filter_tau=0.0)
    ik = RateIK(MODEL, cfg, q0=Q_WORK)
    a = ik.step(DT, np.array([0.05, 0, 0, 0, 0, 0]))
    b = ik.step(DT, np.array([0.05, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(b.qdd, (b.qd - a.qd) / DT, atol=1e-9)
    np.testing.assert_allclose(b.q - a.q, b.qd * DT, atol=1e-12)


def test_bad_inputs_and_settings_are_refused():
    ik = RateIK(MODEL, q0=Q_WORK)
    with pytest.raises(ValueError, match='twist'):
        ik.step(DT, np.array([np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match='frame'):
        ik.step(DT, np.zeros(6), 'world')
    with pytest.raises(ValueError, match='dt'):
        ik.step(0.0, np.zeros(6))
    with pytest.raises(ValueError, match='method'):
        RateIK(MODEL, RateIKConfig(method='magic'))
    with pytest.raises(ValueError, match='hard_stop'):
        ik.set_config(RateIKConfig(singularity_lower=50.0, singularity_hard_stop=40.0))
    assert ik.config.singularity_lower == RateIKConfig().singularity_lower


def test_an_absurd_twist_is_refused_and_leaves_the_state_finite():
    ik = RateIK(RaptorModel.default(), q0=np.array([0.0, -1.2, -0.5, -0.02, -np.pi / 2, 0.0]))
    q0 = ik.q
    for _ in range(3):
        with pytest.raises(ValueError, match='non-finite state'):
            ik.step(0.01, np.array([0.0, 0.0, 0.0, 1e300, 1e300, 1e300]))
    np.testing.assert_array_equal(ik.q, q0)
    step = ik.step(0.01, np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert np.all(np.isfinite(step.q)) and step.result.reason.value != 'singular'
    assert np.max(np.abs(step.qd)) > 0.0
