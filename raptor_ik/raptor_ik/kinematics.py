"""Kinematics helpers on `RaptorModel`: FK + Jacobian in one pass, Euler angles, pose error.

Conventions (thesis ch. 3):
- Geometric Jacobian J (3.9-3.10): 6x6, flange `raptor_tool` in the base frame
  `raptor_base`, linear rows first; twists are [v (m/s), omega (rad/s)] in the base frame.
- ZYX Euler angles Theta = [phi, theta, psi] (roll, pitch, yaw) with
  R = Rz(psi) Ry(theta) Rx(phi) (Fossen, as in 3.14).
- T_Theta (3.16) maps the angular velocity in the *tool* frame to Euler rates
  (its inverse 3.15 is the sum of 3.14, built from body-fixed axes). The analytical
  Jacobian (3.17) is therefore J_A = diag(I, T_Theta) J_tool-angular, where the
  angular rows of J are expressed in the tool frame (omega_tool = R^T omega_base).
  Applying T_Theta to the base-frame rows, as 3.17 literally reads, is only right
  when R = I; the tests check J_A against finite differences of the Euler angles.
- Pose error e = [p_d - p, log(R_d R^T)] (rad): position difference and the
  rotation vector (axis * angle, base frame) that turns R into R_d.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from raptor_description.joint_order import as_vector
from raptor_dynamics.model import RaptorModel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def pose_and_jacobian(
    model: RaptorModel, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flange position p [m] (3,), rotation R (3, 3) and geometric Jacobian J (6, 6) at q [rad].

    One Pinocchio pass on the model's own data; q is not validated (hot path):
    callers pass a finite float vector of length 6.
    """
    md, data, fid = model.model, model.data, model.tool_id
    pin.computeJointJacobians(md, data, q)
    oMf = pin.updateFramePlacement(md, data, fid)
    return oMf.translation, oMf.rotation, pin.getFrameJacobian(md, data, fid, _LWA)


def geometric_jacobian(model: RaptorModel, q) -> np.ndarray:
    """6x6 geometric Jacobian (3.9) of the flange, base frame, linear rows first."""
    return pose_and_jacobian(model, as_vector('q', q))[2]


def euler_zyx(R: np.ndarray) -> np.ndarray:
    """ZYX Euler angles [phi, theta, psi] [rad] of R = Rz(psi) Ry(theta) Rx(phi).

    theta in [-pi/2, pi/2]; the representation is singular at |theta| = pi/2.
    """
    return np.array(
        [
            np.arctan2(R[2, 1], R[2, 2]),
            -np.arcsin(np.clip(R[2, 0], -1.0, 1.0)),
            np.arctan2(R[1, 0], R[0, 0]),
        ]
    )


def rotation_zyx(angles: np.ndarray) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi) for angles [phi, theta, psi] [rad]."""
    (cf, ct, cp), (sf, st, sp) = np.cos(angles), np.sin(angles)
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * st * cf],
            [sp * ct, cp * cf + sp * st * sf, -cp * sf + sp * st * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


def t_theta_inv(angles: np.ndarray) -> np.ndarray:
    """T_Theta^-1 (3.15): Euler rates -> angular velocity in the tool frame."""
    phi, theta = angles[0], angles[1]
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cf, ct * sf], [0.0, -sf, ct * cf]])


def t_theta(angles: np.ndarray) -> np.ndarray:
    """T_Theta (3.16): angular velocity in the tool frame -> Euler rates.

    Singular at cos(theta) = 0.
    """
    phi, theta = angles[0], angles[1]
    cf, sf, ct, tt = np.cos(phi), np.sin(phi), np.cos(theta), np.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def analytical_jacobian(model: RaptorModel, q) -> np.ndarray:
    """Analytical Jacobian J_A = d[p, Theta]/dq (3.13) via (3.17) with tool-frame angular rows."""
    _, R, J = pose_and_jacobian(model, as_vector('q', q))
    ja = J.copy()
    ja[3:] = t_theta(euler_zyx(R)) @ (R.T @ J[3:])
    return ja


def pose_error(p_d: np.ndarray, R_d: np.ndarray, p: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Return e = [p_d - p (m), rotation vector of R_d R^T (rad, base frame)] (6,)."""
    e = np.empty(6)
    e[:3] = p_d - p
    e[3:] = pin.log3(R_d @ R.T)
    return e


def integrate_pose(
    p: np.ndarray, R: np.ndarray, twist: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Pose after holding a base-frame twist [v, omega] for dt [s]: p + v dt, exp(omega dt) R."""
    return p + twist[:3] * dt, pin.exp3(twist[3:] * dt) @ R


def twist_to_base(twist: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Return a tool-frame twist [v, omega] expressed in the base frame (R: tool orientation)."""
    return np.concatenate((R @ twist[:3], R @ twist[3:]))
