"""Velocity IK solvers qd = f(J, xd).

Thesis 4.6, 4.12-4.13, 4.16, Jacobian transpose, adaptive DLS.
Every solver takes the 6x6 Jacobian J and an operational-space velocity xd
(twist [m/s, rad/s] or, with the analytical Jacobian, [m/s, Euler rates]) and
returns an `IKResult`. One SVD J = U diag(s) V^T (LAPACK dgesdd, a few us on
6x6) serves every method and gives the manipulability and the smallest singular
value; pass `svd=jacobian_svd(J)` to share it between calls.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import enum

import numpy as np
from scipy.linalg.lapack import dgesdd

#: J is treated as singular by the plain inverse when s_min <= SINGULAR_RCOND * s_max.
SINGULAR_RCOND = 1e-15
#: The plain inverse flags NEAR_SINGULAR above this condition number.
NEAR_SINGULAR_CONDITION = 1e4


class Reason(str, enum.Enum):
    """Why a result is what it is (the most significant cause)."""

    OK = 'ok'
    NEAR_SINGULAR = 'near_singular'  # ill-conditioned J, solution amplified
    SINGULAR = 'singular'  # no inverse: zero rates returned
    DAMPED = 'damped'  # adaptive DLS added damping
    SINGULARITY_SCALED = 'singularity_scaled'  # rates scaled down approaching a singularity
    SINGULARITY_STOP = 'singularity_stop'  # hard stop at the condition-number limit
    VELOCITY_LIMIT = 'velocity_limit'  # rates scaled to the joint velocity limits
    JOINT_LIMIT = 'joint_limit'  # motion into a position limit blocked
    KEEP_OUT = 'keep_out'  # approach to a keep-out volume or a link slowed
    STOPPING = 'stopping'  # stale input: decelerating / holding


@dataclass(slots=True)
class IKResult:
    """Joint rates qd [rad/s] and what the solver saw.

    manipulability = sqrt(det(J J^T)) = prod(s); sigma_min = smallest singular
    value; condition = s_max / s_min (inf when singular); scale = factor applied
    to the whole rate vector by the limits stage (1 = none).
    """

    qd: np.ndarray
    manipulability: float
    sigma_min: float
    condition: float
    damping: float = 0.0
    scale: float = 1.0
    scaled: bool = False
    clamped: bool = False
    reason: Reason = Reason.OK
    extra: dict = field(default_factory=dict)


def jacobian_svd(J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J = U diag(s) Vt with s descending (LAPACK dgesdd, no Python-side overhead)."""
    u, s, vt, info = dgesdd(J)
    if info != 0:
        raise np.linalg.LinAlgError(f'SVD did not converge (dgesdd info {info})')
    return u, s, vt


def make_result(qd: np.ndarray, s: np.ndarray, **kw) -> IKResult:
    """Return an IKResult for rates qd from the singular values s (descending)."""
    s_min = float(s[-1])
    cond = float(s[0] / s_min) if s_min > 0.0 else float('inf')
    return IKResult(qd=qd, manipulability=float(s.prod()), sigma_min=s_min, condition=cond, **kw)


def _filtered(svd, xd: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """V diag(gains) U^T xd."""
    u, _, vt = svd
    return vt.T @ (gains * (u.T @ xd))


def solve_inverse(J: np.ndarray, xd: np.ndarray, *, svd=None) -> IKResult:
    """Plain Jacobian inverse qd = J^-1 xd (4.6).

    Flags NEAR_SINGULAR above NEAR_SINGULAR_CONDITION (the rates are then
    amplified by up to 1/s_min: this is the method that blows up); returns zero
    rates with reason SINGULAR when J has no numerical inverse.
    """
    svd = svd or jacobian_svd(J)
    s = svd[1]
    if not s[-1] > SINGULAR_RCOND * s[0]:
        return make_result(np.zeros(J.shape[1]), s, reason=Reason.SINGULAR)
    res = make_result(_filtered(svd, xd, 1.0 / s), s)
    if res.condition > NEAR_SINGULAR_CONDITION:
        res.reason = Reason.NEAR_SINGULAR
    return res


def joint_limit_gradient(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Return -grad H for H(q) = 1/(2n) sum ((q_i - mid_i) / (upper_i - lower_i))^2.

    H is Liegeois' joint-limit cost. Following it moves each joint towards the middle of its range
    [rad^-1 units of H].
    """
    span = upper - lower
    return -(q - 0.5 * (upper + lower)) / (q.size * span * span)


def solve_pinv(
    J: np.ndarray,
    xd: np.ndarray,
    *,
    q: np.ndarray | None = None,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
    b: np.ndarray | None = None,
    nullspace_gain: float = 1.0,
    rcond: float = 1e-6,
    svd=None,
) -> IKResult:
    """Pseudoinverse with null-space term qd = J+ xd + (I - J+ J) k b (4.12-4.13).

    b defaults to the joint-limit objective `joint_limit_gradient(q, lower,
    upper)` when q and limits are given. J+ is built from the SVD, singular
    values below rcond * s_max treated as zero; for this 6-joint arm the null
    space is empty except at (numerical) singularities, where b moves the arm
    along the self-motion directions only.
    """
    svd = svd or jacobian_svd(J)
    _, s, vt = svd
    if s[-1] > rcond * s[0]:  # full rank: J+ = J^-1, empty null space
        res = make_result(_filtered(svd, xd, 1.0 / s), s)
        if res.condition > NEAR_SINGULAR_CONDITION:
            res.reason = Reason.NEAR_SINGULAR
        return res
    keep = s > rcond * s[0]
    inv = np.where(keep, 1.0 / np.where(keep, s, 1.0), 0.0)
    qd = _filtered(svd, xd, inv)
    if b is None and q is not None and lower is not None and upper is not None:
        b = joint_limit_gradient(q, lower, upper)
    if b is not None and nullspace_gain != 0.0:
        null = vt[~keep]
        qd = qd + nullspace_gain * (null.T @ (null @ b))
    return make_result(qd, s, reason=Reason.SINGULAR)


def solve_transpose(J: np.ndarray, xd: np.ndarray, *, gain: float = 0.0, svd=None) -> IKResult:
    """Jacobian transpose qd = alpha J^T xd.

    gain > 0: fixed alpha [1/(unit of J)^2]; gain = 0: the step that minimises
    ||xd - J qd|| along J^T xd, alpha = <xd, J J^T xd> / ||J J^T xd||^2 (Buss & Kim).
    """
    svd = svd or jacobian_svd(J)
    g = J.T @ xd
    if gain > 0.0:
        alpha = gain
    else:
        jg = J @ g
        den = float(jg @ jg)
        alpha = float(xd @ jg) / den if den > 0.0 else 0.0
    return make_result(alpha * g, svd[1], extra={'alpha': alpha})


def solve_dls(J: np.ndarray, xd: np.ndarray, *, damping: float = 0.01, svd=None) -> IKResult:
    """Damped least squares qd = J^T (J J^T + lambda^2 I)^-1 xd (4.16), lambda = damping.

    Computed as V diag(s / (s^2 + lambda^2)) U^T xd; equals the pseudoinverse at lambda = 0
    (then J must be regular).
    """
    svd = svd or jacobian_svd(J)
    s = svd[1]
    lam2 = damping * damping
    if lam2 == 0.0 and not s[-1] > 0.0:
        return make_result(np.zeros(J.shape[1]), s, reason=Reason.SINGULAR)
    return make_result(_filtered(svd, xd, s / (s * s + lam2)), s, damping=damping)


def adaptive_damping(sigma_min: float, epsilon: float, damping_max: float) -> float:
    """Return lambda = damping_max sqrt(1 - (sigma_min/epsilon)^2) for sigma_min < epsilon, else 0.

    Nakamura, Chiaverini.
    """
    if sigma_min >= epsilon:
        return 0.0
    r = sigma_min / epsilon
    return damping_max * float(np.sqrt(1.0 - r * r))


def solve_adaptive_dls(
    J: np.ndarray, xd: np.ndarray, *, epsilon: float = 0.05, damping_max: float = 0.1, svd=None
) -> IKResult:
    """DLS whose damping grows only near singularities (`adaptive_damping` on s_min)."""
    svd = svd or jacobian_svd(J)
    lam = adaptive_damping(float(svd[1][-1]), epsilon, damping_max)
    res = solve_dls(J, xd, damping=lam, svd=svd)
    if lam > 0.0:
        res.reason = Reason.DAMPED
    return res


#: Method names accepted by `RateIK` and the dls_ik node.
METHODS = ('inverse', 'pinv', 'transpose', 'dls', 'adaptive_dls')
