"""Pause of a full garbage collection in a loop process, before and after `gc.freeze()`.

    .venv/bin/python benchmarks/bench_gc.py [--repeat 20]

Builds the three loop nodes (dls_ik, smc_controller, sim_plant) in this process, as
`raptor_composed` does, without spinning them, and times `gc.collect()` (a full, generation 2
collection: what CPython runs now and then inside a loop callback) `repeat` times; then
freezes everything allocated so far (what `ros.node.run_nodes` does before it spins) and times
it again. Prints and writes the median and worst pause [ms] and the objects the collector
tracks, to benchmarks/results/gc.json.
"""

from __future__ import annotations

import argparse
import gc
import os
from pathlib import Path
import platform
import statistics
import time

from bench_common import write_results
import rclpy

from raptor_bringup_scripts.process_group import use_localhost_graph_env
from raptor_control.smc_controller_node import SmcController
from raptor_dynamics.sim_plant_node import SimPlant
from raptor_ik.dls_ik_node import DlsIkNode


def pauses_ms(repeat: int) -> list[float]:
    """Wall time of `repeat` full collections [ms]."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        gc.collect()
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def summary(pauses: list[float]) -> dict:
    """Median and worst pause [ms] and the objects the collector tracks."""
    return {
        'median_ms': statistics.median(pauses),
        'max_ms': max(pauses),
        'tracked_objects': len(gc.get_objects()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument('--repeat', type=int, default=20)
    ap.add_argument(
        '--out', type=Path, default=Path(__file__).resolve().parent / 'results' / 'gc.json'
    )
    args = ap.parse_args()
    use_localhost_graph_env()
    rclpy.init(args=['--ros-args', '-r', '__ns:=/raptor'])
    nodes = [DlsIkNode(), SmcController(), SimPlant()]
    try:
        before = summary(pauses_ms(args.repeat))
        gc.freeze()
        after = summary(pauses_ms(args.repeat))
        after['frozen_objects'] = gc.get_freeze_count()
    finally:
        gc.unfreeze()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    results = {
        'machine': {
            'cpus': os.cpu_count(),
            'python': platform.python_version(),
            'load_average_1min': os.getloadavg()[0],
        },
        'nodes': ['dls_ik', 'smc_controller', 'sim_plant'],
        'repeat': args.repeat,
        'full_collection': {'before_freeze': before, 'after_freeze': after},
    }
    print(
        f'full collection: median {before["median_ms"]:.2f} ms, worst {before["max_ms"]:.2f} ms '
        f'over {before["tracked_objects"]} objects; after gc.freeze(): median '
        f'{after["median_ms"]:.3f} ms, worst '
        f'{after["max_ms"]:.3f} ms over {after["tracked_objects"]}'
    )
    write_results(args.out, results)


if __name__ == '__main__':
    main()
