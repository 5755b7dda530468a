"""Which desired trajectory the controller tracks at time t: setpoint rules (pure core).

Rules: a point outside the joint position, velocity or acceleration limits is refused (the whole
setpoint). A one-point setpoint is the desired state (missing velocities/accelerations are zero)
from its receipt on, whatever its stamp and time_from_start, valid until its receipt time (node
clock) + `timeout`. A multi-point setpoint gives desired(t) = its last point with start +
time_from_start <= t (zero-order hold, t = the joint-state stamp), valid until start + last
time_from_start + `timeout`; start is its header stamp, or its receipt time when the stamp is zero
(as a joint_trajectory_controller reads it). The newest accepted setpoint replaces the previous
one. Without a valid setpoint (none yet, stale, or a multi-point one that has not started) the
controller holds the measured position latched at the moment it entered that mode, at zero velocity
and acceleration. If, while holding, the arm is found more than `recapture` [rad] from the held
position on some joint (it was moved by something else: a plant that connected late, a collision),
the hold is re-latched at the measurement instead of pulling the arm back at full torque. Times are
in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from raptor_description.joint_order import joint_vector

HOLD = 'hold'
SETPOINT = 'setpoint'
TRAJECTORY = 'trajectory'


@dataclass(frozen=True)
class Point:
    """One point as received: positions, optional velocities/accelerations, time_from_start [s]."""

    positions: Sequence[float]
    velocities: Sequence[float]
    accelerations: Sequence[float]
    time_from_start: float


@dataclass(frozen=True)
class _Setpoint:
    times: np.ndarray  # [P] s: start + time_from_start (one-point: unused)
    q: np.ndarray  # [P, 6]
    qd: np.ndarray
    qdd: np.ndarray
    valid_until: float  # s, on the node clock (one point) or on the state clock (several)


class SetpointTracker:
    """Validates setpoints against the joint order and limits and yields the desired state."""

    def __init__(
        self,
        joint_names: Sequence[str],
        lower: np.ndarray,
        upper: np.ndarray,
        velocity_limit: np.ndarray,
        acceleration_limit: float,
        timeout: float,
        recapture: float = 0.05,
    ) -> None:
        """Set the limits: a point beyond any of them is refused.

        Position limits [rad], velocity limits [rad/s] per joint and one acceleration bound
        [rad/s^2].
        """
        self.joint_names = tuple(joint_names)
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.velocity_limit = np.asarray(velocity_limit, float)
        self.acceleration_limit = float(acceleration_limit)
        self.timeout = float(timeout)
        self.recapture = float(recapture)
        self.recaptures = 0
        self.mode = HOLD
        self._sp: _Setpoint | None = None
        self._hold: np.ndarray | None = None

    def accept(
        self, names: Sequence[str], points: Sequence[Point], stamp: float, receipt: float
    ) -> str | None:
        """Take a setpoint (stamp and receipt time in s).

        Returns the reason it was rejected, or None.
        """
        if not points:
            return 'no points'
        rows = []
        for i, p in enumerate(points):
            try:
                row = [
                    joint_vector(self.joint_names, names, values, f'points[{i}].{field}')
                    if len(values) or field == 'positions'
                    else np.zeros(len(self.joint_names))
                    for field, values in (
                        ('positions', p.positions),
                        ('velocities', p.velocities),
                        ('accelerations', p.accelerations),
                    )
                ]
            except ValueError as exc:
                return str(exc)
            if np.any(row[0] < self.lower) or np.any(row[0] > self.upper):
                return f'points[{i}].positions: outside the joint limits'
            if np.any(np.abs(row[1]) > self.velocity_limit):
                return (
                    f'points[{i}].velocities: beyond the joint velocity limits '
                    f'{self.velocity_limit.tolist()} rad/s'
                )
            if np.any(np.abs(row[2]) > self.acceleration_limit):
                return f'points[{i}].accelerations: beyond {self.acceleration_limit:g} rad/s^2'
            rows.append(row)
        tfs = np.array([p.time_from_start for p in points], dtype=float)
        if not np.all(np.isfinite(tfs)) or np.any(np.diff(tfs) <= 0.0):
            return 'time_from_start must be finite and strictly increasing'
        q, qd, qdd = (np.array([r[j] for r in rows]) for j in range(3))
        start = stamp if stamp > 0.0 else receipt
        end = receipt if len(points) == 1 else start + tfs[-1]
        self._sp = _Setpoint(
            times=start + tfs, q=q, qd=qd, qdd=qdd, valid_until=end + self.timeout
        )
        return None

    def desired(
        self, t: float, now: float, q_measured: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_des, qd_des, qdd_des) at state time t and node-clock time now; updates `mode`."""
        sp = self._sp
        index = None
        if sp is not None and len(sp.times) == 1:
            if now <= sp.valid_until:
                index, self.mode = 0, SETPOINT
        elif sp is not None and t <= sp.valid_until:
            started = np.nonzero(sp.times <= t)[0]
            if started.size:
                index, self.mode = int(started[-1]), TRAJECTORY
        if index is not None:
            return sp.q[index].copy(), sp.qd[index].copy(), sp.qdd[index].copy()
        if self.mode != HOLD or self._hold is None:
            self._hold = np.array(q_measured, dtype=float)
            self.mode = HOLD
        elif np.max(np.abs(q_measured - self._hold)) > self.recapture:
            self._hold = np.array(q_measured, dtype=float)
            self.recaptures += 1
        return self._hold.copy(), np.zeros(6), np.zeros(6)
