"""The controller's loop, one call per joint state or accepted setpoint (pure core, no rclpy).

Per joint state (`on_state`: stamp [ns], q [rad], qd [rad/s] or None):
- a stamp already answered is a duplicate (counted, no command); an older one than the newest is
  out of order (counted, dropped), unless RESYNC_STATES come in a row: then the newest stamp was
  the odd one (one stamp from the future) or the clock stepped back (a driver that stamps with
  the wall clock), and the loop follows the new time line from this state on (counted as a
  resync, the observer re-seeded) instead of waiting for the old one forever;
- without velocities the observer estimates them; it is re-seeded at rest on the first sample,
  after a gap of more than GAP_PERIODS periods and after a fault;
- the law is told the actual stamp interval (the discrete law scales its reaching gains to it);
- the desired state is the SetpointTracker's at the stamp time; after a stamp gap of more than
  GAP_PERIODS periods (the loop stalled, the plant's watchdog braked the arm) it rejoins the
  setpoint from the measured position at a bounded speed (`SetpointTracker.rejoin`) instead of
  jumping to wherever the setpoint went meanwhile.
Per accepted setpoint (`on_setpoint`): when its desired acceleration differs from the one the
last command used by more than `revise_acceleration` [rad/s^2] on some joint (a new motion starts
or stops), the last command is recomputed at once for the same joint state, the law restarted
from its state before that command: the change reaches the arm without waiting for the next
sample. Small changes, the steady stream of a moving setpoint, wait for the next sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from raptor_control.observers import VelocityObserver
from raptor_control.setpoint import SetpointTracker

#: A stamp gap above this many control periods re-seeds the observer.
GAP_PERIODS = 5
#: This many joint states in a row older than the newest one: follow their time line.
RESYNC_STATES = 3


@dataclass
class _Sample:
    """The joint state the last command answered, and the desired acceleration it used.

    Stamp [s], q [rad], qd [rad/s], interval [s] or None; the desired acceleration [rad/s^2].
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    dt: float | None
    qdd_des: np.ndarray


class ControllerCore:
    """Stamps, observer, law and setpoints of one controller; `law`, `observer` may be replaced."""

    def __init__(
        self,
        law,
        observer: VelocityObserver,
        setpoints: SetpointTracker,
        period: float,
        revise_acceleration: float = 0.0,
    ) -> None:
        """Set the nominal sample period [s] and revise_acceleration [rad/s^2] (0: never)."""
        self.law = law
        self.observer = observer
        self.setpoints = setpoints
        self.period = float(period)
        self.revise_acceleration = float(revise_acceleration)
        self.counts = {'duplicate_states': 0, 'out_of_order_states': 0, 'stamp_resyncs': 0}
        self.behind = 0  # out-of-order states in a row, since the last one used
        self.resync: tuple[int, int] | None = None  # (newest stamp, the stamp followed) [ns]
        self._last_ns: int | None = None
        self._answered_ns: int | None = None
        self._observer_fed = False
        self._sample: _Sample | None = None

    def reset_observer(self) -> None:
        """Re-seed the observer at the next sample (a new observer, or a fault)."""
        self._observer_fed = False

    def answered(self, stamp_ns: int) -> None:
        """Mark that the command for this stamp reached a subscriber.

        A repeat of the stamp is now a duplicate.
        """
        self._answered_ns = stamp_ns

    def on_state(
        self, stamp_ns: int, q: np.ndarray, qd: np.ndarray | None, now: float
    ) -> np.ndarray | None:
        """Return the torque [N m] for this joint state (node-clock time now [s]).

        None for a duplicate or an old one.
        """
        if stamp_ns == self._answered_ns:
            self.counts['duplicate_states'] += 1
            return None
        if self._last_ns is not None and stamp_ns < self._last_ns:
            self.counts['out_of_order_states'] += 1
            self.behind += 1
            if self.behind < RESYNC_STATES:
                return None
            self.counts['stamp_resyncs'] += 1
            self.resync = (self._last_ns, stamp_ns)
            self._last_ns = self._answered_ns = None
            self._observer_fed = False
        self.behind = 0
        dt = None if self._last_ns is None else (stamp_ns - self._last_ns) * 1e-9
        in_step = dt is not None and 0.0 < dt <= GAP_PERIODS * self.period
        if qd is not None:
            self._observer_fed = False
        elif self._observer_fed and in_step:
            qd = self.observer.update(q, dt)
        else:
            self.observer.reset(q)
            qd, self._observer_fed = self.observer.v, True
        self._last_ns = stamp_ns
        t = stamp_ns * 1e-9
        if dt is not None and dt > GAP_PERIODS * self.period:
            self.setpoints.rejoin(t, q)
        q_des, qd_des, qdd_des = self.setpoints.desired(t, now, q)
        period = dt if in_step else None
        tau = self.law.update(q, qd, q_des, qd_des, qdd_des, period=period)
        self._sample = _Sample(t, q, qd, period, qdd_des)
        return tau

    def on_setpoint(self, now: float) -> np.ndarray | None:
        """Return the revised torque [N m] for the last joint state, or None.

        Called after a setpoint was accepted.
        """
        s = self._sample
        if s is None or not self.revise_acceleration > 0.0:
            return None
        q_des, qd_des, qdd_des = self.setpoints.desired(s.t, now, s.q)
        if not np.max(np.abs(qdd_des - s.qdd_des)) > self.revise_acceleration:
            return None
        tau = self.law.revise(s.q, s.qd, q_des, qd_des, qdd_des, period=s.dt)
        s.qdd_des = qdd_des
        return tau
