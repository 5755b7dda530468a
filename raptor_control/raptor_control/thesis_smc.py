"""The thesis' sliding-mode tracking law, exactly (5.8)-(5.48), defaults (7.5)-(7.14) (pure core).

    e1 = q - q_des                                   (5.11)
    alpha = -A e1 + qd_des                           (5.13)
    z = qd - alpha                                   (5.8)
    alpha_dot = -A (qd - qd_des) + qdd_des           (5.15, with e1_dot = qd - qd_des)
    phi = -F(qd) - G(q) - D(q) alpha_dot             (5.18)
    psi_i = (1 + eps1_i) tanh(z_i / eps2_i)          (5.29)
    sigma = sqrt(n) / (k0 h0) (P + ||phi - C(q, qd) alpha|| + rho)   (5.48)
    tau0 = -L z - sigma H psi(z)                     (5.32)

C is the Christoffel Coriolis matrix at the measured state, as in Dz' = phi +
K tau0 + delta - C x2 (5.19) with x2 = qd = z + alpha. The applied torque
K tau0 + delta (5.3) is the plant's business. Made for continuous time: its
loop gain (sigma ~ 1.4e3 for every joint) is far above what a sampled loop
of 1-5 kHz supports on the wrist (inertia ~5e-3 kg m^2), see DiscreteSMC.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from raptor_control.law import as_diagonal, checked_inputs, ControlInfo, saturate
from raptor_dynamics.model import RaptorModel


def _six(value: float) -> np.ndarray:
    return np.full(6, value)


@dataclass(frozen=True)
class ThesisGains:
    """Parameters of (7.5)-(7.13): diagonals A, H, L [-], bounds h0, l0, k0, P, rho, eps1, eps2."""

    A: np.ndarray = field(default_factory=lambda: _six(10.0))
    H: np.ndarray = field(default_factory=lambda: _six(2.0))
    L: np.ndarray = field(default_factory=lambda: _six(2.0))
    h0: float = 1.5
    l0: float = 1.5
    k0: float = 0.5
    P: float = 10.0
    rho: float = 1.0
    eps1: np.ndarray = field(default_factory=lambda: _six(0.1))
    eps2: np.ndarray = field(default_factory=lambda: _six(0.1))

    def __post_init__(self) -> None:
        for name in ('A', 'H', 'L', 'eps1', 'eps2'):
            object.__setattr__(self, name, as_diagonal(name, getattr(self, name)))
        for name in ('h0', 'l0', 'k0', 'P', 'rho'):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f'{name}: must be finite and > 0, got {value}')
        if np.any(self.H < self.h0):
            raise ValueError(
                f'H: every h_i must be >= h0 = {self.h0} (5.31), got {self.H.tolist()}'
            )
        if np.any(self.L < self.l0):
            raise ValueError(
                f'L: every l_i must be >= l0 = {self.l0} (5.30), got {self.L.tolist()}'
            )


class ThesisSMC:
    """tau0 = -L z - sigma H psi(z) with the controller's own (possibly wrong) model."""

    def __init__(
        self, model: RaptorModel, gains: ThesisGains | None = None, effort_limit=None
    ) -> None:
        """effort_limit [N m]: None = the thesis law unlimited; else tau0 is clipped to +-limit."""
        self.model = model
        self.gains = gains or ThesisGains()
        self.effort_limit = (
            None if effort_limit is None else as_diagonal('effort_limit', effort_limit)
        )
        self.last: ControlInfo | None = None

    def reset(self) -> None:
        """Nothing to forget: the law is static (for the same interface as DiscreteSMC)."""

    def revise(self, q, qd, q_des, qd_des, qdd_des, period: float | None = None) -> np.ndarray:
        """Revise the last update with a new desired trajectory.

        The law is static, so this is an update [N m].
        """
        return self.update(q, qd, q_des, qd_des, qdd_des)

    def update(self, q, qd, q_des, qd_des, qdd_des, period: float | None = None) -> np.ndarray:
        """Torque tau0 [N m] for the measured (q [rad], qd [rad/s]) and the desired trajectory.

        `period` is not used (a continuous-time law, the same interface as DiscreteSMC).
        """
        q, qd, q_des, qd_des, qdd_des = checked_inputs(q, qd, q_des, qd_des, qdd_des)
        g, m = self.gains, self.model
        e1 = q - q_des
        alpha = -g.A * e1 + qd_des
        z = qd - alpha
        alpha_dot = -g.A * (qd - qd_des) + qdd_des
        phi = -m.friction(qd) - m.gravity(q) - m.mass_matrix(q) @ alpha_dot
        psi = (1.0 + g.eps1) * np.tanh(z / g.eps2)
        sigma = (
            np.sqrt(q.size)
            / (g.k0 * g.h0)
            * (g.P + np.linalg.norm(phi - m.coriolis_matrix(q, qd) @ alpha) + g.rho)
        )
        tau0 = -g.L * z - sigma * g.H * psi
        tau, saturated = (
            (tau0, np.zeros(q.size, bool))
            if self.effort_limit is None
            else saturate(tau0, self.effort_limit)
        )
        self.last = ControlInfo(e=e1, z=z, tau_unsat=tau0, saturated=saturated, sigma=float(sigma))
        return tau
