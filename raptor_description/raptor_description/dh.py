"""Denavit-Hartenberg kinematics straight from the table (numpy, no Pinocchio).

Used to generate the URDF and as the independent reference that the URDF is
checked against. Angles in rad, lengths in m.
"""

from __future__ import annotations

import numpy as np

from raptor_description.config import ArmConfig, DH


def rot_x(angle: float) -> np.ndarray:
    """4x4 homogeneous rotation about x."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_z(angle: float) -> np.ndarray:
    """4x4 homogeneous rotation about z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def translation(x: float, y: float, z: float) -> np.ndarray:
    """4x4 homogeneous translation."""
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def dh_fixed(dh: DH) -> np.ndarray:
    """Return the joint-independent part of A_i: Tz(d) Tx(a) Rx(alpha)."""
    return translation(0.0, 0.0, dh.d) @ translation(dh.a, 0.0, 0.0) @ rot_x(dh.alpha)


def dh_transform(dh: DH, q: float) -> np.ndarray:
    """A_i(q) = Rz(q + theta_offset) Tz(d) Tx(a) Rx(alpha) (Spong convention)."""
    return rot_z(q + dh.theta_offset) @ dh_fixed(dh)


def dh_frames(cfg: ArmConfig, q: np.ndarray) -> list[np.ndarray]:
    """Base->frame i transforms T_0^i for i = 1..6 at joint angles q [rad]."""
    t = np.eye(4)
    frames = []
    for link, qi in zip(cfg.links, q):
        t = t @ dh_transform(link.dh, float(qi))
        frames.append(t)
    return frames


def dh_fk(cfg: ArmConfig, q: np.ndarray) -> np.ndarray:
    """Base->flange transform T_0^6 at joint angles q [rad]."""
    return dh_frames(cfg, q)[-1]
