"""Joint torque disturbances delta(t) [N m] for the plant (thesis 7.14)."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from raptor_description.config import N_JOINTS as N

Disturbance = Callable[[float], np.ndarray]


def sine_disturbance(amplitude: float, frequency: float) -> Disturbance:
    """delta(t) = amplitude sin(frequency t) on every joint; amplitude [N m], frequency [rad/s]."""
    if not (math.isfinite(amplitude) and math.isfinite(frequency)):
        raise ValueError(
            f'sine_disturbance: amplitude={amplitude}, frequency={frequency} must be finite'
        )

    def delta(t: float) -> np.ndarray:
        return np.full(N, amplitude * math.sin(frequency * t))

    return delta


def thesis_disturbance(t: float) -> np.ndarray:
    """Return the thesis' disturbance 0.1 sin(t) [N m] on every joint."""
    return np.full(N, 0.1 * math.sin(t))
