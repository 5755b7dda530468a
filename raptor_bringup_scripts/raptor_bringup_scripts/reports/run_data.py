"""A recorded run read into time series: `load_run`, `last_status_values` (no rclpy).

Topics are found by type and name unless given; times are in s from the first message. Messages
are decoded with mcap_ros2; truncated files are read up to their last intact chunk.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from raptor_bringup_scripts.reports.run_checks import (
    writer_fault_failures,
)
from raptor_description.bag_reader import BagSource, open_bag, SplitBagSource
from raptor_description.config import ArmConfig
from raptor_description.joint_order import joint_vector
from raptor_description.ros.stamps import to_ns
from raptor_description.ros.vectors import six
from raptor_description.urdf_gen import TOOL_FRAME

JOINT_STATE = 'sensor_msgs/msg/JointState'


TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'


MULTI_ARRAY = 'std_msgs/msg/Float64MultiArray'


TWIST = 'geometry_msgs/msg/TwistStamped'


DIAGNOSTICS = 'diagnostic_msgs/msg/DiagnosticArray'


FLOAT64 = 'std_msgs/msg/Float64'


@dataclass
class Series:
    """Samples of one quantity: times [s] (common origin) and values [N, k]."""

    t: np.ndarray
    values: np.ndarray


@dataclass
class RunData:
    """What the report needs from one recording (times in s from the first message)."""

    measured_q: Series
    measured_qd: Series
    measured_effort: Series
    desired_q: Series | None
    desired_qd: Series | None
    effort_cmd: Series | None
    twist: Series | None
    twist_in_tool_frame: np.ndarray | None
    loop_samples: dict[str, list[tuple[float, dict[str, str]]]]
    log_times: dict[str, np.ndarray]
    clearance: Clearance | None
    uses_stamps: bool
    duration: float
    warning: str
    jaw: Series | None = None  # opening [m] (values [N, 1]) from joint_states
    gripper_cmd: Series | None = None  # -1 close .. +1 open (values [N, 1])
    writer_faults: tuple[str, ...] = ()  # failures: one-writer faults the nodes reported


@dataclass
class Clearance:
    """dls_ik's keep_out_clearance.

    Times [s], closest distance [m], its pair, whether the keep-out stage slowed the arm, and the
    margin and slow-down distance [m].
    """

    t: np.ndarray
    distance: np.ndarray
    pairs: list[str]
    limited: np.ndarray
    margin: float
    slowdown: float


def _clearance(
    messages: list[tuple[int, object]], uses_stamps: bool, shift: int
) -> Clearance | None:
    """Return the keep-out series of the DiagnosticArray messages of keep_out_clearance.

    Times are absolute [ns].
    """
    t, d, pairs, limited, margin, slowdown = [], [], [], [], float('nan'), float('nan')
    for log_t, msg in messages:
        for status in msg.status:
            v = {kv.key: kv.value for kv in status.values}
            if 'distance' not in v or v['distance'] == 'inf':
                continue
            t.append(
                to_ns(msg.header.stamp)
                if uses_stamps and to_ns(msg.header.stamp)
                else log_t + shift
            )
            d.append(float(v['distance']))
            pairs.append(f'{v.get("link", "?")} - {v.get("obstacle", "?")}')
            limited.append(v.get('limited') == 'true')
            margin, slowdown = (
                float(v.get('safety_margin', 'nan')),
                float(v.get('slowdown_distance', 'nan')),
            )
    if not t:
        return None
    order = np.argsort(np.asarray(t, dtype=np.int64), kind='stable')
    return Clearance(
        np.asarray(t, dtype=np.int64)[order],
        np.asarray(d)[order],
        [pairs[i] for i in order],
        np.asarray(limited, dtype=bool)[order],
        margin,
        slowdown,
    )


def _find(
    source: BagSource | SplitBagSource, type_name: str, suffix: str, given: str | None
) -> str | None:
    if given:
        if given not in source.topics:
            raise ValueError(f'topic {given} is not in {source.path}')
        return given
    candidates = sorted(
        n for n, t in source.topics.items() if t.type == type_name and t.message_count
    )
    # The actuator topic itself, not a source's of the same last name (teleop/joint_setpoint).
    preferred = sorted(
        (n for n in candidates if n.endswith(suffix)), key=lambda n: (n.count('/'), n)
    )
    return (preferred or candidates or [None])[0]


def load_run(
    path: str | Path,
    cfg: ArmConfig,
    joint_states: str | None = None,
    setpoint: str | None = None,
    effort_cmd: str | None = None,
    twist: str | None = None,
) -> RunData:
    """Decode and align the run's topics (see the module docstring)."""
    source = open_bag(path)
    names = cfg.joints.names
    js_topic = _find(source, JOINT_STATE, 'joint_states', joint_states)
    if js_topic is None:
        raise ValueError(f'{path}: no sensor_msgs/msg/JointState messages')
    sp_topic = _find(source, TRAJECTORY, 'joint_setpoint', setpoint)
    ec_topic = _find(source, MULTI_ARRAY, 'effort_cmd', effort_cmd)
    tw_topic = _find(source, TWIST, 'twist_cmd', twist)

    js = source.decoded(js_topic)
    sp = source.decoded(sp_topic) if sp_topic else []
    uses_stamps = all(to_ns(m.header.stamp) for _, m in js)
    js_t = np.array([to_ns(m.header.stamp) if uses_stamps else t for t, m in js], dtype=np.int64)
    # Messages without a stamp are placed by log time relative to joint_states' log times.
    shift = (js_t[0] - js[0][0]) if uses_stamps else 0

    def vec(msg, field: str) -> np.ndarray:
        values = list(getattr(msg, field))
        if not values:
            return np.full(len(names), np.nan)
        return joint_vector(names, msg.name, values, field, finite=False)

    q = np.array([vec(m, 'position') for _, m in js])
    qd = np.array([vec(m, 'velocity') for _, m in js])
    eff = np.array([vec(m, 'effort') for _, m in js])

    sp_t, sp_q, sp_qd = [], [], []
    for log_t, m in sp:
        # Stamp zero: the trajectory starts on receipt. One point is the desired state from its
        # receipt on (smc_controller's rule), whatever its time_from_start; several points are
        # a trajectory, each point at base + time_from_start.
        base = to_ns(m.header.stamp) if uses_stamps and to_ns(m.header.stamp) else log_t + shift
        for p in m.points:
            offset = to_ns(p.time_from_start)
            sp_t.append(base + (offset if len(m.points) > 1 else 0))
            sp_q.append(
                joint_vector(names, list(m.joint_names), np.asarray(p.positions, dtype=float))
            )
            sp_qd.append(
                joint_vector(names, list(m.joint_names), np.asarray(p.velocities, dtype=float))
                if len(p.velocities)
                else np.zeros(len(names))
            )
    origin = int(min(js_t.min(), min(sp_t, default=js_t.min())))

    def series(t: list[int] | np.ndarray, v: list | np.ndarray) -> Series:
        order = np.argsort(np.asarray(t), kind='stable')
        return Series(
            (np.asarray(t, dtype=np.int64)[order] - origin) / 1e9,
            np.asarray(v, dtype=float)[order],
        )

    effort_series = None
    if ec_topic:
        ec = source.decoded(ec_topic)
        effort_series = series([t + shift for t, _ in ec], [list(m.data) for _, m in ec])
    twist_series, twist_tool = None, None
    if tw_topic:
        tw = source.decoded(tw_topic)
        tw_t = [
            to_ns(m.header.stamp) if uses_stamps and to_ns(m.header.stamp) else t + shift
            for t, m in tw
        ]
        twist_series = series(tw_t, [six(m.twist.linear, m.twist.angular) for _, m in tw])
        order = np.argsort(tw_t, kind='stable')
        twist_tool = np.array([m.header.frame_id == TOOL_FRAME for _, m in tw], dtype=bool)[order]
    log_times = {
        name: np.array([m.log_time_ns for m in source.messages([name])], dtype=np.int64)
        for name, info in source.topics.items()
        if info.message_count
    }
    all_t = np.concatenate([v for v in log_times.values() if len(v)])
    diag_topic = _find(source, DIAGNOSTICS, '/diagnostics', None)
    diagnostics = source.decoded(diag_topic) if diag_topic else []
    loops = _loop_samples(diagnostics, int(all_t.min()))
    writer_faults = writer_fault_failures(
        [(s.name, {kv.key: kv.value for kv in s.values}) for _, m in diagnostics for s in m.status]
    )
    ko_topics = sorted(
        n
        for n, info in source.topics.items()
        if n.endswith('keep_out_clearance') and info.type == DIAGNOSTICS and info.message_count
    )
    clearance = _clearance(source.decoded(ko_topics[0]), uses_stamps, shift) if ko_topics else None
    if clearance is not None:
        clearance.t = (clearance.t - origin) / 1e9
    jaw_t = [t for t, (_, m) in zip(js_t, js) if cfg.jaw.name in m.name]
    jaw = (
        series(
            jaw_t,
            [
                [joint_vector((cfg.jaw.name,), m.name, m.position, 'position', finite=False)[0]]
                for _, m in js
                if cfg.jaw.name in m.name
            ],
        )
        if jaw_t
        else None
    )
    gc_topic = _find(source, FLOAT64, 'gripper_cmd', None)
    gc = (
        [(t, m) for t, m in source.decoded(gc_topic)]
        if gc_topic and gc_topic.endswith('gripper_cmd')
        else []
    )
    gripper = series([t + shift for t, _ in gc], [[m.data] for _, m in gc]) if gc else None
    return RunData(
        series(js_t, q),
        series(js_t, qd),
        series(js_t, eff),
        series(sp_t, sp_q) if sp_t else None,
        series(sp_t, sp_qd) if sp_t else None,
        effort_series,
        twist_series,
        twist_tool,
        loops,
        log_times,
        clearance,
        uses_stamps,
        float((all_t.max() - all_t.min()) / 1e9),
        source.warning,
        jaw,
        gripper,
        tuple(writer_faults),
    )


def _loop_samples(
    diagnostics: list[tuple[int, object]], origin_ns: int
) -> dict[str, list[tuple[float, dict]]]:
    """Per reporting node (last name part): (log time [s] from origin, key/values) per report."""
    out: dict[str, list[tuple[float, dict]]] = {}
    for log_t, msg in diagnostics:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if 'loop_rate_hz' in values:
                out.setdefault(status.name.rsplit('/', 1)[-1], []).append(
                    ((log_t - origin_ns) / 1e9, values)
                )
    return out


def first_log_time(run: RunData, suffixes: tuple[str, ...]) -> float:
    """Return the log time [s from the first message] of the first message on a `suffixes` topic.

    The topic is the first one ending with one of `suffixes` that has messages; 0 if none.
    """
    origin = min(int(v.min()) for v in run.log_times.values() if len(v))
    for suffix in suffixes:
        for name, times in sorted(run.log_times.items()):
            if name.endswith(suffix) and len(times):
                return float((int(times.min()) - origin) / 1e9)
    return 0.0


def last_status_values(mcap: str | Path, name_suffix: str) -> dict[str, str]:
    """Return the key/values of the last /diagnostics status whose name ends with `name_suffix`.

    {} if there is none. The run is read as `load_run` reads it (a killed recorder's file too).
    """
    source = open_bag(mcap)
    values: dict[str, str] = {}
    if '/diagnostics' not in source.topics:
        return values
    for _, msg in source.decoded('/diagnostics'):
        for status in msg.status:
            if status.name.endswith(name_suffix):
                values = {kv.key: kv.value for kv in status.values}
    return values
