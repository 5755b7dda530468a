"""Smooth dead zone (7.15): property tests."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from raptor_teleop.deadzone import inverse_smooth_deadzone, smooth_deadzone

thresholds = st.floats(min_value=0.01, max_value=0.5)
values = st.floats(min_value=-5.0, max_value=5.0, allow_nan=False)


def test_matches_thesis_formula_in_raw_units() -> None:
    # Thesis (7.15) in -100..100 units with threshold 10 equals d = 0.1 on normalized axes.
    for raw in (-100.0, -37.0, -10.5, -3.0, 0.0, 9.99, 10.01, 12.0, 55.0, 100.0):
        if raw > 10:
            expected = raw - 10 * (1 - math.tanh((raw - 10) / 2))
        elif raw < -10:
            expected = raw + 10 * (1 + math.tanh((raw + 10) / 2))
        else:
            expected = 0.0
        assert float(smooth_deadzone(raw / 100.0, 0.1)) * 100.0 == pytest.approx(
            expected, abs=1e-9
        )


@given(d=thresholds, frac=st.floats(min_value=-1.0, max_value=1.0))
def test_zero_inside(d: float, frac: float) -> None:
    assert smooth_deadzone(frac * d, d) == 0.0


@given(d=thresholds, eps=st.floats(min_value=1e-12, max_value=1e-3))
def test_continuous_at_the_threshold(d: float, eps: float) -> None:
    # The slope just outside is at most 6: no jump at +-d.
    x = d + eps
    bound = 6.0 * (x - d) + 1e-15  # x - d as represented in floating point
    assert 0.0 < smooth_deadzone(x, d) <= bound
    assert -bound <= smooth_deadzone(-x, d) < 0.0


@given(d=thresholds, a=values, b=values)
def test_monotone(d: float, a: float, b: float) -> None:
    lo, hi = min(a, b), max(a, b)
    assert smooth_deadzone(lo, d) <= smooth_deadzone(hi, d)


@given(d=thresholds, x=st.floats(min_value=0.0, max_value=5.0))
def test_approaches_identity_far_out(d: float, x: float) -> None:
    far = 3.0 * d + x  # two threshold widths outside: 10 transition widths
    assert abs(smooth_deadzone(far, d) - far) <= d * (1 - math.tanh(10.0)) + 1e-12
    assert smooth_deadzone(far, d) <= far


@given(d=thresholds, x=values)
def test_odd(d: float, x: float) -> None:
    assert smooth_deadzone(-x, d) == -smooth_deadzone(x, d)


@settings(max_examples=200)
@given(d=thresholds, x=values)
def test_inverse_is_exact_outside(d: float, x: float) -> None:
    y = float(smooth_deadzone(x, d))
    xi = float(inverse_smooth_deadzone(y, d))
    assert smooth_deadzone(xi, d) == pytest.approx(y, abs=1e-12)
    if abs(x) > d * 1.01:
        assert xi == pytest.approx(x, abs=1e-9)


def test_vectorized_and_identity_without_threshold() -> None:
    x = np.linspace(-1, 1, 11)
    np.testing.assert_array_equal(smooth_deadzone(x, 0.0), x)
    np.testing.assert_array_equal(inverse_smooth_deadzone(x, 0.0), x)
    assert smooth_deadzone(x, 0.2).shape == (11,)
    for bad in (-0.1, 1.0, float('nan')):
        with pytest.raises(ValueError, match='threshold'):
            smooth_deadzone(0.5, bad)
