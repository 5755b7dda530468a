"""Velocity observers: sine response against theory, steps, jumps, resets."""

import numpy as np
import pytest

from raptor_control.observers import DerivativeFilter, FilteredDifference

DT = 0.002


def fitted_response(observer, w: float, dt: float = DT, t_end: float = 8.0) -> complex:
    """Steady-state a + jb with v = a sin(wt) + b cos(wt) = |H| sin(wt + arg H)."""
    t = np.arange(0.0, t_end, dt)
    v = np.array([observer.update(np.full(6, np.sin(w * tk)), dt) for tk in t])
    assert np.allclose(v, v[:, :1])  # every joint the same
    sel = t > t_end / 2
    a, b = np.linalg.lstsq(np.c_[np.sin(w * t[sel]), np.cos(w * t[sel])], v[sel, 0], rcond=None)[0]
    return complex(a, b)


def lag_and_gain(h: complex, w: float) -> tuple[float, float]:
    return np.pi / 2 - np.angle(h), abs(h) / w


@pytest.mark.parametrize('w', [1.0, 5.0, 30.0])
def test_filtered_difference_sine(w):
    obs = FilteredDifference(kappa=0.5)
    h = fitted_response(obs, w)
    assert h == pytest.approx(obs.frequency_response(w, DT), rel=1e-6)
    lag, gain = lag_and_gain(h, w)
    # Documented small-wT forms: lag ~ wT (1/kappa - 1/2), gain ~ 1.
    assert lag == pytest.approx(w * DT * (1 / 0.5 - 0.5), rel=0.02)
    assert gain == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize('w', [1.0, 10.0, 30.0])
def test_derivative_filter_sine(w):
    obs = DerivativeFilter(cutoff=10.0)
    h = fitted_response(obs, w)
    assert h == pytest.approx(obs.frequency_response(w, DT), rel=1e-6)
    lag, gain = lag_and_gain(h, w)
    wa = 2 / DT * np.tan(w * DT / 2)  # Tustin frequency warping
    assert lag == pytest.approx(2 * np.arctan(wa / 10.0), rel=1e-9)
    assert gain == pytest.approx(wa / w / (1 + (wa / 10.0) ** 2), rel=1e-9)
    if w == 1.0:  # the figure quoted in the README
        assert np.degrees(lag) == pytest.approx(11.42, abs=0.01)


@pytest.mark.parametrize(
    'obs', [FilteredDifference(0.5), DerivativeFilter(10.0)], ids=['fd', 'deriv']
)
def test_step_below_threshold_stays_bounded_and_decays(obs):
    p = np.zeros(6)
    obs.update(p, DT)
    step = np.array([0.01, -0.01, 0.05, 0.0, 0.1, 0.19])
    v = np.array([obs.update(step, DT) for _ in range(2000)])
    # fd peaks at kappa * step / T; the derivative filter at wc * step / e (continuous) at most.
    bound = (
        0.5 * np.abs(step) / DT
        if isinstance(obs, FilteredDifference)
        else 10.0 * np.abs(step) / np.e * 1.01
    )
    assert np.all(np.abs(v) <= bound + 1e-12)
    assert np.all(np.abs(v[-1]) < 1e-6)
    assert obs.jumps == 0


@pytest.mark.parametrize(
    'obs', [FilteredDifference(0.5), DerivativeFilter(10.0)], ids=['fd', 'deriv']
)
def test_jump_reseeds_and_keeps_the_ramp_velocity(obs):
    slope = 0.5
    t = np.arange(0.0, 6.0, DT)
    p = slope * t
    p[t >= 3.0] += 1.0  # a glitch / re-homing: +1 rad on every joint
    v = np.array([obs.update(np.full(6, pk), DT) for pk in p])[:, 0]
    assert obs.jumps == 6
    after = t >= 3.0
    assert np.max(np.abs(v[after] - slope)) < 1e-6  # no spike, the ramp estimate carries on
    assert v[~after][-1] == pytest.approx(slope, abs=1e-6)


def test_reset_and_validation():
    obs = DerivativeFilter()
    obs.reset(np.ones(6), np.full(6, 0.2))
    assert np.allclose(obs.update(np.ones(6) + 0.2 * DT, DT), 0.2, atol=1e-3)
    fd = FilteredDifference(1.0)
    assert np.allclose(fd.update(np.zeros(6), DT), 0.0)  # first sample: at rest
    assert np.allclose(fd.update(np.full(6, 0.001), DT), 0.5)
    with pytest.raises(ValueError, match='p'):
        fd.update([np.nan] * 6, DT)
    with pytest.raises(ValueError, match='dt'):
        fd.update(np.zeros(6), 0.0)
    with pytest.raises(ValueError, match='kappa'):
        FilteredDifference(0.0)
