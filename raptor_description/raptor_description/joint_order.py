"""Joint values picked by name.

The one rule for every JointState / JointTrajectory consumer (pure numpy).

A message may list its joints in any order and may carry other joints as well (another arm, a jaw):
the consumer picks the ones it drives by name. Refused, with the reason: more names or values than
message_caps allows, a name given twice, a value count that is not the name count, a missing
joint, NaN or Inf (unless `finite=False`).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from raptor_description.config import N_JOINTS
from raptor_description.message_caps import MAX_JOINT_NAMES, names_problem


def joint_vector(
    joint_names: Sequence[str],
    names: Sequence[str],
    values: Sequence[float],
    field: str = 'values',
    finite: bool = True,
) -> np.ndarray:
    """`values` (given for `names`) in the order of `joint_names`.

    ValueError naming `field` and the problem. Too many or too long names, or too many values
    (message_caps), are refused before any is read.
    """
    problem = names_problem(names, field)
    if problem:
        raise ValueError(problem)
    if len(values) > MAX_JOINT_NAMES:
        raise ValueError(f'{field}: {len(values)} values, more than {MAX_JOINT_NAMES}')
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or len(names) != len(values):
        raise ValueError(f'{field}: {len(names)} names but {values.size} values')
    index = {n: i for i, n in enumerate(names)}
    if len(index) != len(names):
        raise ValueError(f'{field}: joint names given twice in {list(names)}')
    missing = [j for j in joint_names if j not in index]
    if missing:
        raise ValueError(f'{field}: joints missing: {missing} (got {list(names)})')
    out = values[[index[j] for j in joint_names]]
    if finite and not np.all(np.isfinite(out)):
        raise ValueError(f'{field}: NaN or Inf in {out.tolist()}')
    return out


def joint_state_vectors(joint_names: Sequence[str], msg) -> tuple[np.ndarray, np.ndarray | None]:
    """(q [rad], qd [rad/s] or None without velocities) of a sensor_msgs/JointState.

    In the order of `joint_names`; ValueError naming the field and the problem (`joint_vector`).
    """
    q = joint_vector(joint_names, msg.name, msg.position, 'position')
    if not len(msg.velocity):
        return q, None
    return q, joint_vector(joint_names, msg.name, msg.velocity, 'velocity')


def as_vector(name: str, value, n: int = N_JOINTS) -> np.ndarray:
    """`value` as a finite float vector of length n, or ValueError naming `name`."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f'{name}: expected shape ({n},), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name}: contains NaN or Inf')
    return arr
