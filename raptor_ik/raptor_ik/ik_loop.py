"""The dls_ik loop around `RateIK`: staleness, catch-up, automatic resync, revised setpoints.

A pure core. `tick(now, q_measured)` once per period (times in s on the node clock):
- the twist is fresh for `twist_timeout` after its receipt; a stale one steps with no twist
  (ramp down, hold);
- a late tick (stalled process) catches up in sub-steps of at most one period, so the commanded
  motion is not lost and the closed-loop gain never sees gain * dt > 1; beyond MAX_CATCH_UP the
  stall is dropped (counted in ms);
- the commanded joints ahead of the measured ones by more than `follow_error` on a joint (the
  arm does not follow: a stalled controller, a braked or disarmed arm) hold the tick: nothing is
  integrated (the rates ramp down) until the arm is back within the bound, so the setpoint never
  runs further ahead of the arm than that and the motion commanded meanwhile is dropped, not
  caught up later (counted in `follow_hold_cycles`; 0: never); an arm that stays behind for
  FOLLOW_RESYNC_AFTER (held against an obstacle, a controller stalled for good) resynchronises the
  IK to the measurement, so the setpoint comes back to the arm and the stick works again from
  there (counted in `resyncs_lagging`);
- the commanded joints deviating from the measured ones by more than `resync_threshold` on a
  joint resynchronise the IK to the measurement (0: never).

`tick(..., hold=True)` (the measured state is stale: `measured_state`) steps with neither twist
nor jog and without the automatic resync. `shape`, when set, turns the twist of every step
(twist or None, frame, dt) into the one stepped (tool stabilisation: `stabiliser`).

`set_jog(rates, now)` takes joint rates (joint jog): while fresh (`twist_timeout`) and newer
than the twist, ticks step them (`RateIK.step_joints`) instead of the twist. `drop_twist()`
forgets both, `skip(now)` marks a tick another node commands (pose_mover). `set_twist(...)`
returns whether the twist changes the command by more than `revise_twist` on a component (m/s,
rad/s; 0: never): then `revise(now)` recomputes the current period's step with it at once,
from the state before that step, instead of waiting for the next tick.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from raptor_ik.rate_ik import BASE_FRAME, IKStep, RateIK

#: Longest tick interval integrated after a stall [s]; the rest of a longer stall is dropped.
MAX_CATCH_UP = 0.1
#: How long the arm may stay more than follow_error behind before the IK resyncs to it [s].
FOLLOW_RESYNC_AFTER = 0.5


class IKLoop:
    """One dls_ik loop: its RateIK, the latest twist and the timing of its ticks."""

    def __init__(
        self,
        ik: RateIK | None,
        rate: float,
        twist_timeout: float,
        resync_threshold: float,
        revise_twist: float = 0.0,
        follow_error: float = 0.0,
    ) -> None:
        """Set rate [Hz], twist_timeout [s], resync_threshold [rad], revise_twist [m/s or rad/s].

        follow_error [rad]: the bound of the setpoint's lead over the measured joints (0: none).

        `ik` may be set later (the first joint state): until then ticks give no step.
        """
        self.ik = ik
        self.rate = float(rate)
        self.twist_timeout = float(twist_timeout)
        self.resync_threshold = float(resync_threshold)
        self.revise_twist = float(revise_twist)
        self.follow_error = float(follow_error)
        self.counts = {
            'follow_hold_cycles': 0,
            'resyncs_lagging': 0,
            'catch_up_steps': 0,
            'dropped_time_ms': 0,
            'resyncs_automatic': 0,
            'revised_setpoints': 0,
        }
        self._twist: np.ndarray | None = None
        self._frame = BASE_FRAME
        self._twist_time = -math.inf
        self._last_tick: float | None = None
        self._last_dt = 0.0
        self._used: np.ndarray | None = None  # the twist of the last step (None: stale)
        self._used_frame = BASE_FRAME
        self._jog: np.ndarray | None = None
        self._jog_time = -math.inf
        self.shape: Callable[[np.ndarray | None, str, float], tuple[np.ndarray | None, str]] | None
        self.shape = None
        self._held = False
        self.lagging = False  # the last tick held: the arm was more than follow_error behind
        self._lagging_since: float | None = None  # [s] node clock

    def set_twist(self, twist: np.ndarray, frame: str, now: float) -> bool:
        """Take a twist received at now [s].

        Return whether it changes the current step enough to revise it.
        """
        self._twist, self._frame, self._twist_time = twist, frame, now
        if (
            not self.revise_twist > 0.0
            or self.shape is not None  # stabilising: the next tick takes it
            or self._held  # the last tick held (stale measured state): nothing to revise
            or self.ik is None
            or self._last_tick is None
            or now - self._last_tick >= 1.0 / self.rate
        ):
            return False
        before = np.zeros(6) if self._used is None else self._used
        change = float(np.max(np.abs(twist - before)))
        if frame != self._used_frame and self._used is not None:
            change = max(change, float(np.max(np.abs(twist))), float(np.max(np.abs(before))))
        return change > self.revise_twist

    def set_jog(self, rates: np.ndarray, now: float) -> None:
        """Take joint rates [rad/s] received at now [s]."""
        self._jog, self._jog_time = rates, now

    def _fresh_jog(self, now: float) -> np.ndarray | None:
        if (
            self._jog is None
            or now - self._jog_time > self.twist_timeout
            or self._jog_time < self._twist_time
        ):
            return None
        return self._jog

    def drop_twist(self) -> None:
        """Forget the latest twist and joint rates.

        The next ticks step with none (ramp down, hold).
        """
        self._twist = self._jog = None

    def skip(self, now: float) -> None:
        """Skip a tick at now [s] that another node commands (no step, no catch-up later)."""
        self._twist, self._used, self._jog = None, None, None
        if self._last_tick is not None:
            self._last_tick = now

    def commanding(self, now: float) -> bool:
        """Whether a twist or joint rates fresh at now [s] command the arm."""
        return self._fresh_twist(now) is not None or self._fresh_jog(now) is not None

    def _fresh_twist(self, now: float) -> np.ndarray | None:
        return self._twist if now - self._twist_time <= self.twist_timeout else None

    def tick(self, now: float, q_measured: np.ndarray, hold: bool = False) -> IKStep | None:
        """Return the step of this period (hold: integrate no twist or jog).

        None before the IK exists or when no time has passed since the last tick.
        """
        if self.ik is None:
            return None
        period = 1.0 / self.rate
        dt = period if self._last_tick is None else now - self._last_tick
        if not dt > 0.0:
            return None
        self._last_tick = now
        if dt > MAX_CATCH_UP:
            self.counts['dropped_time_ms'] += int(round((dt - MAX_CATCH_UP) * 1e3))
            dt = MAX_CATCH_UP
        if (
            not hold
            and self.resync_threshold > 0.0
            and self.ik.deviation(q_measured) > self.resync_threshold
        ):
            self.ik.resync(q_measured)
            self.counts['resyncs_automatic'] += 1
        self.lagging = (
            not hold
            and self.follow_error > 0.0
            and self.ik.deviation(q_measured) > self.follow_error
        )
        if not self.lagging:
            self._lagging_since = None
        elif self._lagging_since is None:
            self._lagging_since = now
        elif now - self._lagging_since > FOLLOW_RESYNC_AFTER:
            self.ik.resync(q_measured)
            self.counts['resyncs_lagging'] += 1
            self.lagging, self._lagging_since = False, None
        if self.lagging:
            hold = True
            self.counts['follow_hold_cycles'] += 1
        self._held = hold
        twist, jog = self._fresh_twist(now), self._fresh_jog(now)
        if hold:
            twist = jog = None
        n = max(1, math.ceil(dt / period - 1e-9))
        for _ in range(n):
            step = (
                self.ik.step_joints(dt / n, jog)
                if jog is not None
                else self._step(dt / n, twist, hold)
            )
        if jog is not None:
            twist = None  # a twist arriving now revises from a step without one
        self.counts['catch_up_steps'] += n - 1
        self._last_dt = dt / n
        self._used, self._used_frame = twist, self._frame
        return step

    def _step(self, dt: float, twist: np.ndarray | None, hold: bool = False) -> IKStep:
        frame = self._frame
        if self.shape is not None and not hold:
            twist, frame = self.shape(twist, frame, dt)
        return self.ik.step(dt, twist, frame)

    def revise(self, now: float) -> tuple[IKStep, float]:
        """Redo the current period's step with the newest twist; return it and the time [s] left.

        The time left is until that period ends (when the revised setpoint is to be reached).
        """
        twist = self._fresh_twist(now)
        step = self.ik.revise(self._last_dt, twist, self._frame)
        self._used, self._used_frame = twist, self._frame
        self.counts['revised_setpoints'] += 1
        return step, max(1e-3, self._last_tick + 1.0 / self.rate - now)
