"""Joint velocity observers for position-only measurement (thesis 8.1), pure core.

Both take the sampled positions p_k [rad] and the sample interval dt [s] and
return a velocity estimate [rad/s]; both reset cleanly on a jump.

- `FilteredDifference`: v_k = kappa (p_k - p_{k-1}) / dt + (1 - kappa) v_{k-1} (8.1),
  H(z) = kappa (1 - z^-1) / (dt (1 - (1 - kappa) z^-1)).
- `DerivativeFilter`: xi = s / ((s / wc) + 1)^2 with wc = 10 rad/s (8.1), realised as
  the derivative of a critically damped second-order low-pass of p (state: the filtered
  position and its rate) and discretised with the bilinear (Tustin, trapezoidal) rule,
  so H(e^{jwT}) = xi(j wa) with wa = (2 / T) tan(w T / 2) exactly.

Jumps: a sample that moves a joint by more than `jump_threshold` [rad] from the
previous one (an encoder glitch, a wrap, a re-homing) is not differentiated: that
joint's filter is re-seeded at the new position and keeps its last velocity
estimate. `reset(p)` re-seeds every joint at rest. `frequency_response(w, dt)`
gives the theory the tests compare with: the velocity estimate of p = sin(w t)
is |H| sin(w t + arg H), against the true w cos(w t), so the phase lag is
pi/2 - arg H and the gain |H| / w.

`ObserverConfig` (which observer and its settings, smc_controller's parameters) and
`make_observer` build one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from raptor_description.joint_order import as_vector
from raptor_description.settings import check_settings, setting


class VelocityObserver:
    """Shared bookkeeping of both observers: first sample, jump detection, counters."""

    def __init__(self, jump_threshold: float) -> None:
        if not jump_threshold > 0.0:
            raise ValueError(f'jump_threshold: must be > 0 rad, got {jump_threshold}')
        self.jump_threshold = float(jump_threshold)
        self.jumps = 0
        self.v = np.zeros(6)
        self._p: np.ndarray | None = None

    def reset(self, p, v=None) -> None:
        """Re-seed at position p [rad] with velocity v [rad/s] (default zero)."""
        p = as_vector('p', p)
        self.v = np.zeros(6) if v is None else as_vector('v', v).copy()
        self._seed(np.ones(6, bool), p)
        self._p = p.copy()

    def update(self, p, dt: float) -> np.ndarray:
        """Return the velocity estimate [rad/s] after sample p [rad], dt [s] after the last one."""
        p = as_vector('p', p)
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt: must be finite and > 0 s, got {dt}')
        if self._p is None:
            self.reset(p)
            return self.v.copy()
        jumped = np.abs(p - self._p) > self.jump_threshold
        if jumped.any():
            self.jumps += int(jumped.sum())
            self._seed(jumped, p)
        self._step(p, dt, ~jumped)
        self._p = p.copy()
        return self.v.copy()

    def _seed(self, joints: np.ndarray, p: np.ndarray) -> None:
        raise NotImplementedError

    def _step(self, p: np.ndarray, dt: float, joints: np.ndarray) -> None:
        raise NotImplementedError


class FilteredDifference(VelocityObserver):
    """The filtered difference quotient (8.1) with weight 0 < kappa <= 1."""

    def __init__(self, kappa: float = 0.5, jump_threshold: float = 0.2) -> None:
        super().__init__(jump_threshold)
        if not 0.0 < kappa <= 1.0:
            raise ValueError(f'kappa: must be in (0, 1], got {kappa}')
        self.kappa = float(kappa)

    def _seed(self, joints: np.ndarray, p: np.ndarray) -> None:
        """Nothing beyond the previous sample, which `update` stores."""

    def _step(self, p: np.ndarray, dt: float, joints: np.ndarray) -> None:
        k = self.kappa
        self.v[joints] = k * (p[joints] - self._p[joints]) / dt + (1.0 - k) * self.v[joints]

    def frequency_response(self, w: float, dt: float) -> complex:
        """H(e^{j w dt}) from position to velocity estimate."""
        zi = np.exp(-1j * w * dt)
        return complex(self.kappa * (1.0 - zi) / (dt * (1.0 - (1.0 - self.kappa) * zi)))


class DerivativeFilter(VelocityObserver):
    """xi = s / ((s / wc) + 1)^2, Tustin-discretised; wc [rad/s] (thesis: 10)."""

    def __init__(self, cutoff: float = 10.0, jump_threshold: float = 0.2) -> None:
        super().__init__(jump_threshold)
        if not cutoff > 0.0:
            raise ValueError(f'cutoff: must be > 0 rad/s, got {cutoff}')
        self.cutoff = float(cutoff)
        w = self.cutoff
        self._a = np.array([[0.0, 1.0], [-w * w, -2.0 * w]])
        self._b = np.array([0.0, w * w])
        self._x = np.zeros((2, 6))
        self._dt = float('nan')
        self._m = self._n = None

    def _seed(self, joints: np.ndarray, p: np.ndarray) -> None:
        """Seed the filter's steady state: the position lags a ramp of slope v by 2 v / wc."""
        self._x[0, joints] = p[joints] - 2.0 * self.v[joints] / self.cutoff
        self._x[1, joints] = self.v[joints]

    def _step(self, p: np.ndarray, dt: float, joints: np.ndarray) -> None:
        if dt != self._dt:
            lhs = np.eye(2) - 0.5 * dt * self._a
            self._m = np.linalg.solve(lhs, np.eye(2) + 0.5 * dt * self._a)
            self._n = np.linalg.solve(lhs, 0.5 * dt * self._b)
            self._dt = dt
        u = p[joints] + self._p[joints]
        self._x[:, joints] = self._m @ self._x[:, joints] + np.outer(self._n, u)
        self.v[joints] = self._x[1, joints]

    def frequency_response(self, w: float, dt: float) -> complex:
        """H(e^{j w dt}) = xi(j wa), wa = (2 / dt) tan(w dt / 2) (bilinear map)."""
        s = 1j * (2.0 / dt) * np.tan(0.5 * w * dt)
        return complex(s / (s / self.cutoff + 1.0) ** 2)


OBSERVERS = ('filtered_difference', 'derivative_filter')


@dataclass(frozen=True)
class ObserverConfig:
    """Which observer, and its settings (smc_controller's parameters of the same names).

    ValueError naming the first setting outside its range.
    """

    observer: str = setting(
        'filtered_difference',
        'Velocity observer used when joint_states carry none.',
        choices=OBSERVERS,
    )
    observer_kappa: float = setting(
        0.5, 'Filtered difference (8.1) weight kappa.', min=1e-3, max=1.0
    )
    observer_cutoff: float = setting(
        10.0, 'Derivative filter s/((s/wc)+1)^2 corner wc [rad/s].', min=0.1, max=1e4
    )
    observer_jump_threshold: float = setting(
        0.2, 'A position step above this re-seeds the observer [rad].', min=1e-4, max=6.3
    )

    def __post_init__(self) -> None:
        check_settings(self)


def make_observer(config: ObserverConfig) -> VelocityObserver:
    """Return the observer `config` names, with its settings."""
    if config.observer == 'derivative_filter':
        return DerivativeFilter(config.observer_cutoff, config.observer_jump_threshold)
    return FilteredDifference(config.observer_kappa, config.observer_jump_threshold)
