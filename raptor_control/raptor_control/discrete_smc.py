"""A sliding-mode tracking law designed for a sampled loop of period dt (pure core).

    e = q - q_des,  I = integral of e dt (frozen on saturated joints, clamped to +-integral_limit)
    alpha = qd_des - 2 lam e - lam^2 I               (surface: e'' + 2 lam e' + lam^2 e = 0 on z = 0)
    z = qd - alpha
    alpha_dot = qdd_des - 2 lam (qd - qd_des) - lam^2 e
    tau = Ds(q) (alpha_dot - lam_z z - k sat(z / phi)) + C(q, qd) alpha + F(qd) + G(q)

from the controller's own (possibly wrong) model, clipped to the effort limits.
Ds is the *sampled-data inertia*: D(q) with each diagonal term D_ii replaced by
B_i dt / (1 - exp(-B_i dt / D_ii)), the torque per unit velocity change over one
period of a joint with inertia D_ii and viscous friction B_i driven by a held
torque (exact zero-order-hold discretisation). For the wrist, D_ii ~ 5e-3 and
B_i dt ~ 0.1 at 500 Hz, so using D itself would make the wrist 20x slower than
designed. Inside the boundary layer every joint then has z_{k+1} ~ (1 - c) z_k.

Design rule (`design_gains`), against the period dt:
- reaching rate omega_z = lam_z + k / phi = c / dt with c = 0.3: one pole of
  z at 0.7 per period, a bandwidth about Nyquist (pi / dt) / 10;
- surface bandwidth lam = omega_z / 5 (the error loop five times slower than the
  reaching loop it rides on);
- half of omega_z linear (lam_z = omega_z / 2), half from the switching term,
  so the boundary layer is phi = k / (omega_z / 2) = 2 k dt / c: the switching
  term never changes by more than c / 2 of its range in one period, it stays
  continuous at dt instead of chattering.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from raptor_control.law import ControlInfo, as_diagonal, saturate
from raptor_dynamics.model import RaptorModel, as_vector

#: Reaching-loop pole per period, c = omega_z dt (design rule).
REACHING_PER_PERIOD = 0.3
#: omega_z / lam: separation between reaching loop and tracking-error loop.
SURFACE_SEPARATION = 5.0
#: Maximum omega_z dt accepted by `DiscreteGains.check` (z pole at 1 - 0.8 = 0.2, still monotone).
MAX_REACHING_PER_PERIOD = 0.8


@dataclass(frozen=True)
class DiscreteGains:
    """Gains per joint: lam, lam_z [1/s]; k [rad/s^2]; phi [rad/s]; integral_limit [rad s]."""

    lam: np.ndarray
    lam_z: np.ndarray
    k: np.ndarray
    phi: np.ndarray
    integral_limit: np.ndarray

    def __post_init__(self) -> None:
        for name in ('lam', 'lam_z', 'k', 'phi', 'integral_limit'):
            object.__setattr__(self, name, as_diagonal(name, getattr(self, name)))

    def check(self, dt: float) -> str | None:
        """Reason these gains are unsafe at period dt [s], or None."""
        omega = self.lam_z + self.k / self.phi
        if np.any(omega * dt > MAX_REACHING_PER_PERIOD):
            return (f'(lam_z + k/phi) dt = {np.max(omega * dt):.3f} exceeds {MAX_REACHING_PER_PERIOD}: '
                    f'the sampled loop would oscillate or diverge at dt = {dt} s')
        if np.any(self.lam > omega / 2.0):
            return 'lam must be at most half the reaching rate lam_z + k/phi'
        return None


def design_gains(dt: float, k: float = 5.0, integral_limit: float = 0.05,
                 per_period: float = REACHING_PER_PERIOD) -> DiscreteGains:
    """Gains by the design rule of this module for period dt [s] and switching amplitude k [rad/s^2]."""
    if not dt > 0.0:
        raise ValueError(f'dt: must be > 0 s, got {dt}')
    omega = per_period / dt
    return DiscreteGains(lam=omega / SURFACE_SEPARATION, lam_z=omega / 2.0, k=k,
                         phi=2.0 * k / omega, integral_limit=integral_limit)


def sampled_inertia(d: np.ndarray, friction: np.ndarray, dt: float) -> np.ndarray:
    """D with each D_ii replaced by B_i dt / (1 - exp(-B_i dt / D_ii)) [kg m^2] (ZOH, see module doc)."""
    dii = np.diag(d)
    x = friction * dt / dii
    ratio = np.ones_like(dii)
    pos = x > 0.0
    ratio[pos] = x[pos] / -np.expm1(-x[pos])
    ds = d.copy()
    ds[np.diag_indices_from(ds)] = dii * ratio
    return ds


class DiscreteSMC:
    """Model-based boundary-layer sliding-mode law for period dt [s]; holds the error integral."""

    def __init__(self, model: RaptorModel, dt: float, gains: DiscreteGains | None = None,
                 effort_limit=None) -> None:
        if not dt > 0.0:
            raise ValueError(f'dt: must be > 0 s, got {dt}')
        self.model = model
        self.dt = float(dt)
        self.gains = gains or design_gains(dt)
        reason = self.gains.check(self.dt)
        if reason:
            raise ValueError(f'gains: {reason}')
        self.effort_limit = as_diagonal('effort_limit', model.effort_limit if effort_limit is None
                                        else effort_limit)
        self.integral = np.zeros(6)
        self._saturated = np.zeros(6, bool)
        self.last: ControlInfo | None = None

    def reset(self) -> None:
        """Forget the error integral (after a jump of the setpoint or a gap in the measurements)."""
        self.integral = np.zeros(6)
        self._saturated = np.zeros(6, bool)

    def update(self, q, qd, q_des, qd_des, qdd_des) -> np.ndarray:
        """Torque [N m] to hold over the next period for measured (q, qd) and desired trajectory."""
        q, qd = as_vector('q', q), as_vector('qd', qd)
        q_des, qd_des, qdd_des = (as_vector('q_des', q_des), as_vector('qd_des', qd_des),
                                  as_vector('qdd_des', qdd_des))
        g, m = self.gains, self.model
        e = q - q_des
        free = ~self._saturated
        self.integral[free] = np.clip(self.integral[free] + e[free] * self.dt,
                                      -g.integral_limit[free], g.integral_limit[free])
        alpha = qd_des - 2.0 * g.lam * e - g.lam**2 * self.integral
        z = qd - alpha
        alpha_dot = qdd_des - 2.0 * g.lam * (qd - qd_des) - g.lam**2 * e
        ds = sampled_inertia(m.mass_matrix(q), m.viscous_friction, self.dt)
        accel = alpha_dot - g.lam_z * z - g.k * np.clip(z / g.phi, -1.0, 1.0)
        tau_unsat = ds @ accel + m.coriolis_matrix(q, qd) @ alpha + m.friction(qd) + m.gravity(q)
        tau, self._saturated = saturate(tau_unsat, self.effort_limit)
        self.last = ControlInfo(e=e, z=z, tau_unsat=tau_unsat, saturated=self._saturated.copy())
        return tau
