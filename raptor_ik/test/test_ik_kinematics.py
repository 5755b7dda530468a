"""Kinematics helpers.

Jacobians against finite differences of FK, Euler angles, T_Theta (3.14-3.17).
"""

import numpy as np
import pinocchio as pin
import pytest

from raptor_dynamics.model import RaptorModel
from raptor_ik.kinematics import (
    analytical_jacobian,
    euler_zyx,
    geometric_jacobian,
    integrate_pose,
    pose_and_jacobian,
    pose_error,
    rotation_zyx,
    t_theta,
    t_theta_inv,
    twist_to_base,
)

MODEL = RaptorModel.default()
RNG = np.random.default_rng(4)
CONFIGS = [MODEL.q_init, np.array([0.8805, 0.6590, -1.0639, 0.4013, -0.6905, 0.0028])] + [
    RNG.uniform(MODEL.lower * 0.8, MODEL.upper * 0.8) for _ in range(6)
]
H = 1e-6


def fk(q):
    T = MODEL.fk(q)
    return T[:3, 3], T[:3, :3]


@pytest.mark.parametrize('q', CONFIGS)
def test_geometric_jacobian_equals_finite_differences(q):
    J = geometric_jacobian(MODEL, q)
    p0, R0 = fk(q)
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = H
        (pp, Rp), (pm, Rm) = fk(q + dq), fk(q - dq)
        np.testing.assert_allclose(J[:3, i], (pp - pm) / (2 * H), atol=1e-8)
        omega = (pin.log3(Rp @ R0.T) - pin.log3(Rm @ R0.T)) / (2 * H)
        np.testing.assert_allclose(J[3:, i], omega, atol=1e-8)


@pytest.mark.parametrize('q', CONFIGS)
def test_analytical_jacobian_equals_finite_differences_of_euler_angles(q):
    JA = analytical_jacobian(MODEL, q)
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = H
        (pp, Rp), (pm, Rm) = fk(q + dq), fk(q - dq)
        dtheta = np.angle(np.exp(1j * (euler_zyx(Rp) - euler_zyx(Rm)))) / (2 * H)
        np.testing.assert_allclose(JA[:3, i], (pp - pm) / (2 * H), atol=1e-8)
        np.testing.assert_allclose(JA[3:, i], dtheta, atol=1e-6)


@pytest.mark.parametrize('q', CONFIGS[1:])
def test_analytical_jacobian_is_3_17_with_tool_frame_angular_rows(q):
    p, R, J = pose_and_jacobian(MODEL, q)
    block = np.eye(6)
    block[3:, 3:] = t_theta(euler_zyx(R))
    body = J.copy()
    body[3:] = R.T @ J[3:]
    np.testing.assert_allclose(analytical_jacobian(MODEL, q), block @ body, atol=1e-12)


def test_t_theta_is_the_inverse_of_3_15_and_maps_3_14():
    angles = np.array([0.3, -0.7, 1.9])
    np.testing.assert_allclose(t_theta(angles) @ t_theta_inv(angles), np.eye(3), atol=1e-12)
    # (3.14): omega_tool = [phid,0,0] + Rphi^T [0,thetad,0] + Rphi^T Rtheta^T [0,0,psid]
    rates = np.array([0.2, -0.4, 0.9])
    rx = pin.exp3(np.array([angles[0], 0, 0]))
    ry = pin.exp3(np.array([0, angles[1], 0]))
    omega = (
        np.array([rates[0], 0, 0])
        + rx.T @ np.array([0, rates[1], 0])
        + rx.T @ ry.T @ np.array([0, 0, rates[2]])
    )
    np.testing.assert_allclose(t_theta_inv(angles) @ rates, omega, atol=1e-12)


def test_euler_round_trip_and_rotation_convention():
    for _ in range(20):
        angles = RNG.uniform([-3, -1.5, -3], [3, 1.5, 3])
        R = rotation_zyx(angles)
        np.testing.assert_allclose(euler_zyx(R), angles, atol=1e-10)
        expect = (
            pin.exp3(np.array([0, 0, angles[2]]))
            @ pin.exp3(np.array([0, angles[1], 0]))
            @ pin.exp3(np.array([angles[0], 0, 0]))
        )
        np.testing.assert_allclose(R, expect, atol=1e-12)


def test_pose_error_and_integration_are_consistent():
    p, R = fk(CONFIGS[1])
    twist = np.array([0.1, -0.2, 0.05, 0.3, -0.1, 0.2])
    p2, R2 = integrate_pose(p, R, twist, 0.5)
    np.testing.assert_allclose(pose_error(p2, R2, p, R), twist * 0.5, atol=1e-12)
    np.testing.assert_allclose(pose_error(p, R, p, R), np.zeros(6), atol=1e-12)


def test_tool_frame_twist_rotates_into_base():
    _, R = fk(CONFIGS[1])
    twist = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.5])
    base = twist_to_base(twist, R)
    np.testing.assert_allclose(base[:3], 0.1 * R[:, 2])
    np.testing.assert_allclose(base[3:], 0.5 * R[:, 2])


def test_pose_and_jacobian_matches_model_and_rejects_bad_q():
    q = CONFIGS[2]
    p, R, J = pose_and_jacobian(MODEL, q)
    np.testing.assert_allclose(J, MODEL.jacobian(q), atol=1e-14)
    np.testing.assert_allclose(p, MODEL.fk(q)[:3, 3], atol=1e-14)
    with pytest.raises(ValueError, match='q'):
        geometric_jacobian(MODEL, [0.0] * 5)
    with pytest.raises(ValueError, match='NaN'):
        analytical_jacobian(MODEL, [np.nan] * 6)
