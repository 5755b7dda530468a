"""Controller-stall attack (issue 29, 4b): freeze smc_controller in sim.sh, measure the lurch.

Runs `raptor_bringup_scripts/sim.sh --separate` (the thesis joystick profile), stops the
smc_controller process with SIGSTOP `--after` s after the profile starts, for `--stall` s, then
SIGCONT; the plant's command watchdog brakes the arm meanwhile. From the recording (speeds over
0.1 s windows of joint_states): the tool speed before and after the stall, its travel while
braked and in the first 0.45 s after it, the commanded twist speed around it, and how far the
setpoint's tool was from the measured one when the controller resumed. Take the live lock first
(`flock /tmp/raptor-live.lock ...`): one graph at a time.

    .venv/bin/python benchmarks/controller_stall.py [--out /tmp/stall] [--after 2.5] [--stall 2]
        [--params-file FILE]... [--results benchmarks/results/controller_stall.json]
    .venv/bin/python benchmarks/controller_stall.py --analyse RUN.mcap T_STOP T_CONT
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

from bench_common import write_results
import numpy as np

from raptor_description.bag_reader import open_bag
from raptor_description.config import load_config
from raptor_description.dh import dh_fk
from raptor_description.joint_order import joint_vector
from raptor_description.ros.stamps import to_ns

ROOT = Path(__file__).resolve().parents[1]
SIM = ROOT / 'raptor_bringup_scripts' / 'sim.sh'
#: The window after the stall in which the issue measured the lurch [s].
AFTER_WINDOW = 0.45
#: The plant has braked the arm this long after the controller stopped [s] (its watchdog, 0.25 s
#: in sim.sh, then the valves close).
BRAKED_AFTER = 1.0
#: Tool speeds are measured over this long [s].
WINDOW = 0.1


def _tool(cfg, names, position) -> np.ndarray:
    q = joint_vector(cfg.joints.names, names, position, 'position', finite=False)
    return dh_fk(cfg, q)[:3, 3]


def analyse(mcap: str | Path, t_stop: float, t_cont: float) -> dict:
    """Return the figures of one stalled run (times: unix wall s, as the node clocks stamp)."""
    cfg = load_config()
    src = open_bag(mcap)
    names = cfg.joints.names
    js = src.decoded('/raptor/joint_states')
    t = np.array([to_ns(m.header.stamp) * 1e-9 for _, m in js])
    p = np.array([_tool(cfg, m.name, m.position) for _, m in js])
    # speed over WINDOW s (between single states the stamps' jitter dominates)
    j = np.searchsorted(t, t + WINDOW)
    k = j < len(t)
    v = np.linalg.norm(p[j[k]] - p[k], axis=1) / (t[j[k]] - t[k])
    tv = t[k]
    tw = src.decoded('/raptor/twist_cmd')
    tw_t = np.array([log * 1e-9 for log, _ in tw])
    tw_v = np.array(
        [np.linalg.norm([m.twist.linear.x, m.twist.linear.y, m.twist.linear.z]) for _, m in tw]
    )
    sp = [
        (log * 1e-9, m)
        for log, m in src.decoded('/raptor/joint_setpoint')
        if len(m.points) == 1 and set(names) <= set(m.joint_names)
    ]

    def top(times, values, a, b) -> float:
        k = (times >= a) & (times < b)
        return float(values[k].max()) if k.any() else float('nan')

    after = (t >= t_cont) & (t < t_cont + AFTER_WINDOW)
    braked = (t >= t_stop + BRAKED_AFTER) & (t < t_cont)
    travel = float(np.linalg.norm(p[after][-1] - p[after][0])) if after.sum() > 1 else np.nan
    # The setpoint the resumed controller found: the last one sent before it resumed.
    lead = float('nan')
    before_cont = [(ts, m) for ts, m in sp if ts < t_cont]
    if before_cont:
        sp_tool = _tool(
            cfg, before_cont[-1][1].joint_names, before_cont[-1][1].points[0].positions
        )
        k = int(np.searchsorted(t, t_cont)) - 1
        lead = float(np.linalg.norm(sp_tool - p[max(k, 0)]))
    return {
        't_stop': t_stop,
        't_cont': t_cont,
        'stall_s': round(t_cont - t_stop, 3),
        'tool_speed_before_m_s': round(top(tv, v, t_stop - 3.0, t_stop - WINDOW), 3),
        'tool_travel_braked_mm': round(
            float(np.linalg.norm(p[braked][-1] - p[braked][0])) * 1e3, 1
        )
        if braked.sum() > 1
        else None,
        'tool_speed_after_m_s': round(top(tv, v, t_cont, t_cont + AFTER_WINDOW), 3),
        'tool_travel_after_mm': round(travel * 1e3, 1),
        'tool_speed_later_m_s': round(top(tv, v, t_cont + AFTER_WINDOW, t_cont + 3.0), 3),
        'commanded_speed_around_m_s': round(top(tw_t, tw_v, t_stop - 1.0, t_cont + 1.0), 3),
        'setpoint_lead_at_resume_mm': round(lead * 1e3, 1),
    }


def _wait_for(path: Path, text: str, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.exists() and text in path.read_text(errors='replace'):
            return
        time.sleep(0.05)
    raise SystemExit(f'no {text!r} in {path} within {timeout} s')


def _controller_pid(out: Path) -> int:
    found = subprocess.run(
        ['pgrep', '-f', f'bin/smc_controller .*{out}'], capture_output=True, text=True
    ).stdout.split()
    if not found:
        raise SystemExit('smc_controller not found')
    return int(found[0])


def run(
    out: Path, after: float, stall: float, params: list[str]
) -> tuple[Path, float, float, int]:
    """Run sim.sh with the stall; return the MCAP, stop and resume times [unix s], exit code."""
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    with open(out.with_suffix('.log'), 'wb') as log:
        sim = subprocess.Popen(
            ['setpriv', '--pdeathsig', 'TERM', '--', str(SIM), '--separate', '--out', str(out)]
            + [arg for f in params for arg in ('--params-file', f)],
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    try:
        _wait_for(out / 'logs' / 'joy_script.log', 'started: publishing', 60.0)
        time.sleep(after)
        pid = _controller_pid(out)
        t_stop = time.time()
        os.kill(pid, signal.SIGSTOP)
        time.sleep(stall)
        t_cont = time.time()
        os.kill(pid, signal.SIGCONT)
        rc = sim.wait(timeout=120)
    finally:
        if sim.poll() is None:
            os.killpg(sim.pid, signal.SIGINT)
            sim.wait(timeout=30)
    return out / 'run.mcap', t_stop, t_cont, rc


def main() -> None:
    """Run (or analyse) one controller stall; print and save the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', type=Path, default=Path('/tmp/controller_stall'))
    ap.add_argument('--after', type=float, default=2.5, help='s after the profile starts')
    ap.add_argument('--stall', type=float, default=2.0, help='s stopped')
    ap.add_argument('--results', type=Path, default=None, help='save the figures here (JSON)')
    ap.add_argument('--params-file', action='append', default=[], help="sim.sh's, repeatable")
    ap.add_argument('--analyse', nargs=3, metavar=('MCAP', 'T_STOP', 'T_CONT'))
    a = ap.parse_args()
    if a.analyse:
        mcap, t_stop, t_cont, rc = a.analyse[0], float(a.analyse[1]), float(a.analyse[2]), None
    else:
        load = os.getloadavg()[0]
        mcap, t_stop, t_cont, rc = run(a.out, a.after, a.stall, a.params_file)
    figures = analyse(mcap, t_stop, t_cont)
    if rc is not None:
        figures.update(
            sim_sh_exit=rc,
            load_avg_1min=round(load, 2),
            load_avg_1min_end=round(os.getloadavg()[0], 2),
        )
    for key, value in figures.items():
        print(f'{key}: {value}')
    if a.results:
        write_results(a.results, figures)


if __name__ == '__main__':
    sys.exit(main())
