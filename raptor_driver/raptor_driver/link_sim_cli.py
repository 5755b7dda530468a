"""Console script `link_simulator`: run a LinkSimulator until SIGINT/SIGTERM.

Prints one JSON line with the pty paths (and makes the optional symlinks);
SIGUSR1 cuts the link, SIGUSR2 restores it; prints counters every `--stats` s.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict
import json
import os
import signal
import threading

from raptor_driver.link_sim import LinkSimulator, make_link


def main(argv: list[str] | None = None) -> None:
    """Entry point."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument('--baud', type=int, default=115200, help='line rate [bit/s] for pacing')
    ap.add_argument('--ber', type=float, default=0.0, help='half-bit symbol error probability')
    ap.add_argument('--delay', type=float, default=0.0, help='extra one-way latency [s]')
    ap.add_argument('--drop-rate', type=float, default=0.0, help='probability a byte is lost')
    ap.add_argument(
        '--rate-error', type=float, default=0.0, help='transmitter clock error (0.03 = +3 %%)'
    )
    ap.add_argument(
        '--no-line-code', action='store_true', help='relay bytes without the BPM model'
    )
    ap.add_argument('--tap', action='store_true', help='also open a listen-only pty')
    ap.add_argument('--seed', type=int, default=None)
    ap.add_argument('--link-a', help='symlink to create for the topside end')
    ap.add_argument('--link-b', help='symlink to create for the arm end')
    ap.add_argument('--link-tap', help='symlink to create for the tap')
    ap.add_argument(
        '--stats', type=float, default=0.0, help='print counters every STATS s (0: off)'
    )
    args = ap.parse_args(argv)
    sim = LinkSimulator(
        baud=args.baud,
        ber=args.ber,
        delay=args.delay,
        drop_rate=args.drop_rate,
        rate_error=args.rate_error,
        line_code=not args.no_line_code,
        tap=args.tap,
        seed=args.seed,
    )
    done = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: done.set())
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGUSR1, lambda *_: sim.cut())
    signal.signal(signal.SIGUSR2, lambda *_: sim.restore())
    sim.start()
    make_link(sim.port_a, args.link_a)
    make_link(sim.port_b, args.link_b)
    if sim.port_tap:
        make_link(sim.port_tap, args.link_tap)
    print(
        json.dumps(
            {
                'port_a': sim.port_a,
                'port_b': sim.port_b,
                'port_tap': sim.port_tap,
                'pid': os.getpid(),
            }
        ),
        flush=True,
    )
    try:
        while not done.wait(args.stats if args.stats > 0 else 1.0):
            if args.stats > 0:
                print(
                    json.dumps({k: asdict(v) for k, v in sim.stats.items()} | {'cut': sim.is_cut}),
                    flush=True,
                )
    finally:
        sim.stop()
        for link in (args.link_a, args.link_b, args.link_tap):
            make_link(None, link)
