"""Limits stage applied to solver joint rates.

Singularity scale-down, velocity, acceleration, position.

All rates in rad/s, positions in rad, dt in s. Scaling functions scale the
whole vector (direction kept); only the position stage acts per joint.
"""

from __future__ import annotations

import numpy as np


def singularity_scale(
    condition: float, approaching: bool, lower: float, hard_stop: float
) -> float:
    """MoveIt-Servo-style factor in [0, 1] from the Jacobian condition number.

    Moving away from the singularity (approaching False) is never scaled.
    Approaching it: 1 below `lower`, a linear ramp to 0 between `lower` and
    `hard_stop`, and 0 (halt) at or beyond `hard_stop`.
    """
    if not approaching or condition <= lower:
        return 1.0
    if condition >= hard_stop:
        return 0.0
    return 1.0 - (condition - lower) / (hard_stop - lower)


def velocity_scale(qd: np.ndarray, limit: np.ndarray) -> float:
    """Largest factor <= 1 that keeps every |qd_i| within limit_i, rounding included.

    1 / ratio alone leaves the fastest joint one rounding step above its limit in some cases,
    which a consumer that checks the limit strictly (smc_controller) refuses.
    """
    ratio = float((np.abs(qd) / limit).max())
    if ratio <= 1.0:
        return 1.0
    k = 1.0 / ratio
    while np.any(np.abs(qd * k) > limit):
        k = float(np.nextafter(k, 0.0))
    return k


def limit_acceleration(
    qd: np.ndarray, qd_prev: np.ndarray, dt: float, accel_limit: float
) -> tuple[np.ndarray, bool]:
    """Return qd, its change from qd_prev scaled to max |qdd_i| <= accel_limit [rad/s^2]."""
    delta = qd - qd_prev
    peak = float(np.abs(delta).max())
    step = accel_limit * dt
    if peak <= step:
        return qd, False
    out = qd_prev + delta * (step / peak)
    # Between qd_prev and qd, also after rounding: both within a limit means the result is too.
    return np.clip(out, np.minimum(qd_prev, qd), np.maximum(qd_prev, qd)), True


def decelerate(qd: np.ndarray, dt: float, deceleration: float) -> np.ndarray:
    """Return qd ramped towards zero by deceleration*dt on the fastest joint, direction kept."""
    peak = float(np.abs(qd).max())
    if peak <= deceleration * dt:
        return np.zeros_like(qd)
    return qd * (1.0 - deceleration * dt / peak)


def clamp_to_position_limits(
    q: np.ndarray,
    qd: np.ndarray,
    dt: float,
    lower: np.ndarray,
    upper: np.ndarray,
    deceleration: float,
) -> tuple[np.ndarray, bool]:
    """Per-joint rates that keep q + qd dt inside [lower, upper].

    Approaching a limit the rate towards it is at most sqrt(2 a d) (a =
    deceleration, d = distance left), so the joint brakes with bounded
    deceleration and stops at the limit; motion away is never limited. A joint
    already outside its range may only move back in. Returns (qd, clamped).
    """
    peak = float(np.abs(qd).max())
    gap = min(float((upper - q).min()), float((q - lower).min()))
    if gap > 0.0 and peak * dt <= gap and peak * peak <= 2.0 * deceleration * gap:
        return qd, False  # fast path: far from every limit
    up = np.maximum(upper - q, 0.0)
    down = np.maximum(q - lower, 0.0)
    hi = np.minimum(up / dt, np.sqrt(2.0 * deceleration * up))
    lo = -np.minimum(down / dt, np.sqrt(2.0 * deceleration * down))
    out = np.clip(qd, lo, hi)
    return out, bool(np.any(out != qd))
