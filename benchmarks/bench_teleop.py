"""Teleop costs: core calls [us], profile shaping [ms], joy -> twist_cmd latency (joy_to_twist).

    .venv/bin/python benchmarks/bench_teleop.py [--repeat 5] [--number 2000] [--samples 300]

Core figures are best-of-repeat means. The latency run starts `joy_to_twist` as its
own process, publishes `--samples` Joy messages at 50 Hz (deadman held) from this
process and times each twist_cmd's arrival (one hop through the node, same host).
Writes benchmarks/results/teleop.json.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import platform
import signal
import subprocess
import sys
import time

import numpy as np

from raptor_bringup_scripts.process_group import use_localhost_graph_env

ROOT = Path(__file__).resolve().parents[1]
use_localhost_graph_env()
os.environ.setdefault('ROS_DOMAIN_ID', '174')

from bench_common import best_us, write_results  # noqa: E402
from geometry_msgs.msg import TwistStamped  # noqa: E402
import rclpy  # noqa: E402  (after the discovery settings)
from sensor_msgs.msg import Joy  # noqa: E402

from raptor_teleop.deadzone import inverse_smooth_deadzone, smooth_deadzone  # noqa: E402
from raptor_teleop.joy_mapping import invert_twist, joy_problem, JoyMapping, map_joy  # noqa: E402
from raptor_teleop.joystick_sim import load_profile, shaped_twists  # noqa: E402

AXES = [0.0, 0.3, 0.0, 0.0, -0.6, 0.0, 0.0, 0.0]
BUTTONS = [0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0]


def core_figures(number: int, repeat: int) -> dict[str, float]:
    """Per-call costs of the pure cores."""
    m = JoyMapping()
    twist = np.array([0.05, -0.03, 0.1, 0.0, 0.0, 0.0])
    thesis = load_profile('thesis')
    return {
        'smooth_deadzone_us': best_us(lambda: smooth_deadzone(0.5, 0.1), number, repeat),
        'inverse_smooth_deadzone_us': best_us(
            lambda: inverse_smooth_deadzone(0.5, 0.1), number // 10, repeat
        ),
        'map_joy_with_checks_us': best_us(
            lambda: (joy_problem(m, AXES, BUTTONS), map_joy(m, AXES, BUTTONS)), number, repeat
        ),
        'invert_twist_us': best_us(lambda: invert_twist(m, twist), number // 10, repeat),
        'shaped_twists_thesis_dt_10ms_ms': best_us(lambda: shaped_twists(thesis, 0.01), 5, repeat)
        / 1e3,
        'shaped_twists_thesis_dt_1ms_ms': best_us(lambda: shaped_twists(thesis, 0.001), 1, repeat)
        / 1e3,
    }


def latency(samples: int) -> dict[str, float]:
    """Return the joy -> twist_cmd latency through a joy_to_twist process [ms]."""
    exe = str(Path(sys.executable).parent / 'joy_to_twist')
    proc = subprocess.Popen(
        [exe, '--ros-args', '-r', '__ns:=/bench'],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    rclpy.init()
    node = rclpy.create_node('bench_teleop')
    sent: dict[int, float] = {}
    delays: list[float] = []

    def on_twist(msg: TwistStamped) -> None:
        key = round(msg.twist.linear.x * 1e9)
        if key in sent:
            delays.append((time.perf_counter() - sent.pop(key)) * 1e3)

    node.create_subscription(TwistStamped, '/bench/twist_cmd', on_twist, 100)
    pub = node.create_publisher(Joy, '/bench/joy', 100)
    try:
        end = time.monotonic() + 20
        while (
            pub.get_subscription_count() == 0 or node.count_publishers('/bench/twist_cmd') == 0
        ) and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        for _ in range(20):
            rclpy.spin_once(node, timeout_sec=0.05)
        m = JoyMapping()
        for i in range(samples):
            axes = list(AXES)
            axes[1] = float(
                np.float32(0.2 + 0.7 * i / samples)
            )  # distinct per message; Joy axes are float32
            msg = Joy(axes=axes, buttons=BUTTONS)
            sent[round(map_joy(m, axes, BUTTONS)[0] * 1e9)] = time.perf_counter()
            pub.publish(msg)
            t_next = time.perf_counter() + 0.02
            while time.perf_counter() < t_next:
                rclpy.spin_once(node, timeout_sec=max(0.0, t_next - time.perf_counter()))
        end = time.monotonic() + 2
        while sent and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=10)
    d = np.array(delays)
    return {
        'latency_samples': int(d.size),
        'latency_lost': samples - int(d.size),
        'latency_p50_ms': float(np.percentile(d, 50)),
        'latency_p99_ms': float(np.percentile(d, 99)),
        'latency_max_ms': float(d.max()),
    }


def main() -> None:
    """Run and write benchmarks/results/teleop.json."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--number', type=int, default=2000)
    ap.add_argument('--samples', type=int, default=300)
    ap.add_argument('--out', type=Path, default=ROOT / 'benchmarks' / 'results' / 'teleop.json')
    args = ap.parse_args()
    print(f'core timings (best of {args.repeat}) ...', flush=True)
    figures = core_figures(args.number, args.repeat)
    print(f'joy -> twist_cmd latency, {args.samples} Joy messages at 50 Hz ...', flush=True)
    figures.update(latency(args.samples))
    for k, v in figures.items():
        print(f'  {k:36s} {v:10.3f}' if isinstance(v, float) else f'  {k:36s} {v:10d}')
    result = {
        'figures': figures,
        'load_average': os.getloadavg(),
        'machine': platform.machine(),
        'python': platform.python_version(),
        'command': 'benchmarks/bench_teleop.py',
    }
    write_results(args.out, result)


if __name__ == '__main__':
    main()
