"""End-to-end latency and loop timing of the live graph (separate processes), as sim.sh runs it.

    .venv/bin/python benchmarks/bench_latency.py [--steps 60] [--executor events|single]
        [--out benchmarks/results/latency.json]

Graph: sim_plant (real time), smc_controller, dls_ik, joy_to_twist and mcap_record, each its own
process in /raptor (ROS_DOMAIN_ID claimed like the tests); this process plays the joystick. The arm
starts from the tether scenario's START_CONFIGURATION, clear of singularities: from the thesis'
stretched qinit dls_ik scales the first rates of an x step down to almost nothing, and the
figure would time the singularity handling instead of the graph.

Latency, Joy -> effort_cmd. The benchmark publishes Joy at 50 Hz with the deadman held. The arm
holds still (zero stick); once the commanded efforts have been steady for 0.3 s (every joint
within `--quiet` N m of their median), one Joy message moves the x stick to +-1 (full scale,
alternating directions so the arm stays near qinit) and stays there for 0.3 s, then zero again.
The latency of a step is the receipt time (in this process) of the first effort_cmd that differs
from the pre-step median by more than `--threshold` N m (10x the quiet band), minus the publish
time of the step's Joy message: at rest nothing else changes the efforts, so the first such
command is caused by the step. The same is recorded for the first twist_cmd with a non-zero
linear x and the first joint_setpoint with a non-zero velocity, which splits the latency per hop.
Both times come from this process's monotonic clock, so no clocks are compared across processes.

Loop timing: joint_states header stamps (plant time), joint_setpoint header stamps (dls_ik clock
at publish) and effort_cmd receipt times (it carries no stamp) over the whole run: mean rate and
the p99 of |period - nominal period|. CPU share of each node: utime + stime from /proc/<pid>/stat
over the measured window, as a fraction of one core. Recorder throughput: the recorder's own
counts (received / written / dropped) for this run, plus benchmarks/results/recorder.json
(bench_recorder.py) for its limit. `--executor single` runs the nodes on rclpy's
SingleThreadedExecutor instead of the EventsExecutor (RAPTOR_EXECUTOR, see ros_node.run_node;
mcap_record is always on the former), for comparison.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from raptor_bringup_scripts.process_group import claim_domain_id
from raptor_bringup_scripts.tether_scenario import START_CONFIGURATION

from bench_common import write_results

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
NODES = ('sim_plant', 'smc_controller', 'dls_ik', 'joy_to_twist', 'mcap_record')
JOY_RATE = 50.0      # Hz, as a gamepad with autorepeat
ENABLE_BUTTON = 4    # raptor_teleop default deadman (LB)
X_AXIS = 1           # raptor_teleop default axis_linear.x


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process [s]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def percentiles(values: list[float], scale: float = 1.0) -> dict:
    """count, p50, p90, p99, max of values times scale."""
    import numpy as np
    if not values:
        return {'count': 0}
    v = np.asarray(values) * scale
    return {'count': int(len(v)), 'p50': float(np.percentile(v, 50)), 'p90': float(np.percentile(v, 90)),
            'p99': float(np.percentile(v, 99)), 'max': float(v.max())}


def timing(times_s: list[float], nominal_period: float) -> dict:
    """Mean rate [Hz] and period error |dt - nominal| percentiles [ms] of event times [s]."""
    import numpy as np
    if len(times_s) < 3:
        return {'count': len(times_s)}
    t = np.sort(np.asarray(times_s))
    periods = np.diff(t)
    return {'count': int(len(t)), 'rate_hz': float((len(t) - 1) / (t[-1] - t[0])),
            'nominal_hz': 1.0 / nominal_period,
            'period_error_ms': percentiles(list(np.abs(periods - nominal_period)), 1e3)}


class Bench:
    """The probe node: plays Joy, listens to twist_cmd, joint_setpoint, effort_cmd, joint_states."""

    def __init__(self) -> None:
        import rclpy
        from geometry_msgs.msg import TwistStamped
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import JointState, Joy
        from std_msgs.msg import Float64MultiArray
        from trajectory_msgs.msg import JointTrajectory
        self.rclpy, self.Joy = rclpy, Joy
        rclpy.init()
        self.node = rclpy.create_node('bench_latency')
        qos = QoSProfile(depth=1000)
        self.joy_pub = self.node.create_publisher(Joy, '/raptor/joy', 10)
        self.efforts: list[tuple[float, list[float]]] = []
        self.twists: list[tuple[float, float]] = []
        self.setpoints: list[tuple[float, float, float]] = []  # receipt, stamp, max |qd|
        self.states: list[float] = []  # stamps
        now = time.monotonic
        self.node.create_subscription(Float64MultiArray, '/raptor/effort_cmd',
                                      lambda m: self.efforts.append((now(), list(m.data))), qos)
        self.node.create_subscription(TwistStamped, '/raptor/twist_cmd',
                                      lambda m: self.twists.append((now(), m.twist.linear.x)), qos)
        self.node.create_subscription(
            JointTrajectory, '/raptor/joint_setpoint',
            lambda m: self.setpoints.append((now(), m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                                             max(abs(v) for v in m.points[0].velocities))), qos)
        self.node.create_subscription(
            JointState, '/raptor/joint_states',
            lambda m: self.states.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9), qos)
        self.stick = 0.0
        self.next_joy = now()

    def spin_for(self, seconds: float) -> None:
        """Spin, publishing Joy at JOY_RATE with the current stick, for `seconds`."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if time.monotonic() >= self.next_joy:
                self.publish_joy()
            self.rclpy.spin_once(self.node, timeout_sec=max(0.0, min(self.next_joy, end) - time.monotonic()))

    def publish_joy(self) -> float:
        """Publish one Joy with the deadman held and the x stick at self.stick; its publish time."""
        axes = [0.0] * 8
        axes[X_AXIS] = self.stick
        buttons = [0] * 11
        buttons[ENABLE_BUTTON] = 1
        msg = self.Joy(axes=axes, buttons=buttons)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        t = time.monotonic()
        self.joy_pub.publish(msg)
        self.next_joy = t + 1.0 / JOY_RATE
        return t

    def quiet(self, window: float, band: float) -> list[float] | None:
        """Median effort of the last `window` s when every joint stayed within `band` N m of it."""
        import numpy as np
        t0 = time.monotonic() - window
        recent = np.array([e for t, e in self.efforts if t >= t0])
        if len(recent) < 10:
            return None
        median = np.median(recent, axis=0)
        return list(median) if np.max(np.abs(recent - median)) <= band else None

    def close(self) -> None:
        """Destroy the node and shut rclpy down."""
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def first_after(events: list, t0: float, predicate) -> float | None:
    """Receipt time of the first event after t0 that satisfies predicate(event)."""
    return next((e[0] for e in events if e[0] > t0 and predicate(e)), None)


def run(args: argparse.Namespace) -> dict:
    """Start the graph, play the steps, measure; returns the results."""
    import numpy as np
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID') or str(claim_domain_id()),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1', RAPTOR_EXECUTOR=args.executor)
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    tmp = Path(tempfile.mkdtemp(prefix='bench_latency_'))
    start = ','.join(repr(float(q)) for q in START_CONFIGURATION)
    extra = {'mcap_record': ['-p', f'output:={tmp / "bench.mcap"}'],
             'sim_plant': ['-p', f'initial_configuration:=[{start}]']}
    procs: dict[str, subprocess.Popen] = {}
    for name in NODES:
        log = open(tmp / f'{name}.log', 'wb')
        procs[name] = subprocess.Popen([str(BIN / name), '--ros-args', '-r', '__ns:=/raptor',
                                        *extra.get(name, [])], stdout=log, stderr=subprocess.STDOUT,
                                       env=env, start_new_session=True)
    bench = Bench()
    results: dict = {}
    try:
        print(f'graph started (logs in {tmp}); waiting for it to settle ...', flush=True)
        deadline = time.monotonic() + 60
        while len(bench.efforts) < 500 or not bench.setpoints:
            if time.monotonic() > deadline:
                raise RuntimeError(f'graph not up after 60 s (efforts {len(bench.efforts)}); logs in {tmp}')
            for name, p in procs.items():
                if p.poll() is not None:
                    raise RuntimeError(f'{name} died: {(tmp / f"{name}.log").read_text()[-2000:]}')
            bench.spin_for(0.1)
        bench.spin_for(2.0)
        cpu0 = {n: cpu_seconds(p.pid) for n, p in procs.items()}
        wall0 = time.monotonic()
        n_efforts0, n_states0, n_setpoints0 = len(bench.efforts), len(bench.states), len(bench.setpoints)
        steps, skipped = [], 0
        direction = 1.0
        while len(steps) < args.steps:
            waited = 0.0
            baseline = None
            while baseline is None and waited < 5.0:
                bench.spin_for(0.1)
                waited += 0.1
                baseline = bench.quiet(0.3, args.quiet)
            if baseline is None:
                recent = np.array([e for t, e in bench.efforts[-150:]])
                print(f'not steady: spread per joint {np.ptp(recent, axis=0).round(3).tolist()} N m', flush=True)
                skipped += 1
                if skipped > args.steps:
                    raise RuntimeError('the efforts never became steady: is the loop stable?')
                continue
            bench.stick = direction
            t0 = bench.publish_joy()
            bench.spin_for(0.3)
            bench.stick = 0.0
            bench.publish_joy()
            bench.spin_for(0.4)
            base = np.array(baseline)
            t_eff = first_after(bench.efforts, t0, lambda e: np.max(np.abs(np.array(e[1]) - base)) > args.threshold)
            t_tw = first_after(bench.twists, t0, lambda e: abs(e[1]) > 1e-9)
            t_sp = first_after(bench.setpoints, t0, lambda e: e[2] > 1e-9)
            steps.append({'twist': None if t_tw is None else t_tw - t0,
                          'setpoint': None if t_sp is None else t_sp - t0,
                          'effort': None if t_eff is None else t_eff - t0})
            direction = -direction
            if len(steps) % 10 == 0:
                eff = [s['effort'] for s in steps if s['effort'] is not None]
                print(f'{len(steps)}/{args.steps} steps, Joy -> effort_cmd p50 {np.median(eff) * 1e3:.2f} ms',
                      flush=True)
        wall = time.monotonic() - wall0
        cpu = {n: (cpu_seconds(p.pid) - cpu0[n]) / wall for n, p in procs.items()}
        lat = {k: percentiles([s[k] for s in steps if s[k] is not None], 1e3)
               for k in ('twist', 'setpoint', 'effort')}
        results = {
            'machine': {'cpus': os.cpu_count(), 'load_average_1min_at_end': os.getloadavg()[0]},
            'executor': args.executor,
            'steps': len(steps), 'skipped_not_quiet': skipped, 'missed': sum(s['effort'] is None for s in steps),
            'threshold_Nm': args.threshold, 'quiet_band_Nm': args.quiet,
            'latency_ms': {'joy_to_twist_cmd': lat['twist'], 'joy_to_joint_setpoint': lat['setpoint'],
                           'joy_to_effort_cmd': lat['effort']},
            'loops': {
                'sim_plant joint_states (header stamps)': timing(bench.states[n_states0:], 1 / 500),
                'dls_ik joint_setpoint (header stamps)': timing([s[1] for s in bench.setpoints[n_setpoints0:]], 1 / 200),
                'smc_controller effort_cmd (receipt times)': timing([e[0] for e in bench.efforts[n_efforts0:]], 1 / 500),
            },
            'cpu_share_of_one_core': cpu,
            'window_s': wall,
        }
    finally:
        bench.close()
        for name, p in reversed(list(procs.items())):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for name, p in procs.items():
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
    counts = [ln for ln in (tmp / 'mcap_record.log').read_text().splitlines() if 'received' in ln]
    results['recorder_this_run'] = counts[-1] if counts else 'no counts printed'
    recorder = ROOT / 'benchmarks' / 'results' / 'recorder.json'
    if recorder.exists():
        results['recorder_benchmark'] = 'see benchmarks/results/recorder.json (bench_recorder.py)'
    return results


def main() -> int:
    """Parse options, run, print and save."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--steps', type=int, default=60, help='joystick steps to time')
    ap.add_argument('--threshold', type=float, default=1.0, help='effort change that marks the response [N m]')
    ap.add_argument('--quiet', type=float, default=0.1, help='steady band before a step [N m]')
    ap.add_argument('--executor', choices=('events', 'single'), default='events',
                    help="the nodes' executor (RAPTOR_EXECUTOR)")
    ap.add_argument('--out', type=Path, default=ROOT / 'benchmarks' / 'results' / 'latency.json')
    args = ap.parse_args()
    results = run(args)
    lat = results['latency_ms']
    for k, v in lat.items():
        print(f'{k}: p50 {v.get("p50", float("nan")):.2f} ms, p99 {v.get("p99", float("nan")):.2f} ms, '
              f'max {v.get("max", float("nan")):.2f} ms ({v["count"]} steps)')
    for k, v in results['loops'].items():
        if 'rate_hz' in v:
            print(f'{k}: {v["rate_hz"]:.1f} Hz (nominal {v["nominal_hz"]:.0f}), period error p99 '
                  f'{v["period_error_ms"]["p99"]:.3f} ms')
    print('CPU share of one core: ' + ', '.join(f'{k} {v:.0%}' for k, v in results['cpu_share_of_one_core'].items()))
    print(f'recorder: {results["recorder_this_run"]}')
    print(f'load average at the end: {results["machine"]["load_average_1min_at_end"]:.2f} on '
          f'{results["machine"]["cpus"]} CPUs')
    write_results(args.out, results)
    return 0


if __name__ == '__main__':
    sys.exit(main())
