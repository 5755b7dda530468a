"""The one acceptor of trajectory_msgs/JointTrajectory for every node that takes one (pure).

`check_trajectory(rules, names, points)` reads a trajectory's points (objects with `positions`,
`velocities`, `accelerations`, `effort` sequences and a `time_from_start` with `sec`/`nanosec`
or in seconds: a JointTrajectoryPoint, or any look-alike) into arrays in the arm's joint order,
or raises `Rejected` with a code and a reason. Sizes are capped before any per-element work.
The rules:

- joint_trajectory_controller's (ros2_controllers, Jazzy `validate_trajectory_msg`): joint names
  given and known (`unknown_joints` 'reject'; 'ignore' picks the arm's joints by name and drops
  the others, as a consumer of a shared topic does), every arm joint present unless
  `allow_partial` (then the missing ones are NaN in `q` for the caller to fill), at least one
  point, `positions` of every point sized as the names, `velocities` / `accelerations` empty or
  sized, no `effort` values, time_from_start strictly increasing, the last point at rest
  (|velocity| <= float32 epsilon) unless `allow_moving_end`;
- ours: no name twice, no NaN/Inf, time_from_start >= 0, velocities in every point or none
  (accelerations likewise, and only with velocities), every point within the joint position
  limits, the velocity limits and the acceleration limit (`Limits`, from raptor.yaml), at most
  `max_points` points and MAX_NAMES names, and exactly one point when `one_point`.
Codes: INVALID_JOINTS (names), INVALID_GOAL (everything else), as FollowJointTrajectory's result.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from raptor_description.config import ArmConfig
from raptor_description.ros.stamps import to_s

#: Most points of one trajectory (issue 29: 10^5 points blocked a controller for 5.5 s).
MAX_POINTS = 10_000
#: Most joint names of one trajectory (and so values per point field).
MAX_NAMES = 64
#: JTC's test for a non-zero final velocity: std::numeric_limits<float>::epsilon().
FLOAT_EPSILON = float(np.finfo(np.float32).eps)

INVALID_GOAL = 'INVALID_GOAL'
INVALID_JOINTS = 'INVALID_JOINTS'


class Rejected(ValueError):
    """A trajectory refused: `code` (INVALID_GOAL, INVALID_JOINTS) and the reason (str)."""

    def __init__(self, code: str, reason: str) -> None:
        super().__init__(reason)
        self.code = code
        self.reason = reason


@dataclass(frozen=True)
class Limits:
    """Joint limits: positions [rad], speeds [rad/s] per joint, one acceleration [rad/s^2]."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: float

    @classmethod
    def of_arm(cls, cfg: ArmConfig, acceleration: float) -> Limits:
        """Return raptor.yaml's position and velocity limits with the given acceleration bound."""
        j = cfg.joints
        return cls(
            np.array(j.position_lower, float),
            np.array(j.position_upper, float),
            np.array(j.velocity, float),
            float(acceleration),
        )


@dataclass(frozen=True)
class Rules:
    """How strict an acceptor is (module docstring); joint names in the arm's order."""

    joint_names: tuple[str, ...]
    limits: Limits
    unknown_joints: str = 'reject'
    allow_partial: bool = False
    allow_moving_end: bool = False
    one_point: bool = False
    max_points: int = MAX_POINTS


@dataclass(frozen=True)
class Trajectory:
    """An accepted trajectory in the arm's joint order.

    times [P] s from its start; q [P, n] rad (NaN for joints a partial one does not give);
    qd, qdd [P, n] or None when its points carry none; given [n] bool: the joints it names.
    """

    times: np.ndarray
    q: np.ndarray
    qd: np.ndarray | None
    qdd: np.ndarray | None
    given: np.ndarray


def _field(
    point: Any, name: str, i: int, n_names: int, optional: bool, order: list[int | None]
) -> np.ndarray | None:
    """Return a point's field in arm order (NaN where not given); None: optional, empty."""
    values = getattr(point, name)
    if len(values) == 0 and optional:
        return None
    if len(values) != n_names:
        raise Rejected(
            INVALID_GOAL,
            f'points[{i}].{name}: {len(values)} values for {n_names} joint names',
        )
    row = np.asarray(values, dtype=float)
    out = np.full(len(order), np.nan)
    for k, src in enumerate(order):
        if src is not None:
            out[k] = row[src]
    if not np.all(np.isfinite(row[[s for s in order if s is not None]])):
        raise Rejected(INVALID_GOAL, f'points[{i}].{name}: NaN or Inf in {row.tolist()}')
    return out


def _order(rules: Rules, names: Sequence[str]) -> list[int | None]:
    """Index into `names` of each arm joint (None: not given); Rejected for bad names."""
    if len(names) > MAX_NAMES:
        raise Rejected(INVALID_JOINTS, f'{len(names)} joint names (at most {MAX_NAMES})')
    if not names:
        raise Rejected(INVALID_JOINTS, 'no joint names')
    index: dict[str, int] = {}
    for i, n in enumerate(names):
        if n in index:
            raise Rejected(INVALID_JOINTS, f'joint {n!r} named twice')
        index[n] = i
    unknown = [n for n in names if n not in rules.joint_names]
    if unknown and rules.unknown_joints == 'reject':
        raise Rejected(
            INVALID_JOINTS,
            f'unknown joints {unknown} (the arm has {list(rules.joint_names)})',
        )
    missing = [j for j in rules.joint_names if j not in index]
    if missing and (not rules.allow_partial or len(missing) == len(rules.joint_names)):
        raise Rejected(INVALID_JOINTS, f'joints missing: {missing} (got {list(names)})')
    return [index.get(j) for j in rules.joint_names]


def check_trajectory(rules: Rules, names: Sequence[str], points: Sequence[Any]) -> Trajectory:
    """Return the accepted trajectory, or raise Rejected (module docstring)."""
    n_points = len(points)
    if n_points > rules.max_points:
        raise Rejected(INVALID_GOAL, f'{n_points} points (at most {rules.max_points})')
    order = _order(rules, names)
    if n_points == 0:
        raise Rejected(INVALID_GOAL, 'no points')
    if rules.one_point and n_points != 1:
        raise Rejected(INVALID_GOAL, f'expected 1 trajectory point, got {n_points}')
    n_names = len(names)
    times = np.empty(n_points)
    q = np.empty((n_points, len(order)))
    qd: list[np.ndarray | None] = []
    qdd: list[np.ndarray | None] = []
    for i, p in enumerate(points):
        if len(p.effort):
            raise Rejected(
                INVALID_GOAL,
                f'points[{i}].effort: effort values are not accepted (the arm takes positions, '
                'velocities and accelerations)',
            )
        t = p.time_from_start
        times[i] = float(t) if isinstance(t, (int, float)) else to_s(t)
        q[i] = _field(p, 'positions', i, n_names, False, order)
        qd.append(_field(p, 'velocities', i, n_names, True, order))
        qdd.append(_field(p, 'accelerations', i, n_names, True, order))
    if times[0] < 0.0:
        raise Rejected(INVALID_GOAL, f'points[0].time_from_start {times[0]:g} s is negative')
    bad = np.nonzero(np.diff(times) <= 0.0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise Rejected(
            INVALID_GOAL,
            f'time_from_start not strictly increasing: points[{i - 1}] {times[i - 1]:g} s, '
            f'points[{i}] {times[i]:g} s',
        )
    qd_arr = _stack(qd, 'velocities')
    qdd_arr = _stack(qdd, 'accelerations')
    if qdd_arr is not None and qd_arr is None:
        # JTC samples such a trajectory as zeros (no branch of its interpolation takes it).
        raise Rejected(INVALID_GOAL, 'accelerations without velocities')
    given = np.array([s is not None for s in order])
    _check_limits(rules, q, qd_arr, qdd_arr, given)
    if not rules.allow_moving_end and qd_arr is not None:
        moving = np.nonzero(np.abs(qd_arr[-1][given]) > FLOAT_EPSILON)[0]
        if moving.size:
            j = int(np.nonzero(given)[0][moving[0]])
            raise Rejected(
                INVALID_GOAL,
                f'the last point is not at rest: {rules.joint_names[j]} at '
                f'{qd_arr[-1][j]:.6g} rad/s',
            )
    return Trajectory(times, q, qd_arr, qdd_arr, given)


def _stack(rows: list[np.ndarray | None], name: str) -> np.ndarray | None:
    """All rows, or None when no point has the field; Rejected when only some have it."""
    present = [r is not None for r in rows]
    if not any(present):
        return None
    if not all(present):
        i = present.index(False)
        raise Rejected(INVALID_GOAL, f'points[{i}].{name}: empty while other points give {name}')
    return np.array(rows)


def _check_limits(
    rules: Rules, q: np.ndarray, qd: np.ndarray | None, qdd: np.ndarray | None, given: np.ndarray
) -> None:
    lim = rules.limits
    names = rules.joint_names
    with np.errstate(invalid='ignore'):
        out = (q < lim.lower) | (q > lim.upper)
    out &= given
    if out.any():
        i, j = (int(x[0]) for x in np.nonzero(out))
        raise Rejected(
            INVALID_GOAL,
            f'points[{i}].positions: {names[j]} = {q[i, j]:.4f} rad outside its limits '
            f'[{lim.lower[j]:g}, {lim.upper[j]:g}]',
        )
    _check_rate(qd, lim.velocity, given, names, 'velocities', 'rad/s')
    _check_rate(qdd, lim.acceleration, given, names, 'accelerations', 'rad/s^2')


def _check_rate(
    values: np.ndarray | None,
    limit: np.ndarray | float,
    given: np.ndarray,
    names: Sequence[str],
    name: str,
    unit: str,
) -> None:
    """Rejected at the first point and joint where |value| passes `limit` (per joint, or one)."""
    if values is None:
        return
    bound = np.broadcast_to(np.asarray(limit, float), values.shape[1:])
    over = (np.abs(values) > bound * (1.0 + 1e-9)) & given
    if over.any():
        i, j = (int(x[0]) for x in np.nonzero(over))
        raise Rejected(
            INVALID_GOAL,
            f'points[{i}].{name}: {names[j]} at {values[i, j]:.4f} {unit} beyond its limit '
            f'{bound[j]:g} {unit}',
        )
