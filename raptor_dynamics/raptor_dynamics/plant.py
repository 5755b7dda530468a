"""`FixedStepPlant`: the arm integrated at a fixed step, stable at 1 kHz and beyond.

Scheme: IMEX BDF2 (SBDF2), one Pinocchio ABA per step. The stiff viscous
friction (time constant ~1e-4 s at the wrist, thesis 8.3) and q' = v are
implicit (BDF2, L-stable); Coriolis, gravity, buoyancy and drag are evaluated at
the extrapolated state q* = 2 q_n - q_{n-1}, v* = 2 v_n - v_{n-1}; the torque
is held over the step (zero-order hold). With c = 2h/3 and r = (4 v_n - v_{n-1})/3:

    (D(q*) + c B) x = tau - B r - C(q*, v*) v* - G(q*)   (ABA with armature c B)
    v+ = r + c x,   q+ = (4 q_n - q_{n-1})/3 + c v+

i.e. (3 v+ - 4 v_n + v_{n-1}) / (2h) = D^-1 (tau - C v - G - B v+). The first
step after a reset or an end-stop hit has no history and is the first-order
member of the family: (D + h B) v+ = D v + h (tau - C v - G), q+ = q + h v+.
Why not that semi-implicit Euler throughout: it is first order, 1.2e-3 rad off
the Radau free fall at 1 kHz and its energy drifts by ~1 % of the kinetic
energy over 10 s without friction (D depends on q, so explicit-velocity
symplectic Euler is not symplectic here); SBDF2 is 1.4e-5 rad and ~2e-5.

Coulomb friction f(v) = Fc tanh(v / COULOMB_VELOCITY) (an identified overlay) is
linearly implicit: linearised at v_n, f(v+) ~ f(v_n) + s (v+ - v_n) with
s = f'(v_n), so B + s takes B's place in the armature of that step and
f(v_n) - s v_n goes to the right-hand side; without it the steep tanh at rest
would be unstable at 1 ms. Models without Coulomb friction take the path above unchanged.

End stops (`end_stops=True`): a perfectly inelastic stop at each joint limit.
When q+ leaves [lower, upper] it is clamped to the limit and the velocity
component pointing further out is zeroed (the history restarts); a velocity
back into the range is kept, so the arm leaves a stop as soon as it is pulled away.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import pinocchio as pin

from raptor_description.config import N_JOINTS as N
from raptor_description.joint_order import as_vector
from raptor_dynamics.model import COULOMB_VELOCITY, RaptorModel

_NONE = bytes(N)  # np.zeros(N, bool).tobytes()


class FixedStepPlant:
    """The arm's state (t, q, qd) advanced by fixed steps `dt` [s] under a held torque."""

    def __init__(
        self,
        model: RaptorModel,
        dt: float = 1e-3,
        end_stops: bool = True,
        actuator_gain: float | np.ndarray = 1.0,
        disturbance: Callable[[float], np.ndarray] | None = None,
    ) -> None:
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt: must be a finite positive step [s], got {dt}')
        gain = (
            np.broadcast_to(np.asarray(actuator_gain, dtype=float), (N,)).copy()
            if np.ndim(actuator_gain) == 0
            else as_vector('actuator_gain', actuator_gain)
        )
        if not np.all(np.isfinite(gain)):
            raise ValueError('actuator_gain: contains NaN or Inf')
        self.model = model
        self.dt = float(dt)
        self.end_stops = bool(end_stops)
        self.actuator_gain = gain
        self.disturbance = disturbance
        self._bdf = model.model.copy()
        self._bdf.armature = self._bdf.armature + (2.0 * self.dt / 3.0) * model.viscous_friction
        self._bdf_data = self._bdf.createData()
        self._euler = model.model.copy()
        self._euler.armature = self._euler.armature + self.dt * model.viscous_friction
        self._euler_data = self._euler.createData()
        self._b = model.viscous_friction.copy()
        self._fc = model.coulomb_friction.copy() if model.coulomb_friction.any() else None
        self._bdf_armature = model.model.armature.copy()  # the rigid arm's own (zero here)
        self._euler_armature = model.model.armature.copy()
        self._c = 2.0 * self.dt / 3.0
        self._lo, self._hi = model.lower, model.upper
        self._water = model.hydro is not None
        self._t = 0.0
        self._steps = 0
        self._t0 = 0.0
        self._x = np.concatenate([model.q_init, np.zeros(N)])  # state [q, qd]
        self._xp: np.ndarray | None = None  # previous state, None = no history
        self._applied = np.zeros(N)

    def reset(self, q, qd=None, t: float = 0.0) -> None:
        """Set the state: q [rad], qd [rad/s] (default zero), time t [s]."""
        q = as_vector('q', q)
        qd = np.zeros(N) if qd is None else as_vector('qd', qd)
        if not np.isfinite(t):
            raise ValueError(f't: must be finite, got {t}')
        self._x = np.concatenate([q, qd])
        self._xp = None
        self._t0, self._steps, self._t = float(t), 0, float(t)
        self._applied = np.zeros(N)

    @property
    def t(self) -> float:
        """Plant time [s] (t0 + steps * dt, no accumulated rounding)."""
        return self._t

    @property
    def q(self) -> np.ndarray:
        """Joint positions [rad] (a copy)."""
        return self._x[:N].copy()

    @property
    def qd(self) -> np.ndarray:
        """Joint velocities [rad/s] (a copy)."""
        return self._x[N:].copy()

    @property
    def applied_effort(self) -> np.ndarray:
        """Torque applied in the last step: actuator_gain * tau_cmd + disturbance(t) [N m]."""
        return self._applied.copy()

    def set_actuator_damping(self, damping) -> None:
        """Add viscous damping [N m s/rad] per joint to the friction from the next step on.

        Treated implicitly like it (an actuator's own speed-dependent loss, e.g. a valve's
        flow-pressure slope).
        """
        self._b = self.model.viscous_friction + as_vector('damping', damping)
        self._bdf.armature = self._bdf_armature + self._c * self._b
        self._euler.armature = self._euler_armature + self.dt * self._b

    def step(self, tau_cmd) -> None:
        """Advance one dt with tau_cmd [N m] held; the disturbance is sampled at the step start."""
        self._step(self.actuator_gain * as_vector('tau_cmd', tau_cmd))

    def _step(self, tau: np.ndarray) -> None:
        """One step under the actuator torque `tau` (gain applied) plus the disturbance."""
        if self.disturbance is not None:
            tau = tau + self.disturbance(self._t)
        self._applied = tau
        x, xp = self._x, self._xp
        if self._fc is not None:
            return self._step_coulomb(tau, x, xp)
        if xp is None:  # first-order start: (D + h B) v+ = D v + h (tau - C v - G)
            h, q, v = self.dt, x[:N], x[N:]
            rhs = tau - self._b * v
            if self._water:
                rhs += self.model.water_torque(q, v)
            v_new = v + h * pin.aba(self._euler, self._euler_data, q, v, rhs)
            x_new = np.concatenate([q + h * v_new, v_new])
        else:  # SBDF2
            c, d = self._c, x - xp
            xs = x + d  # extrapolated state 2 x_n - x_{n-1}
            x_new = x + d * (1.0 / 3.0)  # (4 x_n - x_{n-1}) / 3: [q part, r]
            rhs = tau - self._b * x_new[N:]
            if self._water:
                rhs += self.model.water_torque(xs[:N], xs[N:])
            x_new[N:] += c * pin.aba(self._bdf, self._bdf_data, xs[:N], xs[N:], rhs)
            x_new[:N] += c * x_new[N:]
        self._finish(x, x_new)

    def _finish(self, x: np.ndarray, x_new: np.ndarray) -> None:
        self._xp = x
        self._x = self._stop(x_new) if self.end_stops else x_new
        self._steps += 1
        self._t = self._t0 + self._steps * self.dt

    def _step_coulomb(self, tau: np.ndarray, x: np.ndarray, xp: np.ndarray | None) -> None:
        """Take the step with Coulomb friction linearised at v_n (module doc), same scheme else."""
        v_n = x[N:]
        th = np.tanh(v_n / COULOMB_VELOCITY)
        f0 = self._fc * th
        s = self._fc * (1.0 - th * th) / COULOMB_VELOCITY
        if xp is None:  # (D + h (B + s)) a = tau - C v - G - B v - f0
            h, q = self.dt, x[:N]
            self._euler.armature = self._euler_armature + h * (self._b + s)
            rhs = tau - self._b * v_n - f0
            if self._water:
                rhs += self.model.water_torque(q, v_n)
            v_new = v_n + h * pin.aba(self._euler, self._euler_data, q, v_n, rhs)
            x_new = np.concatenate([q + h * v_new, v_new])
        else:  # (D + c (B + s)) x = tau - C v* - G - (B + s) r - f0 + s v_n
            c, d = self._c, x - xp
            xs = x + d
            x_new = x + d * (1.0 / 3.0)
            bs = self._b + s
            self._bdf.armature = self._bdf_armature + c * bs
            rhs = tau - bs * x_new[N:] - f0 + s * v_n
            if self._water:
                rhs += self.model.water_torque(xs[:N], xs[N:])
            x_new[N:] += c * pin.aba(self._bdf, self._bdf_data, xs[:N], xs[N:], rhs)
            x_new[:N] += c * x_new[N:]
        self._finish(x, x_new)

    def advance(self, tau_cmd, duration: float) -> int:
        """round(duration / dt) steps with tau_cmd held; returns the number of steps."""
        if not (np.isfinite(duration) and duration >= 0.0):
            raise ValueError(f'duration: must be finite and >= 0, got {duration}')
        tau = self.actuator_gain * as_vector('tau_cmd', tau_cmd)
        n = int(round(duration / self.dt))
        for _ in range(n):
            self._step(tau)
        return n

    def _stop(self, x: np.ndarray) -> np.ndarray:
        """Inelastic end stops: clamp q to the limits, zero the velocity pointing outwards."""
        q = x[:N]
        below, above = np.less(q, self._lo), np.greater(q, self._hi)
        if below.tobytes() == above.tobytes() == _NONE:  # inside the range (fast path)
            return x
        v = x[N:]
        x = np.concatenate(
            [
                np.clip(q, self._lo, self._hi),
                np.where((below & (v < 0.0)) | (above & (v > 0.0)), 0.0, v),
            ]
        )
        self._xp = None
        return x
