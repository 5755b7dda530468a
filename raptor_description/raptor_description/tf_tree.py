"""The arm's transform tree from joint angles (pure numpy), for /tf and the offline tools.

The tree is the one of raptor_description/urdf/raptor.urdf: raptor_base ->
raptor_link1 .. raptor_link6 -> raptor_tool. URDF joint i has the origin
Tz(d) Tx(a) Rx(alpha) of DH row i-1 (identity for joint 1) and turns about its
z axis by q_i; the fixed tool joint carries DH row 6's fixed part; the jaw's link slides
along the tool x axis by the opening. So composing
the transforms gives the DH frames, and T(base->tool) equals `dh_fk(q)`.
Also: a rate gate on event times.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from raptor_description.config import ArmConfig
from raptor_description.dh import dh_fixed, rot_z
from raptor_description.urdf_gen import BASE_FRAME, jaw_link, TOOL_FRAME


@dataclass(frozen=True)
class FrameTransform:
    """parent -> child: translation [m] and unit quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


def quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    """Return the unit quaternion (x, y, z, w) of a 3x3 rotation matrix (w >= 0)."""
    m = r
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = (0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s)
    v = np.array(q, dtype=float)
    v /= np.linalg.norm(v)
    if v[3] < 0.0:
        v = -v
    return (float(v[0]), float(v[1]), float(v[2]), float(v[3]))


def _frame(parent: str, child: str, t: np.ndarray) -> FrameTransform:
    return FrameTransform(
        parent, child, (float(t[0, 3]), float(t[1, 3]), float(t[2, 3])), quaternion(t[:3, :3])
    )


def link_transforms(cfg: ArmConfig, q: np.ndarray) -> list[FrameTransform]:
    """Return the 7 URDF joint transforms (6 revolute + tool) at joint angles q [rad]."""
    q = np.asarray(q, dtype=float)
    if q.shape != (len(cfg.links),) or not np.all(np.isfinite(q)):
        raise ValueError(f'q: expected {len(cfg.links)} finite joint angles, got {q!r}')
    out = []
    parent, origin = BASE_FRAME, np.eye(4)
    for link, qi in zip(cfg.links, q):
        out.append(_frame(parent, link.name, origin @ rot_z(float(qi))))
        parent, origin = link.name, dh_fixed(link.dh)
    out.append(_frame(parent, TOOL_FRAME, origin))
    return out


def jaw_transform(cfg: ArmConfig, opening: float) -> FrameTransform:
    """raptor_tool -> the jaw's link at `opening` [m] (the URDF's prismatic joint, tool x axis)."""
    if not math.isfinite(opening):
        raise ValueError(f'jaw opening: expected a finite number of metres, got {opening!r}')
    return FrameTransform(
        TOOL_FRAME, jaw_link(cfg), (float(opening), 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)
    )


def compose(transforms: list[FrameTransform]) -> np.ndarray:
    """4x4 product of a chain of transforms (first parent -> last child)."""
    t = np.eye(4)
    for f in transforms:
        x, y, z, w = f.rotation
        r = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        step = np.eye(4)
        step[:3, :3] = r
        step[:3, 3] = f.translation
        t = t @ step
    return t


class RateGate:
    """Passes at most one event per `period` [s] of event time; period 0 passes every event.

    Event times are the joint_states stamps [ns]; a time earlier than the last passed one
    (a restarted source, a replayed bag) passes and restarts the gate.
    """

    def __init__(self, period: float) -> None:
        if not period >= 0.0:
            raise ValueError(f'period: {period} is not a non-negative number of seconds')
        self._period_ns = int(round(period * 1e9))
        self._last_ns: int | None = None

    def due(self, t_ns: int) -> bool:
        """Return True when an event at t_ns [ns] passes (and is then the last passed one)."""
        last = self._last_ns
        if last is not None and last <= t_ns < last + self._period_ns:
            return False
        self._last_ns = t_ns
        return True
