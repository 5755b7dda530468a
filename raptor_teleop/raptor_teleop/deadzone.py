"""Smooth joystick dead zone, thesis (7.15) generalized to normalized axes (pure numpy).

With threshold d (the thesis used 10 of 100, i.e. d = 0.1 on -1..1):
    y = x - d [1 - tanh((x - d) / (d / 5))]   for x > d,
    y = x + d [1 + tanh((x + d) / (d / 5))]   for x < -d,
    y = 0                                     otherwise.
At the threshold y = 0 (continuous), the slope 1 + 5 sech^2(.) is >= 1 outside
(strictly monotone there) and y -> x far outside. d = 0 is the identity.
"""

from __future__ import annotations

import numpy as np


def _check_threshold(d: float) -> None:
    if not (0.0 <= d < 1.0):
        raise ValueError(f'dead zone threshold must be in [0, 1), got {d!r}')


def smooth_deadzone(x: np.ndarray | float, d: float) -> np.ndarray:
    """Apply the dead zone with threshold d to x (any shape, normalized units)."""
    _check_threshold(d)
    x = np.asarray(x, dtype=float)
    if d == 0.0:
        return x.copy()
    ax = np.abs(x)
    out = np.sign(x) * (ax - d * (1.0 - np.tanh((ax - d) / (d / 5.0))))
    return np.where(ax > d, out, 0.0)


def inverse_smooth_deadzone(y: np.ndarray | float, d: float, iterations: int = 60) -> np.ndarray:
    """Return the x with smooth_deadzone(x, d) == y (0 for y == 0), by Newton's method.

    For |y| > 0 the root lies in [max(d, |y|), |y| + d] (x - d <= f(x) <= x). f is
    increasing and concave there, so Newton started at the left end max(d, |y|)
    (where f <= |y|) climbs monotonically to the root without overshoot; it stops
    when no iterate moves any more.
    """
    _check_threshold(d)
    y = np.asarray(y, dtype=float)
    if d == 0.0:
        return y.copy()
    ay = np.abs(y)
    x = np.maximum(d, ay)
    w = d / 5.0
    for _ in range(iterations):
        th = np.tanh((x - d) / w)
        slope = 1.0 + (d / w) * (1.0 - th * th)
        step = (ay - (x - d * (1.0 - th))) / slope
        x_new = np.minimum(x + np.maximum(step, 0.0), ay + d)
        if np.array_equal(x_new, x):
            break
        x = x_new
    return np.where(ay > 0.0, np.sign(y) * x, 0.0)
