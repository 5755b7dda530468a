"""Which desired trajectory the controller tracks at time t: setpoint rules (pure core).

Rules: a setpoint is read by the one acceptor, `raptor_description.joint_trajectory`, with the
controller's rules (`controller_rules`): the arm's joints picked by name (others, e.g. the jaw,
ignored), a moving end allowed (the one-point stream trajectory_controller sends is a rate
stream), every point within the joint position, velocity and acceleration limits; what it refuses
is refused whole. A one-point setpoint is the desired state (missing velocities/accelerations
are zero) from its receipt on, whatever its stamp and time_from_start, valid until its receipt
time (node clock) + `timeout`. A multi-point setpoint gives desired(t) = its last point with
start + time_from_start <= t (zero-order hold, t = the joint-state stamp), valid until start + last
time_from_start + `timeout`; start is its header stamp, or its receipt time when the stamp is zero
(as a joint_trajectory_controller reads it). The newest accepted setpoint replaces the previous
one. Without a valid setpoint (none yet, stale, or a multi-point one that has not started) the
controller holds the measured position latched at the moment it entered that mode, at zero velocity
and acceleration. If, while holding, the arm is found more than `recapture` [rad] from the held
position on some joint (it was moved by something else: a plant that connected late, a collision),
the hold is re-latched at the measurement instead of pulling the arm back at full torque.
After a gap in the loop (`rejoin`: the controller or the plant stalled, the plant braked the arm
meanwhile) the desired position does not jump to the setpoint: it starts at the measured position
and moves toward the setpoint's at no more than the setpoint's own speed plus `rejoin_speed`
[rad/s] per joint (within the velocity limits), until it is there (or the setpoint ends). Times
are in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from raptor_description.joint_trajectory import check_trajectory, Limits, Rejected, Rules

HOLD = 'hold'
SETPOINT = 'setpoint'
TRAJECTORY = 'trajectory'


@dataclass(frozen=True)
class Point:
    """One point as received: positions, optional velocities/accelerations, time_from_start [s].

    A JointTrajectoryPoint does as well (its time_from_start a Duration).
    """

    positions: Sequence[float]
    velocities: Sequence[float]
    accelerations: Sequence[float]
    time_from_start: float
    effort: Sequence[float] = ()


def controller_rules(
    joint_names: Sequence[str],
    lower: np.ndarray,
    upper: np.ndarray,
    velocity_limit: np.ndarray,
    acceleration_limit: float,
) -> Rules:
    """Return the controller's acceptor rules (module docstring); limits in rad, rad/s, rad/s^2."""
    limits = Limits(
        np.asarray(lower, float),
        np.asarray(upper, float),
        np.asarray(velocity_limit, float),
        float(acceleration_limit),
    )
    return Rules(tuple(joint_names), limits, unknown_joints='ignore', allow_moving_end=True)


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
        rejoin_speed: float = 0.02,
    ) -> None:
        """Set the limits: a point beyond any of them is refused.

        Position limits [rad], velocity limits [rad/s] per joint and one acceleration bound
        [rad/s^2]; rejoin_speed [rad/s] after a gap (`rejoin`).
        """
        self.joint_names = tuple(joint_names)
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.velocity_limit = np.asarray(velocity_limit, float)
        self.acceleration_limit = float(acceleration_limit)
        self.timeout = float(timeout)
        self.recapture = float(recapture)
        self.rejoin_speed = float(rejoin_speed)
        self.recaptures = 0
        self.rejoins = 0
        #: (state time [s], desired q [rad], the setpoint's q then [rad] or None)
        self._rejoin: tuple[float, np.ndarray, np.ndarray | None] | None = None
        self.mode = HOLD
        self._sp: _Setpoint | None = None
        self._hold: np.ndarray | None = None
        self._rules_cache: Rules | None = None

    def _rules(self) -> Rules:
        """Return the rules with the current limits (the acceleration bound is a parameter)."""
        if self._rules_cache is None or self._rules_cache.limits.acceleration != (
            self.acceleration_limit
        ):
            self._rules_cache = controller_rules(
                self.joint_names,
                self.lower,
                self.upper,
                self.velocity_limit,
                self.acceleration_limit,
            )
        return self._rules_cache

    def accept(
        self, names: Sequence[str], points: Sequence[Point], stamp: float, receipt: float
    ) -> str | None:
        """Take a setpoint (stamp and receipt time in s).

        Returns the reason it was rejected, or None.
        """
        try:
            accepted = check_trajectory(self._rules(), names, points)
        except Rejected as exc:
            return exc.reason
        n = len(self.joint_names)
        q = accepted.q
        qd = accepted.qd if accepted.qd is not None else np.zeros((len(q), n))
        qdd = accepted.qdd if accepted.qdd is not None else np.zeros((len(q), n))
        tfs = accepted.times
        start = stamp if stamp > 0.0 else receipt
        end = receipt if len(points) == 1 else start + tfs[-1]
        self._sp = _Setpoint(
            times=start + tfs, q=q, qd=qd, qdd=qdd, valid_until=end + self.timeout
        )
        return None

    def rejoin(self, t: float, q_measured: np.ndarray) -> None:
        """After a gap in the loop: from state time t on, ramp from q_measured to the setpoint."""
        self._rejoin = (t, np.array(q_measured, dtype=float), None)
        self.rejoins += 1

    @property
    def rejoining(self) -> bool:
        """Whether the desired position is still ramping toward the setpoint after a gap."""
        return self._rejoin is not None

    def _ramp(
        self, t: float, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the rejoin ramp's desired state at t toward the setpoint's (q, qd, qdd).

        Per state the ramp moves as far as the setpoint did since the last one (or its velocity
        says, whichever is more: a stream without velocities moves too) plus rejoin_speed * dt,
        never faster than the velocity limits.
        """
        t0, q0, q_sp0 = self._rejoin
        dt = max(t - t0, 0.0)
        moved = np.abs(qd) * dt
        if q_sp0 is not None:
            moved = np.maximum(moved, np.abs(q - q_sp0))
        limit = np.minimum(moved + self.rejoin_speed * dt, self.velocity_limit * dt)
        if np.all(np.abs(q - q0) <= limit):
            self._rejoin = None  # there: the setpoint from now on
            return q, qd, qdd
        step = np.clip(q - q0, -limit, limit)
        self._rejoin = (t, q0 + step, q.copy())
        return q0 + step, step / dt if dt > 0.0 else np.zeros_like(q), np.zeros_like(q)

    def drop(self) -> None:
        """Forget the setpoint: hold the measured position from the next `desired` on."""
        self._sp = None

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
            q, qd, qdd = sp.q[index].copy(), sp.qd[index].copy(), sp.qdd[index].copy()
            return self._ramp(t, q, qd, qdd) if self._rejoin is not None else (q, qd, qdd)
        self._rejoin = None
        if self.mode != HOLD or self._hold is None:
            self._hold = np.array(q_measured, dtype=float)
            self.mode = HOLD
        elif np.max(np.abs(q_measured - self._hold)) > self.recapture:
            self._hold = np.array(q_measured, dtype=float)
            self.recaptures += 1
        return self._hold.copy(), np.zeros(6), np.zeros(6)
