"""The arm's command limits as one rule for every node that applies a command (pure).

An effort command [N m] is refused, never clipped, when it has the wrong length, a NaN/Inf, or a
joint beyond its effort limit (raptor.yaml `joints.effort`): sim_plant, rs485_driver and the arm
end (arm_emulator) apply the same rule. A limit parameter of a node (a driver's or controller's
`effort_limit`) may lower the arm's limits, never raise them (`capped_by`). A gripper command
is a finite value in [-1, 1] (`check_gripper`). Each actuator node logs FIRST_COMMAND_LOG once.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

#: What an actuator node logs once, at the first command it applies (the scripts wait for it
#: before the input starts: the controller and the arm have found each other).
FIRST_COMMAND_LOG = 'first {topic} accepted: the arm is commanded'

#: Why an effort command was refused: reason code -> words.
EFFORT_REFUSALS = {
    'wrong_length': 'wrong length',
    'non_finite': 'not finite',
    'beyond_limit': 'beyond the effort limit',
}


def effort_refusal(
    values: Sequence[float], limit: Sequence[float], tolerance: float = 0.0
) -> tuple[str, str] | None:
    """Return (reason code, text) when the effort command must be refused, else None.

    `values` [N m] in joint order, `limit` [N m] per joint; `tolerance` [N m] is added to each
    limit (an encoder step at the arm end, so that a limit value that went through the frame's
    rounding still passes). The length is checked before any element is read.
    """
    if len(values) != len(limit):
        return 'wrong_length', f'expected {len(limit)} efforts, got {len(values)}'
    for i, (e, lim) in enumerate(zip(values, limit)):
        if not math.isfinite(e):
            return 'non_finite', f'effort[{i}] = {e} is not finite'
        if abs(e) > lim + tolerance:
            return 'beyond_limit', f'effort[{i}] = {e:.6g} N m beyond the limit +-{lim:g}'
    return None


def capped_by(name: str, arm: Sequence[float], unit: str) -> Callable[[Any], str | None]:
    """Return a ParamSpec check: every value in (0, the arm's own limit] (`arm`, per joint)."""
    arm = tuple(float(a) for a in arm)

    def check(values: Any) -> str | None:
        bad = [i for i, (v, a) in enumerate(zip(values, arm)) if not 0.0 < v <= a]
        if bad:
            return (
                f'{name}: joints {bad} must be in (0, the arm limit] '
                f'(raptor.yaml: {list(arm)} {unit})'
            )
        return None

    return check


def check_gripper(value: float) -> tuple[float | None, str | None]:
    """Check a gripper_cmd: (command, None) for a finite value in [-1, 1], else (None, why).

    -1 closes, +1 opens; the reason is 'non_finite' | 'out_of_range'.
    """
    u = float(value)
    if not math.isfinite(u):
        return None, 'non_finite'
    if not -1.0 <= u <= 1.0:
        return None, 'out_of_range'
    return u, None
