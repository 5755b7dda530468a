"""The live graph on this machine: tracking, loop rates, CPU and latency, per layout and load.

    .venv/bin/python benchmarks/bench_latency.py [--layouts separate composed] [--loads idle hog]
        [--rate HZ (default: config/graph.yaml)] [--steps 30] [--executor events|single]
        [--out benchmarks/results/latency.json]

For every layout (separate: each node its own process; composed: every node but the recorder
in one process, `sim.sh --composed`) and load (idle; hog: one busy process started and stopped
by the benchmark, a one-core CPU hog beside the graph):

1. Profile run: `sim.sh --duration 20` on the thesis joystick profile, as a user runs it. Its
   exit code and FAILED lines, worst-joint RMS (metrics.json), the loop rates each node measured
   of itself, sim_plant's watchdog trips, and the CPU of every graph process over a 10 s window
   that starts 3 s after the profile starts (utime + stime from /proc, as a fraction of a core).
2. Step run: the loop nodes and the recorder started directly (the same layout), the arm at the
   tether scenario's START_CONFIGURATION (clear of singularities, so the figure times the graph,
   not the singularity handling); this process plays Joy at 50 Hz with the deadman held. Once the
   commanded efforts have been steady for 0.3 s (every joint within `--quiet` N m of their
   median), one Joy moves the x stick to +-1 for 0.3 s. The latency of a step is the receipt time
   (here) of the first effort_cmd that differs from the pre-step median by more than
   `--threshold` N m, minus the publish time of the step's Joy; the first twist_cmd with a
   non-zero x, the first teleop/joint_setpoint (dls_ik) and the first joint_setpoint
   (trajectory_controller, which passes it on) with a non-zero velocity split it per hop. One
   monotonic clock, so no clocks are compared across processes. Loop timing from joint_states
   header stamps and joint_setpoint and effort_cmd receipt times; CPU per process.
3. Floor: a minimal rclpy pair in the same run and load (one node publishes a JointState from a
   timer at the loop rate, the other answers each with a Float64MultiArray, both on the same
   executor as the nodes): its CPU per cycle, and each loop node's CPU per cycle as a ratio to
   it (composed: the process's CPU per cycle over three loop nodes' worth of floor). Then the
   pair again with FANOUT_LISTENERS more processes subscribed to its JointState: what a
   publisher pays per subscriber (sim_plant's joint_states has five, the floor's one).

`--executor single` runs the nodes on rclpy's SingleThreadedExecutor (RAPTOR_EXECUTOR).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import re
import subprocess
import sys
import tempfile
import time

from bench_common import cpu_seconds, cpu_shares, Hog, sim_graph_cpu, write_results
import yaml

from raptor_bringup_scripts.graph_config import load_graph, node_params
from raptor_bringup_scripts.process_group import (
    claim_domain_id,
    localhost_graph_env,
    stop_process_group,
)
from raptor_bringup_scripts.reports.run_data import last_status_values

# The tether harness lives with the tests it serves.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tests'))
from tether_scenario import NO_KEEP_OUT, START_CONFIGURATION  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
SIM = ROOT / 'raptor_bringup_scripts' / 'sim.sh'
LOOP_NODES = ('sim_plant', 'smc_controller', 'dls_ik')
STEP_NODES = (*LOOP_NODES, 'trajectory_controller', 'joy_to_twist')  # the one writer passes on
JOY_RATE = 50.0  # Hz, as a gamepad with autorepeat
ENABLE_BUTTON = 4  # raptor_teleop default deadman (LB)
X_AXIS = 1  # raptor_teleop default axis_linear.x
CPU_DELAY = 3.0  # [s] after the profile starts, the CPU window opens
CPU_WINDOW = 10.0  # [s]
FLOOR_WINDOW = 10.0  # [s]
#: Extra subscribers of the floor's JointState in the fan-out run (as sim_plant's joint_states).
FANOUT_LISTENERS = 4


def percentiles(values: list[float], scale: float = 1.0) -> dict:
    """count, p50, p90, p99, max of values times scale."""
    import numpy as np

    if not values:
        return {'count': 0}
    v = np.asarray(values) * scale
    return {
        'count': int(len(v)),
        'p50': float(np.percentile(v, 50)),
        'p90': float(np.percentile(v, 90)),
        'p99': float(np.percentile(v, 99)),
        'max': float(v.max()),
    }


def timing(times_s: list[float], nominal_period: float) -> dict:
    """Mean rate [Hz] and period error |dt - nominal| percentiles [ms] of event times [s]."""
    import numpy as np

    if len(times_s) < 3:
        return {'count': len(times_s)}
    t = np.sort(np.asarray(times_s))
    periods = np.diff(t)
    return {
        'count': int(len(t)),
        'rate_hz': float((len(t) - 1) / (t[-1] - t[0])),
        'nominal_hz': 1.0 / nominal_period,
        'period_error_ms': percentiles(list(np.abs(periods - nominal_period)), 1e3),
    }


def graph_env(executor: str) -> dict[str, str]:
    """Return the environment of one graph.

    Its own domain id, on this machine only (as sim.sh), the executor.
    """
    return dict(
        localhost_graph_env(dict(os.environ)),
        ROS_DOMAIN_ID=str(claim_domain_id()),
        PYTHONUNBUFFERED='1',
        RAPTOR_EXECUTOR=executor,
    )


def profile_run(layout: str, rate: float, executor: str, tmp: Path) -> dict:
    """sim.sh on the thesis profile; its outcome, tracking, loop rates and CPU per process."""
    out = tmp / f'sim_{layout}'
    log_path = tmp / f'sim_{layout}.log'
    cmd = [str(SIM), '--duration', '20', '--out', str(out), '--rate', str(rate)]
    cmd += ['--composed'] if layout == 'composed' else ['--separate']
    env = graph_env(executor)
    with open(log_path, 'w') as log:
        proc = subprocess.Popen(
            cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
        )
    try:
        cpu = sim_graph_cpu(proc, log_path, CPU_DELAY, CPU_WINDOW)
        rc = proc.wait(timeout=240)
    finally:
        if proc.poll() is None:
            stop_process_group(proc, 30.0)
    text = log_path.read_text()
    result: dict = {
        'exit_code': rc,
        'failed': re.findall(r'FAILED: (.*)', text),
        'cpu_share_of_one_core': cpu,
        'cpu_total': sum(cpu.values()),
    }
    metrics_file = out / 'report' / 'metrics.json'
    if metrics_file.exists():
        metrics = json.loads(metrics_file.read_text())
        rms = {n: v['rms_error_rad'] for n, v in metrics.get('joints', {}).items()}
        result.update(
            worst_joint_rms_rad=max(rms.values()) if rms else None,
            loops=metrics['outcome']['loops'],
            tool_path=metrics['outcome']['tool_path'],
        )
        plant = last_status_values(out / 'run.mcap', '/sim_plant')
        result['sim_plant_watchdog_trips'] = int(plant.get('watchdog_trips', -1))
    return result


def floor_role(role: str, rate: float) -> None:
    """One side of the minimal pair (run in its own process).

    'pub' or 'echo'; or 'listen', a subscriber of the pair's JointState that does nothing with it
    (the fan-out run).
    """
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from raptor_description.ros.node import lean_publisher, lean_subscription, run_nodes

    def make():
        node = rclpy.create_node(f'floor_{role}')
        if role == 'pub':
            pub = lean_publisher(node, JointState, 'floor_state', 10)
            lean_subscription(node, Float64MultiArray, 'floor_cmd', lambda m: None, 1)
            names = [f'j{i}' for i in range(6)]

            def tick():
                msg = JointState(
                    name=names, position=[0.0] * 6, velocity=[0.0] * 6, effort=[0.0] * 6
                )
                msg.header.stamp = node.get_clock().now().to_msg()
                pub.publish(msg)

            node.create_timer(1.0 / rate, tick)
        elif role == 'echo':
            pub = lean_publisher(node, Float64MultiArray, 'floor_cmd', 10)
            lean_subscription(
                node,
                JointState,
                'floor_state',
                lambda m: pub.publish(Float64MultiArray(data=list(m.position))),
                1,
            )
        else:
            lean_subscription(node, JointState, 'floor_state', lambda m: None, 1)
        return node

    run_nodes([make])


def floor_processes(rate: float, executor: str, listeners: int = 0) -> dict[str, float]:
    """Return the CPU share of one core of the pair's processes over FLOOR_WINDOW.

    Keyed by role: 'pub', 'echo', 'listen0'...
    """
    env = graph_env(executor)
    roles = ['pub', 'echo'] + [f'listen{i}' for i in range(listeners)]
    procs = {
        role: subprocess.Popen(
            [
                sys.executable,
                __file__,
                '--floor-role',
                role.rstrip('0123456789'),
                '--rate',
                str(rate),
            ],
            env=env,
            start_new_session=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.STDOUT,
        )
        for role in roles
    }
    try:
        time.sleep(4.0 + listeners)  # imports, discovery
        return cpu_shares({r: p.pid for r, p in procs.items()}, FLOOR_WINDOW)
    finally:
        for p in procs.values():
            stop_process_group(p, 5.0)


def floor_run(rate: float, executor: str) -> dict:
    """CPU per cycle of each side of the minimal pair at `rate` [us].

    And of its publisher when FANOUT_LISTENERS more processes subscribe to its JointState, as
    several nodes do to joint_states.
    """
    shares = floor_processes(rate, executor)
    per_cycle = {r: share / rate * 1e6 for r, share in shares.items()}
    fanned = floor_processes(rate, executor, FANOUT_LISTENERS)
    return {
        'cpu_share_of_one_core': shares,
        'cpu_us_per_cycle': per_cycle,
        'mean_us_per_cycle': sum(per_cycle.values()) / 2,
        'fanout': {
            'subscribers': FANOUT_LISTENERS + 1,
            'pub_us_per_cycle': fanned['pub'] / rate * 1e6,
            'listener_us_per_cycle': min(v for k, v in fanned.items() if k.startswith('listen'))
            / rate
            * 1e6,
        },
    }


class Bench:
    """The probe node: plays Joy; hears twist_cmd, joint_setpoint, effort_cmd, joint_states."""

    def __init__(self) -> None:
        from geometry_msgs.msg import TwistStamped
        import rclpy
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
        self.setpoints: list[tuple[float, float]] = []  # receipt, max |qd|
        self.teleop: list[tuple[float, float]] = []  # dls_ik's, receipt, max |qd|
        self.states: list[float] = []  # stamps
        now = time.monotonic
        self.node.create_subscription(
            Float64MultiArray,
            '/raptor/effort_cmd',
            lambda m: self.efforts.append((now(), list(m.data))),
            qos,
        )
        self.node.create_subscription(
            TwistStamped,
            '/raptor/twist_cmd',
            lambda m: self.twists.append((now(), m.twist.linear.x)),
            qos,
        )
        self.node.create_subscription(
            JointTrajectory,
            '/raptor/joint_setpoint',
            lambda m: self.setpoints.append((now(), max(abs(v) for v in m.points[0].velocities))),
            qos,
        )
        self.node.create_subscription(
            JointTrajectory,
            '/raptor/teleop/joint_setpoint',
            lambda m: self.teleop.append((now(), max(abs(v) for v in m.points[0].velocities))),
            qos,
        )
        self.node.create_subscription(
            JointState,
            '/raptor/joint_states',
            lambda m: self.states.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9),
            qos,
        )
        self.stick = 0.0
        self.next_joy = now()

    def spin_for(self, seconds: float) -> None:
        """Spin, publishing Joy at JOY_RATE with the current stick, for `seconds`."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if time.monotonic() >= self.next_joy:
                self.publish_joy()
            self.rclpy.spin_once(
                self.node, timeout_sec=max(0.0, min(self.next_joy, end) - time.monotonic())
            )

    def publish_joy(self) -> float:
        """Publish one Joy with the deadman held and the x stick at self.stick.

        Return its publish time.
        """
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


def step_run(layout: str, rate: float, args: argparse.Namespace, tmp: Path) -> dict:
    """Time Joy steps end to end through the loop nodes and the recorder, started directly."""
    import numpy as np

    env = graph_env(args.executor)
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    nodes: dict[str, dict] = {'mcap_record': {'output': str(tmp / f'steps_{layout}.mcap')}}
    for node, key, value in node_params(load_graph(), rate):  # the loop as the scripts set it
        nodes.setdefault(node, {})[key] = value
    nodes['sim_plant']['initial_configuration'] = [float(q) for q in START_CONFIGURATION]
    for n in ('dls_ik', 'trajectory_controller'):
        nodes[n]['keep_out_file'] = str(NO_KEEP_OUT)
    params = tmp / f'steps_{layout}.yaml'
    doc = {f'/raptor/{n}': {'ros__parameters': p} for n, p in nodes.items()}
    params.write_text(yaml.safe_dump(doc))
    ros = ['--ros-args', '-r', '__ns:=/raptor', '--params-file', str(params)]
    commands = {'mcap_record': ['nice', '-n', '10', str(BIN / 'mcap_record'), *ros]}
    if layout == 'composed':
        commands['composed'] = [str(BIN / 'raptor_composed'), *STEP_NODES, *ros]
    else:
        commands.update({n: [str(BIN / n), *ros] for n in STEP_NODES})
    procs: dict[str, subprocess.Popen] = {}
    for name, cmd in commands.items():
        log = open(tmp / f'steps_{layout}_{name}.log', 'wb')
        procs[name] = subprocess.Popen(
            cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
        )
    bench = Bench()
    try:
        deadline = time.monotonic() + 90
        while len(bench.efforts) < 3 * rate or not bench.setpoints:  # the hold, idle
            if time.monotonic() > deadline:
                raise RuntimeError(
                    f'graph not up after 90 s (efforts {len(bench.efforts)}); logs in {tmp}'
                )
            for name, p in procs.items():
                if p.poll() is not None:
                    raise RuntimeError(
                        f'{name} died: {(tmp / f"steps_{layout}_{name}.log").read_text()[-2000:]}'
                    )
            bench.spin_for(0.1)
        bench.spin_for(2.0)
        cpu0 = {n: cpu_seconds(p.pid) for n, p in procs.items()}
        wall0 = time.monotonic()
        n_efforts0, n_states0, n_setpoints0 = (
            len(bench.efforts),
            len(bench.states),
            len(bench.setpoints),
        )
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
            t_eff = first_after(
                bench.efforts, t0, lambda e: np.max(np.abs(np.array(e[1]) - base)) > args.threshold
            )
            t_tw = first_after(bench.twists, t0, lambda e: abs(e[1]) > 1e-9)
            t_sp = first_after(bench.setpoints, t0, lambda e: e[1] > 1e-9)
            t_ik = first_after(bench.teleop, t0, lambda e: e[1] > 1e-9)
            steps.append(
                {
                    'twist': None if t_tw is None else t_tw - t0,
                    'teleop': None if t_ik is None else t_ik - t0,
                    'setpoint': None if t_sp is None else t_sp - t0,
                    'effort': None if t_eff is None else t_eff - t0,
                }
            )
            direction = -direction
        wall = time.monotonic() - wall0
        cpu = {n: (cpu_seconds(p.pid) - cpu0[n]) / wall for n, p in procs.items()}
        lat = {
            k: percentiles([s[k] for s in steps if s[k] is not None], 1e3)
            for k in ('twist', 'teleop', 'setpoint', 'effort')
        }
        results = {
            'steps': len(steps),
            'skipped_not_quiet': skipped,
            'missed': sum(s['effort'] is None for s in steps),
            'latency_ms': {
                'joy_to_twist_cmd': lat['twist'],
                'joy_to_teleop_joint_setpoint': lat['teleop'],
                'joy_to_joint_setpoint': lat['setpoint'],
                'joy_to_effort_cmd': lat['effort'],
            },
            'loops': {
                'sim_plant joint_states (header stamps)': timing(
                    bench.states[n_states0:], 1 / rate
                ),
                'trajectory_controller joint_setpoint (receipt times)': timing(
                    [s[0] for s in bench.setpoints[n_setpoints0:]], 1 / rate
                ),
                'smc_controller effort_cmd (receipt times)': timing(
                    [e[0] for e in bench.efforts[n_efforts0:]], 1 / rate
                ),
            },
            'cpu_share_of_one_core': cpu,
            'window_s': wall,
        }
    finally:
        bench.close()
        for p in procs.values():
            stop_process_group(p, 15.0)
    counts = [
        ln
        for ln in (tmp / f'steps_{layout}_mcap_record.log').read_text().splitlines()
        if 'received' in ln
    ]
    results['recorder_this_run'] = counts[-1] if counts else 'no counts printed'
    return results


def cpu_ratios(cpu: dict[str, float], rate: float, floor_us: float) -> dict[str, float]:
    """CPU per loop cycle of each loop process over the floor pair's per-node figure."""
    ratios = {n: cpu[n] / rate * 1e6 / floor_us for n in LOOP_NODES if n in cpu}
    if 'composed' in cpu:
        ratios['composed (3 loop nodes)'] = (
            cpu['composed'] / rate * 1e6 / (len(LOOP_NODES) * floor_us)
        )
    return ratios


def summary_lines(name: str, r: dict) -> list[str]:
    """Return what a person reads of one configuration."""
    p, s = r['profile'], r['steps']
    loops = ', '.join(
        f'{n} {v["median_hz"]:.1f} Hz (min {v["min_hz"]:.0f})'
        for n, v in p.get('loops', {}).items()
    )
    lat = s['latency_ms']['joy_to_effort_cmd']
    return [
        f'== {name}',
        '  sim.sh exit '
        f'{p["exit_code"]}{" FAILED: " + "; ".join(p["failed"]) if p["failed"] else ""}; '
        f'worst-joint RMS {p.get("worst_joint_rms_rad", float("nan")):.5f} rad; watchdog trips '
        f'{p.get("sim_plant_watchdog_trips")}',
        f'  loops as measured by the nodes: {loops}',
        f'  CPU, whole graph: {p["cpu_total"]:.0%} of a core ('
        + ', '.join(f'{k} {v:.0%}' for k, v in p['cpu_share_of_one_core'].items())
        + ')',
        f'  Joy -> effort_cmd p50 {lat.get("p50", float("nan")):.1f} ms, p99 '
        f'{lat.get("p99", float("nan")):.1f} ms ({lat["count"]} steps)',
        '  CPU per cycle / floor pair: '
        + ', '.join(f'{k} {v:.2f}' for k, v in r['cpu_ratio_to_floor'].items()),
    ]


def main() -> int:
    """Parse options, run every configuration, print and save."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument(
        '--layouts', nargs='+', choices=('separate', 'composed'), default=['separate', 'composed']
    )
    ap.add_argument('--loads', nargs='+', choices=('idle', 'hog'), default=['idle', 'hog'])
    ap.add_argument('--rate', type=float, default=load_graph().loop_rate, help='[Hz]')
    ap.add_argument(
        '--steps', type=int, default=30, help='joystick steps to time per configuration'
    )
    ap.add_argument(
        '--threshold', type=float, default=1.0, help='effort change that marks the response [N m]'
    )
    ap.add_argument('--quiet', type=float, default=0.1, help='steady band before a step [N m]')
    ap.add_argument(
        '--executor',
        choices=('events', 'single'),
        default='events',
        help="the nodes' executor (RAPTOR_EXECUTOR)",
    )
    ap.add_argument('--out', type=Path, default=ROOT / 'benchmarks' / 'results' / 'latency.json')
    ap.add_argument('--floor-role', choices=('pub', 'echo', 'listen'), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.floor_role:
        floor_role(args.floor_role, args.rate)
        return 0
    tmp = Path(tempfile.mkdtemp(prefix='bench_latency_'))
    for load in args.loads:
        (tmp / load).mkdir()
    print(f'logs and runs in {tmp}', flush=True)
    results: dict = {
        'machine': {'cpus': os.cpu_count(), 'load_average_1min_at_start': os.getloadavg()[0]},
        'rate_hz': args.rate,
        'executor': args.executor,
        'configurations': {},
    }
    for load in args.loads:
        hog = Hog() if load == 'hog' else None
        if hog:
            hog.__enter__()
        try:
            floor = floor_run(args.rate, args.executor)
            fan = floor['fanout']
            print(
                f'[{load}] floor pair: {floor["mean_us_per_cycle"]:.0f} us per cycle per node; '
                f'its publisher {floor["cpu_us_per_cycle"]["pub"]:.0f} us with 1 subscriber, '
                f'{fan["pub_us_per_cycle"]:.0f} us with {fan["subscribers"]}',
                flush=True,
            )
            for layout in args.layouts:
                name = f'{layout}, {load}'
                print(f'[{name}] profile run (sim.sh) ...', flush=True)
                profile = profile_run(layout, args.rate, args.executor, tmp / load)
                print(f'[{name}] step run ...', flush=True)
                steps = step_run(layout, args.rate, args, tmp / load)
                r = {
                    'profile': profile,
                    'steps': steps,
                    'floor': floor,
                    'cpu_ratio_to_floor': cpu_ratios(
                        profile['cpu_share_of_one_core'], args.rate, floor['mean_us_per_cycle']
                    ),
                }
                results['configurations'][name] = r
                print('\n'.join(summary_lines(name, r)), flush=True)
        finally:
            if hog:
                hog.__exit__(None, None, None)
    results['machine']['load_average_1min_at_end'] = os.getloadavg()[0]
    write_results(args.out, results)
    return 0


if __name__ == '__main__':
    sys.exit(main())
