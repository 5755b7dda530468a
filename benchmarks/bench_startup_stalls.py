"""Loop stalls and watchdog trips of sim.sh runs: how often, how long (docs/live_graph.md).

    .venv/bin/python benchmarks/bench_startup_stalls.py [--runs 6] [--duration 10] [--composed]

Runs sim.sh (thesis profile, no live view) `--runs` times, each in its own ROS domain, and reads
from each recording:
- every loop node's worst period per second (`loop_worst_period_ms` on /diagnostics), and the
  time it was reported, counted from the first /diagnostics message;
- sim_plant's watchdog trips (its last status).

A stall is a worst period above STALL_MS. Results in benchmarks/results/startup_stalls.json.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import subprocess
import sys
import tempfile

from bench_common import write_results
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from raptor_bringup_scripts.process_group import claim_domain_id
from raptor_bringup_scripts.reports.report import last_status_values

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / 'benchmarks' / 'results' / 'startup_stalls.json'
#: [ms] a loop period this long is a stall (the loop's nominal period is 10 ms).
STALL_MS = 200.0
LOOP_NODES = ('sim_plant', 'smc_controller', 'dls_ik')


def loop_stalls(mcap: Path) -> list[dict]:
    """Return every reported worst period above STALL_MS: node, ms, time from the first status."""
    stalls, first = [], None
    with open(mcap, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, message, msg in reader.iter_decoded_messages(topics=['/diagnostics']):
            first = message.log_time if first is None else first
            for status in msg.status:
                node = status.name.rsplit('/', 1)[-1]
                values = {kv.key: kv.value for kv in status.values}
                worst = values.get('loop_worst_period_ms')
                if node in LOOP_NODES and worst and float(worst) > STALL_MS:
                    stalls.append(
                        {
                            'node': node,
                            'worst_period_ms': float(worst),
                            'at_s': round((message.log_time - first) * 1e-9, 2),
                        }
                    )
    return stalls


def sim_run(out: Path, duration: float, composed: bool) -> dict:
    """One sim.sh run: its exit code, the stalls and sim_plant's watchdog trips."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(claim_domain_id()))
    cmd = [
        'bash',
        str(ROOT / 'raptor_bringup_scripts' / 'sim.sh'),
        '--duration',
        str(duration),
        '--out',
        str(out),
        '--no-live-view',
        '--no-report',
        *(['--composed'] if composed else []),
    ]
    with open(out.parent / f'{out.name}.log', 'w') as log:
        rc = subprocess.run(
            cmd, stdout=log, stderr=subprocess.STDOUT, env=env, timeout=300
        ).returncode
    mcap = out / 'run.mcap'
    plant = last_status_values(mcap, '/sim_plant') if mcap.exists() else {}
    return {
        'exit_code': rc,
        'watchdog_trips': int(plant.get('watchdog_trips', -1)),
        'stalls': loop_stalls(mcap) if mcap.exists() else [],
    }


def main() -> int:
    """Run the graphs, print one line each and a summary, save the results."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument('--runs', type=int, default=6)
    ap.add_argument('--duration', type=float, default=10.0)
    ap.add_argument('--composed', action='store_true')
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory(prefix='bench_stalls_') as tmp:
        for i in range(args.runs):
            r = sim_run(Path(tmp) / f'run{i}', args.duration, args.composed)
            worst = max((s['worst_period_ms'] for s in r['stalls']), default=0.0)
            print(
                f'run {i}: exit {r["exit_code"]}, watchdog trips {r["watchdog_trips"]}, '
                f'{len(r["stalls"])} stalled seconds, worst {worst:.0f} ms'
            )
            runs.append(r)
    results = {
        'layout': 'composed' if args.composed else 'separate',
        'duration_s': args.duration,
        'stall_ms': STALL_MS,
        'load_average': os.getloadavg(),
        'runs_with_a_stall': sum(bool(r['stalls']) for r in runs),
        'runs_with_a_trip': sum(r['watchdog_trips'] > 0 for r in runs),
        'runs_failed': sum(r['exit_code'] != 0 for r in runs),
        'runs': runs,
    }
    print(
        f'{results["runs_with_a_stall"]} of {len(runs)} runs stalled, '
        f'{results["runs_with_a_trip"]} had a watchdog trip, {results["runs_failed"]} failed'
    )
    write_results(OUT, results)
    return 0


if __name__ == '__main__':
    sys.exit(main())
