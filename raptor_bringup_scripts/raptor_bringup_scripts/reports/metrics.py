"""The report's metrics of a run: tracking, timing, the tool's path, speeds, the jaw, keep-out."""

from __future__ import annotations

import numpy as np

from raptor_bringup_scripts.reports.run_checks import (
    commanded_path,
    loop_reports,
    measured_path,
    motion_problem,
    tracking_problem,
)
from raptor_bringup_scripts.reports.run_data import (
    Clearance,
    first_log_time,
    RunData,
    Series,
)
from raptor_bringup_scripts.reports.safety_checks import (
    peak_speeds,
    sample_speeds,
    velocity_failures,
)
from raptor_description.config import ArmConfig
from raptor_description.dh import dh_fk

JAW_MIN_TRAVEL = 1e-3  # [m] a commanded jaw that moved less did not do its job


def interpolate_at(desired: Series, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Desired values linearly interpolated at times t, and the mask of t inside its span."""
    inside = (t >= desired.t[0]) & (t <= desired.t[-1])
    out = np.column_stack(
        [np.interp(t, desired.t, desired.values[:, j]) for j in range(desired.values.shape[1])]
    )
    return out, inside


def topic_timing(log_ns: np.ndarray) -> dict[str, float]:
    """Rate [Hz], mean period and jitter (std, p99 |period - median|) [ms] of log times [ns]."""
    if len(log_ns) < 2:
        return {'count': int(len(log_ns))}
    periods = np.diff(np.sort(log_ns)) / 1e6
    span = (log_ns.max() - log_ns.min()) / 1e9
    return {
        'count': int(len(log_ns)),
        'rate_hz': float((len(log_ns) - 1) / span) if span > 0 else float('inf'),
        'period_mean_ms': float(periods.mean()),
        'period_std_ms': float(periods.std()),
        'jitter_p99_ms': float(np.percentile(np.abs(periods - np.median(periods)), 99)),
    }


def ee_poses(cfg: ArmConfig, q: np.ndarray) -> np.ndarray:
    """Tool poses [N, 4, 4] by DH forward kinematics of joint angles [N, 6]."""
    return np.array([dh_fk(cfg, qi) for qi in q]).reshape(-1, 4, 4)


def ee_positions(cfg: ArmConfig, q: np.ndarray) -> np.ndarray:
    """Tool positions [N, 3] by DH forward kinematics of joint angles [N, 6]."""
    return ee_poses(cfg, q)[:, :3, 3]


def twist_path(twist: Series, start: np.ndarray) -> np.ndarray:
    """Positions [N, 3] integrating the commanded linear velocity (trapezoid) from `start`."""
    v = twist.values[:, :3]
    steps = 0.5 * (v[1:] + v[:-1]) * np.diff(twist.t)[:, None]
    return start + np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])


def rms_of_finite(x: np.ndarray) -> float | None:
    """RMS over the finite samples; None when there are none (joint states without velocities)."""
    finite = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(finite**2))) if len(finite) else None


def joint_speed(
    t: np.ndarray, q: np.ndarray, qd: np.ndarray, limit: np.ndarray, names: tuple[str, ...]
) -> dict:
    """Measured joint speeds (sample times t [s]) against the velocity limits [rad/s].

    The worst fraction of its limit per joint and the samples with any joint over its limit,
    from the speeds the run check judges (`safety_checks.sample_speeds`: position-only joint
    states, a driver's telemetry, over a window, not between jittered stamps).
    """
    if len(t) < 2:
        return {
            'fraction_of_limit': {},
            'worst_joint': None,
            'worst_fraction': None,
            'samples_over_limit': 0,
        }
    fraction = np.nan_to_num(sample_speeds(t, q, qd), nan=0.0) / limit
    worst = np.max(fraction, axis=0)
    j = int(np.nanargmax(worst))
    return {
        'fraction_of_limit': {n: float(worst[i]) for i, n in enumerate(names)},
        'worst_joint': names[j],
        'worst_fraction': float(worst[j]),
        'samples_over_limit': int(np.sum(np.any(fraction > 1.0, axis=1))),
    }


def compute_metrics(
    run: RunData,
    cfg: ArmConfig,
    expect_motion: float | None = None,
    max_tracking_rms: float | None = None,
) -> tuple[dict, dict]:
    """metrics.json content and the arrays the plots use.

    `outcome.failures` lists why the run did not do its job: a loop node below 80 % of its
    rate for more than 1 s, (with `expect_motion` F) a tool path below F of the command, and
    (with `max_tracking_rms` [rad], judged only when every loop kept its rate) a joint whose RMS
    tracking error is above it.
    """
    names = cfg.joints.names
    t = run.measured_q.t
    metrics: dict = {
        'duration_s': run.duration,
        'time_base': 'header.stamp' if run.uses_stamps else 'log_time',
        'joint_states_samples': int(len(t)),
        'warning': run.warning,
        'topics': {k: topic_timing(v) for k, v in sorted(run.log_times.items())},
    }
    poses = ee_poses(cfg, run.measured_q.values)
    arrays: dict = {'ee_measured': poses[:, :3, 3]}
    failures: list[str] = []
    # Loops are judged while the run is driven: from the first command on (start-up aside).
    first_command = first_log_time(run, ('twist_cmd', 'joint_setpoint'))
    loops = loop_reports(run.loop_samples, run.duration, first_command)
    failures += [p for p in (lp.problem() for lp in loops) if p]
    failures += list(run.writer_faults)
    commanded = (
        commanded_path(run.twist.t, run.twist.values) if run.twist is not None else (0.0, 0.0)
    )
    measured = (
        measured_path(t, poses, run.twist.t, run.twist.values, run.twist_in_tool_frame)
        if run.twist is not None
        else measured_path(t, poses)
    )
    if expect_motion is not None:
        problem = motion_problem(commanded, measured, expect_motion)
        failures += [problem] if problem else []
    metrics['outcome'] = {
        'loops': {
            lp.node: {
                'nominal_hz': lp.nominal_hz,
                'median_hz': lp.median_hz,
                'min_hz': lp.min_hz,
                'worst_period_ms': lp.worst_period_ms,
                'longest_low_s': lp.longest_low_s,
                'reports': lp.reports,
            }
            for lp in loops
        },
        'tool_path': {
            'commanded_m': commanded[0],
            'commanded_rad': commanded[1],
            'measured_m': measured[0],
            'measured_rad': measured[1],
        },
        'expect_motion': expect_motion,
        'max_tracking_rms': max_tracking_rms,
        'failures': failures,
    }
    metrics['joint_speed'] = joint_speed(
        t,
        run.measured_q.values,
        run.measured_qd.values,
        np.asarray(cfg.joints.velocity, dtype=float),
        names,
    )
    peaks = peak_speeds(t, run.measured_q.values, run.measured_qd.values)
    metrics['joint_speed']['peak_rad_s'] = {n: float(v) for n, v in zip(names, peaks)}
    failures += velocity_failures(peaks, cfg.joints.velocity, names)
    if run.desired_q is not None:
        q_d, inside = interpolate_at(run.desired_q, t)
        qd_d, _ = interpolate_at(run.desired_qd, t)
        err = run.measured_q.values - q_d
        verr = run.measured_qd.values - qd_d
        e, ve = err[inside], verr[inside]
        metrics['tracking_samples'] = int(inside.sum())
        metrics['joints'] = {
            n: {
                'rms_error_rad': float(np.sqrt(np.mean(e[:, j] ** 2))) if len(e) else None,
                'max_error_rad': float(np.max(np.abs(e[:, j]))) if len(e) else None,
                'rms_velocity_error_rad_s': rms_of_finite(ve[:, j]),
            }
            for j, n in enumerate(names)
        }
        ee_d = ee_positions(cfg, q_d)
        dist = np.linalg.norm(arrays['ee_measured'] - ee_d, axis=1)[inside]
        metrics['end_effector'] = {
            'rms_position_error_m': float(np.sqrt(np.mean(dist**2))) if len(dist) else None,
            'max_position_error_m': float(dist.max()) if len(dist) else None,
        }
        arrays.update(q_d=q_d, qd_d=qd_d, err=err, inside=inside, ee_desired=ee_d)
        if max_tracking_rms is not None and not any(lp.problem() for lp in loops):
            rms = {n: v['rms_error_rad'] for n, v in metrics['joints'].items()}
            problem = tracking_problem(rms, max_tracking_rms)
            failures += [problem] if problem else []
    if run.twist is not None and len(run.twist.t) > 1:
        start = arrays['ee_desired'][0] if 'ee_desired' in arrays else arrays['ee_measured'][0]
        arrays['ee_twist'] = twist_path(run.twist, start)
    if run.clearance is not None:
        metrics['keep_out'] = keep_out_metrics(run.clearance)
    if run.jaw is not None or run.gripper_cmd is not None:
        jaw = metrics['jaw'] = jaw_metrics(run.jaw, run.gripper_cmd)
        moves = jaw['open_commands'] + jaw['close_commands']
        if jaw['in_joint_states'] and moves and jaw['travel_m'] < JAW_MIN_TRAVEL:
            failures.append(
                f'the jaw did not move: {moves} gripper_cmd opened or closed it, it travelled '
                f'{jaw["travel_m"] * 1e3:.2f} mm'
            )
    return metrics, arrays


def jaw_metrics(jaw: Series | None, gripper_cmd: Series | None) -> dict:
    """Return the jaw's opening [m] and its gripper_cmd counts.

    The opening: range, start, end, the distance it travelled.
    """
    out: dict = {'in_joint_states': jaw is not None}
    if jaw is not None:
        x = jaw.values[:, 0]
        finite = x[np.isfinite(x)]
        out.update(
            samples=int(len(x)),
            min_opening_m=float(finite.min()) if len(finite) else None,
            max_opening_m=float(finite.max()) if len(finite) else None,
            first_opening_m=float(finite[0]) if len(finite) else None,
            last_opening_m=float(finite[-1]) if len(finite) else None,
            travel_m=float(np.abs(np.diff(finite)).sum()) if len(finite) > 1 else 0.0,
        )
    u = gripper_cmd.values[:, 0] if gripper_cmd is not None else np.zeros(0)
    out.update(
        gripper_cmd_count=int(len(u)),
        open_commands=int(np.sum(u > 0)),
        close_commands=int(np.sum(u < 0)),
        stop_commands=int(np.sum(u == 0)),
    )
    return out


def keep_out_metrics(c: Clearance) -> dict:
    """Return the least keep-out distance [m], when, of which pair, how long the arm was near."""
    k = int(np.argmin(c.distance))
    dt = np.diff(c.t, append=c.t[-1])
    return {
        'samples': int(len(c.t)),
        'min_distance_m': float(c.distance[k]),
        'min_at_s': float(c.t[k]),
        'closest_pair_at_min': c.pairs[k],
        'safety_margin_m': c.margin,
        'slowdown_distance_m': c.slowdown,
        'inside_margin_samples': int(np.sum(c.distance < c.margin)),
        'within_slowdown_s': float(dt[c.distance < c.slowdown].sum()),
        'slowed_s': float(dt[c.limited].sum()),
        'closest_pairs': sorted(set(c.pairs)),
    }
