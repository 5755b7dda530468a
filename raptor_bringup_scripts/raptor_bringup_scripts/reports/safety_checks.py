"""Safety check of a recorded run: a joint beyond its velocity limit (raptor.yaml).

Pure numpy on what the report decoded (times [s], positions [rad], velocities [rad/s]);
`raptor_report --check` fails the run on it. (One-writer faults: run_checks.writer_fault_failures.)
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

#: A joint faster than its velocity limit by more than this fraction fails the run.
VELOCITY_MARGIN = 0.05
#: Joint states without velocities: the speed is the least-squares slope of the positions over
#: windows this long [s], so that the jitter of a driver's receipt stamps adds no speed.
SPEED_WINDOW = 0.2


def _window_slopes(t: np.ndarray, q: np.ndarray, n: int) -> np.ndarray:
    """Least-squares slopes [rad/s] of q [N, J] against t [N] over every window of n samples."""
    t = t - t[0]

    def sums(x: np.ndarray) -> np.ndarray:
        c = np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(x, axis=0)])
        return c[n:] - c[:-n]

    st, stt = sums(t), sums(t * t)
    sq, stq = sums(q), sums(t[:, None] * q)
    den = n * stt - st * st
    with np.errstate(invalid='ignore', divide='ignore'):
        return (n * stq - st[:, None] * sq) / den[:, None]


def sample_speeds(t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Return each sample's |speed| [rad/s] per joint ([N, J]; samples at times t [s]).

    The measured velocity where joint_states carry one (finite); without, the least-squares
    slope of the positions over SPEED_WINDOW centred on the sample (NaN within half a window of
    either end, or with fewer samples than a window).
    """
    t, q, qd = np.asarray(t, float), np.asarray(q, float), np.asarray(qd, float)
    measured = np.isfinite(qd)
    speed = np.where(measured, np.abs(qd), np.nan)
    if len(t) < 3 or measured.all():
        return speed
    n = max(3, int(round(SPEED_WINDOW / max(float(np.median(np.diff(t))), 1e-6))) + 1)
    if len(t) < n:
        return speed
    slopes = np.full_like(speed, np.nan)
    first = (n - 1) // 2
    slopes[first : first + len(t) - n + 1] = np.abs(
        _window_slopes(t, np.where(measured, 0.0, q), n)
    )
    return np.where(measured, speed, slopes)


def peak_speeds(t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Return each joint's worst |speed| [rad/s] over the run (`sample_speeds`; 0 without)."""
    speed = sample_speeds(t, q, qd)
    return np.nanmax(np.nan_to_num(speed, nan=0.0), axis=0, initial=0.0)


def velocity_failures(
    peaks: np.ndarray, limit: Sequence[float], names: Sequence[str]
) -> list[str]:
    """Return a failure per joint faster than (1 + VELOCITY_MARGIN) times its limit [rad/s]."""
    out = []
    for name, peak, lim in zip(names, peaks, limit):
        if peak > (1.0 + VELOCITY_MARGIN) * lim:
            out.append(
                f'{name} reached {peak:.3f} rad/s, {peak / lim:.2f} times its velocity limit '
                f'{lim:g} rad/s (more than {VELOCITY_MARGIN:.0%} over)'
            )
    return out
