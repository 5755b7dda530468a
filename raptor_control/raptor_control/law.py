"""What every control law shares.

Its per-update report, torque saturation, input checks, and `make_law`, which builds one of the two
laws from the smc_controller parameters (pure core).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from raptor_description.joint_order import as_vector
from raptor_dynamics.model import RaptorModel

if TYPE_CHECKING:
    from raptor_control.discrete_smc import DiscreteSMC
    from raptor_control.thesis_smc import ThesisSMC

_INPUT_NAMES = ('q', 'qd', 'q_des', 'qd_des', 'qdd_des')


@dataclass(frozen=True)
class ControlInfo:
    """One update of a law. Units: rad, rad/s, N m.

    e: tracking error q - q_des; z: sliding variable qd - alpha;
    tau_unsat: torque before limits; saturated: joints clipped to their limit;
    sigma: the thesis' scalar switching gain (5.48), nan for laws without one.
    """

    e: np.ndarray
    z: np.ndarray
    tau_unsat: np.ndarray
    saturated: np.ndarray
    sigma: float = float('nan')


def saturate(tau: np.ndarray, limit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Clip tau to +-limit per joint; returns (clipped tau, boolean mask of clipped joints)."""
    clipped = np.minimum(np.maximum(tau, -limit), limit)
    return clipped, clipped != tau


def as_diagonal(name: str, value, n: int = 6) -> np.ndarray:
    """Return positive gains (a scalar or n-vector) as a float n-vector; ValueError names them."""
    arr = (
        np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
        if np.ndim(value) == 0
        else np.asarray(value, dtype=float)
    )
    if arr.shape != (n,):
        raise ValueError(f'{name}: expected a scalar or {n} values, got shape {arr.shape}')
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ValueError(f'{name}: every value must be finite and > 0, got {arr.tolist()}')
    return arr


def checked_inputs(*values) -> np.ndarray:
    """Return the five law inputs (q, qd, q_des, qd_des, qdd_des) as a (5, 6) float array.

    ValueError naming the first bad one (wrong shape, NaN or Inf).
    """
    try:
        arr = np.asarray(values, dtype=float)
    except ValueError:
        arr = None
    if arr is None or arr.shape != (5, 6) or not np.isfinite(arr).all():
        for name, value in zip(_INPUT_NAMES, values):
            as_vector(name, value)
    return arr


def make_law(
    law: str,
    model: RaptorModel,
    control_period: float,
    k_switch: float = 5.0,
    integral_limit: float = 0.05,
    per_period: float | None = None,
    effort_limit=None,
    loop_delay: float = 0.0,
) -> 'ThesisSMC | DiscreteSMC':
    """Build the law the smc_controller node uses from its parameters ('thesis' or 'discrete').

    Both laws import this module (ControlInfo, saturate), so they are imported here, on use.
    """
    from raptor_control.discrete_smc import design_gains, DiscreteSMC
    from raptor_control.thesis_smc import ThesisSMC

    if law == 'thesis':
        return ThesisSMC(model, effort_limit=effort_limit)
    if law == 'discrete':
        kw = {} if per_period is None else {'per_period': per_period}
        gains = design_gains(
            control_period, k=k_switch, integral_limit=integral_limit, loop_delay=loop_delay, **kw
        )
        return DiscreteSMC(model, control_period, gains, effort_limit=effort_limit)
    raise ValueError(f"law: must be 'thesis' or 'discrete', got {law!r}")
