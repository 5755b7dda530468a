"""live_view's CPU in a sim.sh run: idle, one client subscribed to every channel, idle again.

    .venv/bin/python benchmarks/bench_live_view.py [--window 8]
        [--out benchmarks/results/live_view.json]

Runs `sim.sh --no-report` (live_view started by it, as a user gets it) long enough for three
windows after the thesis profile has started:
1. idle: no WebSocket client;
2. subscribed: one plain WebSocket client (Foxglove protocol) subscribed to every channel
   live_view advertises (the whole graph: joint_states, effort_cmd, joint_setpoint, /tf, ...);
   the frames it receives are counted per topic;
3. idle again, after the client has left (live_view drops its ROS subscriptions).
In each window the CPU (utime + stime from /proc, as a fraction of one core) of live_view and
of the three loop nodes. The run's exit code, its `loops` line and FAILED lines are kept: on a
shared, loaded machine the loop's figures say more about the load than about live_view.
"""

from __future__ import annotations

import argparse
from collections import Counter
import json
import os
from pathlib import Path
import re
import struct
import subprocess
import sys
import tempfile
import threading
import time

from bench_common import cpu_shares, write_results
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

ROOT = Path(__file__).resolve().parents[1]
SIM = ROOT / 'raptor_bringup_scripts' / 'sim.sh'
WATCHED = ('live_view', 'sim_plant', 'smc_controller', 'dls_ik', 'mcap_record')


def rounded_shares(pids: dict[str, int], window: float) -> dict[str, float]:
    """`cpu_shares`, rounded to 1e-4 of a core."""
    return {n: round(v, 4) for n, v in cpu_shares(pids, window).items()}


def wait_line(path: Path, pattern: str, timeout: float, proc: subprocess.Popen) -> re.Match:
    """Return the first match of `pattern` in the file, waiting up to `timeout` s."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = re.search(pattern, path.read_text(errors='replace')) if path.exists() else None
        if m:
            return m
        if proc.poll() is not None:
            raise RuntimeError(
                f'sim.sh exited ({proc.returncode}) before '
                f'{pattern!r}:\n{path.read_text()[-3000:]}'
            )
        time.sleep(0.2)
    raise TimeoutError(f'no {pattern!r} in {path} within {timeout} s')


class Client:
    """A WebSocket client subscribed to every advertised channel, counting frames per topic."""

    def __init__(self, url: str) -> None:
        self.ws = connect(
            url, subprotocols=['foxglove.sdk.v1'], open_timeout=10, max_size=None
        ).__enter__()
        self.channels: dict[int, str] = {}
        self.frames: Counter = Counter()
        self.bytes = 0
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        try:
            for message in self.ws:
                if isinstance(message, bytes):
                    sub_id = struct.unpack_from('<I', message, 1)[0]
                    self.frames[self.channels.get(sub_id, '?')] += 1
                    self.bytes += len(message)
                    continue
                op = json.loads(message)
                if op['op'] == 'advertise':
                    new = [c for c in op['channels'] if c['id'] not in self.channels]
                    for c in new:
                        self.channels[c['id']] = c['topic']
                    if new:  # subscription id = channel id
                        self.ws.send(
                            json.dumps(
                                {
                                    'op': 'subscribe',
                                    'subscriptions': [
                                        {'id': c['id'], 'channelId': c['id']} for c in new
                                    ],
                                }
                            )
                        )
        except ConnectionClosed:
            pass

    def close(self) -> None:
        self.ws.close()
        self._thread.join(5)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--window', type=float, default=8.0, help='length of each CPU window [s]')
    ap.add_argument('--out', default=str(ROOT / 'benchmarks' / 'results' / 'live_view.json'))
    args = ap.parse_args()
    out = Path(tempfile.mkdtemp(prefix='bench_live_view_'))
    duration = 3 * args.window + 10
    err = out / 'sim.err'
    with open(out / 'sim.out', 'wb') as so, open(err, 'wb') as se:
        proc = subprocess.Popen(
            [
                'bash',
                str(SIM),
                '--duration',
                str(duration),
                '--no-report',
                '--out',
                str(out / 'run'),
            ],
            stdout=so,
            stderr=se,
            start_new_session=True,
        )
    try:
        url = wait_line(err, r'live view: (ws://\S+)', 180, proc).group(1)
        wait_line(err, r'profile \S+ started', 120, proc)
        text = err.read_text()
        pids = {n: int(re.search(rf'started {n} \(pid (\d+)\)', text).group(1)) for n in WATCHED}
        time.sleep(2.0)
        idle = rounded_shares(pids, args.window)
        client = Client(url)
        time.sleep(2.0)  # advertise, subscribe, ROS subscriptions matched
        f0, b0 = sum(client.frames.values()), client.bytes
        c0 = Counter(client.frames)
        t0 = time.monotonic()
        subscribed = rounded_shares(pids, args.window)
        wall = time.monotonic() - t0
        rates = {t: round((n - c0[t]) / wall, 1) for t, n in sorted(client.frames.items())}
        frames = sum(client.frames.values()) - f0
        nbytes = client.bytes - b0
        channels = len(client.channels)
        client.close()
        time.sleep(2.0)
        idle_after = rounded_shares(pids, args.window)
        rc = proc.wait(timeout=duration + 300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, 2)
            proc.wait(30)
    summary = (out / 'sim.out').read_text()
    lv_log = (out / 'run' / 'logs' / 'live_view.log').read_text(errors='replace')
    results = {
        'what': 'live_view CPU in sim.sh (fraction of one core): idle, one client subscribed to '
        'every channel, idle again; the loop nodes beside it in the same windows',
        'machine': f'{os.cpu_count()} cores; '
        f'1-min load average at the end {os.getloadavg()[0]:.1f}',
        'window_s': args.window,
        'cpu_idle': idle,
        'cpu_subscribed': subscribed,
        'cpu_idle_after': idle_after,
        'client': {
            'channels': channels,
            'frames_per_s': round(frames / wall, 1),
            'kbytes_per_s': round(nbytes / wall / 1000, 1),
            'per_topic_hz': rates,
        },
        'sim_exit_code': rc,
        'sim_loops': next((ln for ln in summary.splitlines() if ln.startswith('loops')), ''),
        'sim_failed': [ln for ln in summary.splitlines() if ln.startswith('FAILED')],
        'live_view_exit': next((ln for ln in lv_log.splitlines() if 'stopped;' in ln), ''),
    }
    print(json.dumps(results, indent=2))
    write_results(args.out, results)


if __name__ == '__main__':
    sys.path.insert(0, str(Path(__file__).parent))
    main()
