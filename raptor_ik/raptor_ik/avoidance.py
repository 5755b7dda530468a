"""Collision-aware rate limiting: the last stage of `RateIK`, after solver and limits (pure core).

For every pair of `KeepOut` closer than the slow-down distance d_s (a link and a volume, or
two non-adjacent links), with distance d, unit normal n from a to b and witness points p_a,
p_b, the closing speed of the pair along its normal is linear in the joint rates:
c = n^T (J_a(p_a) - J_b(p_b)) qd = A_k qd (J_b = 0 for a volume). Its bound

    b_k = min(s(d) max(A_k qd, v_a), gamma max(d - m, 0) / dt),
    s(d) = clip((d - m) / (d_s - m), 0, 1)

falls linearly to zero at the margin m: a closing speed faster than v_a (`approach_speed`)
is scaled by s(d) from the slow-down distance on, a slower one is capped at v_a s(d)
(a velocity damper: pairs that sit within d_s by construction, such as link 4 and link 6
across the short wrist, 0.13-0.18 m apart, are not slowed while they close slowly). The
second term keeps the predicted step d - c dt at least (1 - gamma) of the way outside the
margin (gamma = `STEP_FRACTION`). The margin is taken `MARGIN_BUFFER` further out, and
inside it a commanded step must open the gap (b_k < 0, at most `RECOVERY_SPEED`), which
undoes the second-order drift of a contact held for long. A pair that already overlaps
(d <= 0: the arm started inside a volume, or a volume was placed around it) is held at its
depth instead (b_k = 0, to first order): pushing every overlapping link out at once is often
beyond the joint limits, and would freeze the arm, while holding the depth leaves the pilot
every motion that does not go deeper, so the arm can be driven out. Motion away (c <= 0) and
motion parallel to the obstacle (c = 0) satisfy every other bound and are left as they are.

When a bound is violated, the rates are replaced by the nearest rates (in the metric
J^T J + mu I: nearest in tool motion, so the tool slides along the obstacle) that satisfy
every bound: a small active-set QP on the dual (one closed-form step for one pair). The
result then goes through the velocity and position limits again; if those would break a
bound, the incoming rates (already within every limit) are scaled down as a whole until
every bound with b_k >= 0 holds (always possible) and every pair with b_k < 0 is held.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from raptor_ik.keep_out import KeepOut, Proximity

#: Largest fraction of the gap to the margin that one step may close (prediction with dt).
STEP_FRACTION = 0.5
#: The bounds aim this far outside the margin [m], so that the second-order drift of a
#: held or sliding contact (witness points move, normals turn) stays outside the margin.
MARGIN_BUFFER = 0.001
#: Closer than margin + buffer, a commanded step must open the gap at up to this speed [m/s].
RECOVERY_SPEED = 0.01
#: mu of the metric J^T J + mu I of the projection [m^2/rad^2 for the linear rows].
METRIC_DAMPING = 0.01
#: A bound counts as met within this [m/s].
TOLERANCE = 1e-9


@dataclass(slots=True)
class Clearance:
    """What the keep-out stage saw at one step (distances in m).

    closest: the closest pair at the step's start configuration (None: no pairs);
    near: pairs closer than the slow-down distance; limited: the stage changed the rates;
    pairs_read: pairs whose distance coal computed this step.
    """

    closest: Proximity | None
    near: int = 0
    limited: bool = False
    pairs_read: int = 0


def slowdown_factor(d: np.ndarray, margin: float, slowdown: float) -> np.ndarray:
    """s(d) in [0, 1]: 0 at or inside the margin, 1 at or beyond the slow-down distance."""
    return np.clip((d - margin) / (slowdown - margin), 0.0, 1.0)


def approach_bounds(
    d: np.ndarray,
    closing: np.ndarray,
    dt: float,
    margin: float,
    slowdown: float,
    approach_speed: float,
    recover: bool = True,
) -> np.ndarray:
    """b_k [m/s]: the largest closing speed allowed for each pair (module docstring).

    The margin is taken MARGIN_BUFFER further out. Inside it b_k < 0 (the step must open
    the gap, at most RECOVERY_SPEED) when `recover` and the pair does not overlap (d > 0),
    else 0 (hold the distance). Plain
    Python on the few pairs near (numpy costs more per call on such small arrays).
    """
    m = margin + MARGIN_BUFFER
    span = max(slowdown - m, 1e-6)
    out = []
    for dk, ck in zip(d.tolist(), closing.tolist()):
        gap = dk - m
        if gap < 0.0:
            out.append(
                -min(RECOVERY_SPEED, STEP_FRACTION * -gap / dt) if recover and dk > 0.0 else 0.0
            )
        else:
            out.append(
                min(min(gap / span, 1.0) * max(ck, approach_speed), STEP_FRACTION * gap / dt)
            )
    return np.array(out)


def project(A: np.ndarray, b: np.ndarray, qd: np.ndarray, winv: np.ndarray) -> np.ndarray | None:
    """Return argmin (x - qd)^T W (x - qd) s.t. A x <= b, W^-1 = winv; None when not solved.

    Active-set on the dual (x = qd - W^-1 A^T lambda, lambda >= 0): start with the violated
    rows, drop a row whose multiplier goes negative, add the most violated row. One row:
    the closed form.
    """
    h = A @ qd - b
    active = [k for k, v in enumerate(h.tolist()) if v > TOLERANCE]
    if not active:
        return qd
    AW = A @ winv
    if len(b) == 1:
        g = float(AW[0] @ A[0])
        return qd - (float(h[0]) / g) * AW[0] if g > 0.0 else None
    G = AW @ A.T
    for _ in range(2 * len(b) + 2):
        if len(active) == 1:
            g = G[active[0], active[0]]
            if not g > 0.0:
                return None
            lam = np.array([h[active[0]] / g])
        else:
            lam = np.linalg.lstsq(G[active][:, active], h[active], rcond=None)[0]
        if np.any(lam < 0.0):
            active.pop(int(np.argmin(lam)))
            if not active:
                return None
            continue
        x = qd - AW[active].T @ lam
        excess = A @ x - b
        worst = int(np.argmax(excess))
        if excess[worst] <= TOLERANCE:
            return x
        if worst in active:
            return None
        active.append(worst)
    return None


def scale_into(A: np.ndarray, b: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Return k qd, k in [0, 1] the largest for which every closing row A_k k qd <= max(b_k, 0).

    Scaling never opens a gap, so a row with b_k < 0 is held (k = 0 when it closes).
    """
    c = A @ qd
    over = c > np.maximum(b, 0.0) + TOLERANCE
    if not np.any(over):
        return qd
    k = float(np.min(np.maximum(b[over], 0.0) / c[over]))
    return qd * max(0.0, min(1.0, k))


def satisfied(A: np.ndarray, b: np.ndarray, qd: np.ndarray) -> bool:
    """Whether A qd <= b (within TOLERANCE)."""
    return bool(np.all(A @ qd <= b + TOLERANCE))


def task_metric_inverse(svd, damping: float = METRIC_DAMPING) -> np.ndarray:
    """(J^T J + mu I)^-1 = V diag(1 / (s^2 + mu)) V^T from J = U diag(s) V^T."""
    _, s, vt = svd
    return (vt.T / (s * s + damping)) @ vt


class KeepOutStage:
    """Distance query + bounds for one step; `RateIK` applies them (`bounds`, then `project`)."""

    def __init__(self, keep_out: KeepOut) -> None:
        self.keep_out = keep_out

    def bounds(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        dt: float,
        margin: float,
        slowdown: float,
        approach_speed: float,
        recover: bool = True,
    ) -> tuple[np.ndarray | None, np.ndarray | None, Clearance]:
        """Return A [m, nv], b [m] for the pairs within `slowdown` of q, and the step's Clearance.

        (None, None) for A and b when there is no pair.
        """
        query = self.keep_out.query(q, slowdown)
        clearance = Clearance(query.closest, len(query.near), False, query.pairs_read)
        if not query.near:
            return None, None, clearance
        A = self.keep_out.approach_rows(q, query.near)
        d = np.array([p.distance for p in query.near])
        return (
            A,
            approach_bounds(d, A @ qd, dt, margin, slowdown, approach_speed, recover),
            clearance,
        )
