"""The report's section on the arm's load on the vehicle: base_wrench over the run.

`base_wrench_section(source, out)` reads the recorded geometry_msgs/WrenchStamped topic whose
name ends in `base_wrench` (the force and moment ON the vehicle at the mount, raptor_base axes),
draws `base_wrench.png` (force and moment components over time) into `out` (None: no figure)
and returns its metrics: samples, rate, the largest force and moment magnitudes and when, the
mean over the run, and the peak-to-peak of each component (what the vehicle's station keeping
has to absorb). No base_wrench recorded: ({}, []).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

from raptor_description.ros.stamps import to_ns
from raptor_description.ros.vectors import six

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (after selecting the Agg backend)

WRENCH = 'geometry_msgs/msg/WrenchStamped'


def load_wrenches(source) -> tuple[np.ndarray, np.ndarray, str] | None:
    """Return (times [s] from the first, [N, 6] force then moment, frame), or None."""
    topics = sorted(
        n
        for n, info in source.topics.items()
        if n.endswith('base_wrench') and info.type == WRENCH and info.message_count
    )
    if not topics:
        return None
    msgs = source.decoded(topics[0])
    t = np.array([to_ns(m.header.stamp) or log_t for log_t, m in msgs], dtype=np.int64)
    w = np.array([six(m.wrench.force, m.wrench.torque) for _, m in msgs])
    order = np.argsort(t, kind='stable')
    return (t[order] - t[order][0]) / 1e9, w[order], msgs[0][1].header.frame_id


def base_wrench_section(source, out: Path | None) -> tuple[dict, list[Path]]:
    """Metrics (key `base_wrench`) and figures of the recorded base_wrench."""
    got = load_wrenches(source)
    if got is None:
        return {}, []
    t, w, frame = got
    force, moment = np.linalg.norm(w[:, :3], axis=1), np.linalg.norm(w[:, 3:], axis=1)
    span = t[-1] - t[0]
    metrics = {
        'base_wrench': {
            'frame': frame,
            'samples': len(t),
            'rate_hz': round((len(t) - 1) / span, 1) if span > 0 else None,
            'max_force_n': round(float(force.max()), 1),
            'max_force_at_s': round(float(t[force.argmax()]), 2),
            'max_moment_nm': round(float(moment.max()), 1),
            'max_moment_at_s': round(float(t[moment.argmax()]), 2),
            'mean': np.round(w.mean(axis=0), 1).tolist(),
            'peak_to_peak': np.round(np.ptp(w, axis=0), 1).tolist(),
        }
    }
    if out is None:
        return metrics, []
    path = out / 'base_wrench.png'
    fig, (ax_f, ax_m) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for k, axis in enumerate('xyz'):
        ax_f.plot(t, w[:, k], lw=1.0, label=f'F{axis}')
        ax_m.plot(t, w[:, 3 + k], lw=1.0, label=f'M{axis}')
    ax_f.set_ylabel('force [N]')
    ax_m.set_ylabel('moment [N m]')
    ax_m.set_xlabel('t [s]')
    ax_f.set_title(f'The arm on the vehicle at its mount (base_wrench, {frame} axes)')
    for ax in (ax_f, ax_m):
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return metrics, [path]


def base_wrench_summary(metrics: dict) -> list[str]:
    """Return the summary line of the section (none without base_wrench)."""
    b = metrics.get('base_wrench')
    if not b:
        return []
    return [
        f'base wrench: {b["samples"]} samples at {b["rate_hz"]} Hz; largest force '
        f'{b["max_force_n"]:.0f} N at {b["max_force_at_s"]:.1f} s, moment '
        f'{b["max_moment_nm"]:.0f} N m at {b["max_moment_at_s"]:.1f} s; peak-to-peak F '
        f'{b["peak_to_peak"][:3]} N, M {b["peak_to_peak"][3:]} N m'
    ]
