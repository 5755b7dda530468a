"""Solvers: J qd = xd where J is regular, the damped bias, DLS(0) = pinv, singular behaviour."""

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from raptor_dynamics.model import RaptorModel
from raptor_ik import solvers
from raptor_ik.solvers import Reason

MODEL = RaptorModel.default()
RNG = np.random.default_rng(7)


def regular_configs(n=8, max_condition=60.0):
    out = []
    while len(out) < n:
        q = RNG.uniform(MODEL.lower * 0.8, MODEL.upper * 0.8)
        if np.linalg.cond(MODEL.jacobian(q)) < max_condition:
            out.append(q)
    return out


REGULAR = regular_configs()
XD = [RNG.normal(size=6) * [0.1, 0.1, 0.1, 0.3, 0.3, 0.3] for _ in REGULAR]
CASES = list(zip(REGULAR, XD))


@pytest.mark.parametrize('q, xd', CASES)
def test_inverse_and_pinv_solve_exactly_where_regular(q, xd):
    J = MODEL.jacobian(q)
    for res in (
        solvers.solve_inverse(J, xd),
        solvers.solve_pinv(J, xd, q=q, lower=MODEL.lower, upper=MODEL.upper),
    ):
        np.testing.assert_allclose(J @ res.qd, xd, atol=1e-9)
        assert res.reason is Reason.OK
        np.testing.assert_allclose(res.manipulability, abs(np.linalg.det(J)), rtol=1e-9)
        np.testing.assert_allclose(
            res.sigma_min, np.linalg.svd(J, compute_uv=False)[-1], rtol=1e-9
        )
    np.testing.assert_allclose(solvers.solve_inverse(J, xd).qd, np.linalg.solve(J, xd), atol=1e-9)


@pytest.mark.parametrize('q, xd', CASES)
@pytest.mark.parametrize('lam', [1e-3, 0.01, 0.1])
def test_dls_is_4_16_with_the_expected_bias(q, xd, lam):
    J = MODEL.jacobian(q)
    res = solvers.solve_dls(J, xd, damping=lam)
    A = J @ J.T + lam**2 * np.eye(6)
    np.testing.assert_allclose(res.qd, J.T @ np.linalg.solve(A, xd), atol=1e-9)
    # residual of the damped solution: xd - J qd = lambda^2 (J J^T + lambda^2 I)^-1 xd
    np.testing.assert_allclose(xd - J @ res.qd, lam**2 * np.linalg.solve(A, xd), atol=1e-9)
    # (4.15) form
    np.testing.assert_allclose(
        res.qd, np.linalg.solve(J.T @ J + lam**2 * np.eye(6), J.T @ xd), atol=1e-9
    )


@pytest.mark.parametrize('q, xd', CASES)
def test_dls_at_zero_damping_equals_pinv(q, xd):
    J = MODEL.jacobian(q)
    np.testing.assert_allclose(
        solvers.solve_dls(J, xd, damping=0.0).qd, solvers.solve_pinv(J, xd).qd, atol=1e-9
    )
    np.testing.assert_allclose(solvers.solve_pinv(J, xd).qd, np.linalg.pinv(J) @ xd, atol=1e-9)


def test_adaptive_dls_damps_only_below_epsilon():
    J = MODEL.jacobian(REGULAR[0])
    s_min = np.linalg.svd(J, compute_uv=False)[-1]
    xd = XD[0]
    free = solvers.solve_adaptive_dls(J, xd, epsilon=0.5 * s_min, damping_max=0.1)
    assert free.damping == 0.0 and free.reason is Reason.OK
    np.testing.assert_allclose(J @ free.qd, xd, atol=1e-9)
    eps = 2.0 * s_min
    damped = solvers.solve_adaptive_dls(J, xd, epsilon=eps, damping_max=0.1)
    lam = 0.1 * np.sqrt(1 - (s_min / eps) ** 2)
    assert damped.damping == pytest.approx(lam) and damped.reason is Reason.DAMPED
    np.testing.assert_allclose(damped.qd, solvers.solve_dls(J, xd, damping=lam).qd, atol=1e-12)
    assert solvers.adaptive_damping(0.0, 0.05, 0.1) == pytest.approx(0.1)


@given(st.lists(st.floats(-1, 1), min_size=6, max_size=6))
@settings(max_examples=50, deadline=None)
def test_transpose_optimal_step_never_increases_the_residual(xd):
    xd = np.asarray(xd)
    J = MODEL.jacobian(REGULAR[1])
    res = solvers.solve_transpose(J, xd)
    assert np.linalg.norm(xd - J @ res.qd) <= np.linalg.norm(xd) + 1e-12
    # alpha minimises the residual along J^T xd: any other step is no better
    g = J.T @ xd
    for a in (0.5, 2.0):
        assert (
            np.linalg.norm(xd - J @ res.qd)
            <= np.linalg.norm(xd - a * res.extra['alpha'] * J @ g) + 1e-12
        )


def test_transpose_fixed_gain():
    J, xd = MODEL.jacobian(REGULAR[2]), XD[2]
    np.testing.assert_allclose(solvers.solve_transpose(J, xd, gain=0.7).qd, 0.7 * J.T @ xd)


def test_singular_configurations():
    J = MODEL.jacobian(MODEL.q_init)  # arm stretched: q3 = 0
    xd = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
    inv = solvers.solve_inverse(J, xd)
    assert inv.reason is Reason.SINGULAR and not inv.qd.any()
    assert inv.condition > 1e12 and inv.manipulability < 1e-12
    dls = solvers.solve_dls(J, xd, damping=0.01)
    assert np.all(np.isfinite(dls.qd)) and np.abs(dls.qd).max() < 1.0 / 0.01
    # near the singularity the plain inverse amplifies by ~1/s_min; DLS stays bounded by
    # 1/(2 lambda)
    q = MODEL.q_init.copy()
    q[2] = -1e-5
    J = MODEL.jacobian(q)
    assert np.abs(solvers.solve_inverse(J, xd).qd).max() > 1e3
    s = np.linalg.svd(J, compute_uv=False)
    assert (
        np.linalg.norm(solvers.solve_dls(J, xd, damping=0.01).qd)
        <= np.linalg.norm(xd) / 0.02 + 1e-9
    )
    assert s[-1] < 1e-4


def test_pinv_null_space_term_moves_joints_to_mid_range_without_moving_the_tool():
    q = MODEL.q_init.copy()  # singular: a self-motion direction exists
    J = MODEL.jacobian(q)
    xd = np.zeros(6)
    res = solvers.solve_pinv(
        J, xd, q=q, lower=MODEL.lower, upper=MODEL.upper, nullspace_gain=100.0
    )
    assert res.reason is Reason.SINGULAR
    np.testing.assert_allclose(J @ res.qd, 0.0, atol=1e-12)
    grad = solvers.joint_limit_gradient(q, MODEL.lower, MODEL.upper)
    assert np.linalg.norm(res.qd) > 0 and res.qd @ grad > 0  # descends the joint-limit cost
    # the objective points from the joint to mid-range
    mid = 0.5 * (MODEL.lower + MODEL.upper)
    assert np.all(np.sign(grad[q != mid]) == np.sign((mid - q)[q != mid]))
