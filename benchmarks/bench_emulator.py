"""The arm emulator's answer path: the time from a request to its reply, by arm and backlog.

    .venv/bin/python benchmarks/bench_emulator.py [--requests 300]
        [--out benchmarks/results/emulator.json]

ArmEmulatorCore.receive of one joint_command (gravity-holding efforts) every 10 ms of plant time,
for each actuator (ideal, linear_valve, hydraulic), with the plant either a whole poll cycle
behind when the request comes (10 ms of plant steps on the answer path) or kept at wall time in
between, as arm_emulator's stepping thread does with `simulated_line` (STEP_PERIOD, 2 ms, left).
Median and p99 [ms] of the call, and the machine's load average.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys
import time

from bench_common import write_results
import numpy as np

from raptor_description.config import load_config
from raptor_driver.arm_emulator_node import STEP_PERIOD
from raptor_driver.codec import FrameCodec
from raptor_driver.emulator_core import ArmEmulatorCore
from raptor_driver.frame_spec import load_frame_spec
from raptor_dynamics.actuated_plant import build_plant, plant_model, PlantConfig
from raptor_dynamics.plant_factory import ACTUATORS

ROOT = Path(__file__).resolve().parents[1]
CYCLE = 0.01  # [s] hil.sh's poll cycle at 100 Hz


def answer_times(actuator: str, backlog: float, requests: int) -> np.ndarray:
    """Return the times [s] of `requests` answers, `backlog` [s] of steps left before each."""
    codec = FrameCodec(load_frame_spec())
    arm = build_plant(PlantConfig(actuator), load_config())
    core = ArmEmulatorCore(codec, arm, hold_timeout=0.05)
    effort = plant_model(arm).gravity(arm.q)
    times, t = [], 0.0
    for k in range(requests):
        frame = codec.encode('joint_command', {'effort': effort, 'jaw_rate': 0.0}, k % 256)
        core.update(t + CYCLE - backlog)  # the stepping thread's work, off the answer path
        t += CYCLE
        start = time.perf_counter()
        core.receive(frame, t)
        times.append(time.perf_counter() - start)
    return np.array(times)


def main() -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--requests', type=int, default=300)
    ap.add_argument('--out', default=str(ROOT / 'benchmarks' / 'results' / 'emulator.json'))
    args = ap.parse_args()
    results: dict = {
        'what': 'ArmEmulatorCore.receive of one joint_command [ms]: plant a poll cycle (10 ms) '
        'behind, or STEP_PERIOD behind (arm_emulator simulated_line stepping thread)',
        'load_average_1min_before': os.getloadavg()[0],
        'cases': {},
    }
    for actuator in ACTUATORS:
        for label, backlog in (('cycle_behind', CYCLE), ('stepped', STEP_PERIOD)):
            ms = answer_times(actuator, backlog, args.requests) * 1e3
            row = {
                'median_ms': round(float(np.median(ms)), 3),
                'p99_ms': round(float(np.percentile(ms, 99)), 3),
            }
            results['cases'][f'{actuator} {label}'] = row
            print(f'{actuator:12s} {label:12s} {row}', flush=True)
    results['load_average_1min_after'] = os.getloadavg()[0]
    write_results(args.out, results)
    return 0


if __name__ == '__main__':
    sys.exit(main())
