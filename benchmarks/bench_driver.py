"""Benchmarks of raptor_driver: codec and BPM throughput, achieved poll cycle over ptys.

- Frames encoded / decoded per second (per message type; stream decoding).
- Bytes per second through the BPM line model (encode, sample, clock recovery, decode).
- Poll cycle: a DriverCore master in this process, the link simulator (pacing
  bytes at the baud rate on one half-duplex line) and an ArmEmulatorCore in
  separate processes, polling back to back (joint_command -> joint_telemetry),
  against the wire limit (command + telemetry frame bits at the baud rate).
  Also straight over one pty (no pacing): the software/OS overhead per cycle.

    .venv/bin/python benchmarks/bench_driver.py [--seconds 5]
        [--out benchmarks/results/driver.json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
from pathlib import Path
import platform
import select
import time
import tty

from bench_common import write_results
import numpy as np

from raptor_driver.bpm import BpmLine
from raptor_driver.codec import FrameCodec, StreamDecoder
from raptor_driver.driver_config import DriverConfig
from raptor_driver.driver_core import DriverCore
from raptor_driver.frame_spec import load_frame_spec
from raptor_driver.fuzz import random_frame
from raptor_driver.link_sim import LinkSimulator
from raptor_driver.transport import SerialTransport, wire_time


def _rate(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return n / (time.perf_counter() - t0)


def bench_codec(codec: FrameCodec) -> dict:
    """Encode (SI and raw), decode, and stream-decode rates [frames/s]."""
    out = {}
    values = {
        'joint_command': {'effort': [12.3, -45.6, 7.8, 0.1, -0.2, 3.0], 'jaw_rate': 0.5},
        'joint_position_command': {
            'position': [0.1, -0.2, 0.3, 0.4, -1.5, 2.0],
            'velocity': [0.1, 0.0, -0.1, 0.2, 0.0, 0.0],
            'jaw_rate': -1.0,
        },
        'joint_telemetry': {
            'position': [0.1, -0.2, 0.3, 0.4, -1.5, 2.0],
            'status': {'armed'},
            'jaw_opening': 0.05,
        },
        'heartbeat': {'arm_state': 'armed'},
    }
    for name, v in values.items():
        frame = codec.encode(name, v, 1)
        raw = codec.decode(frame).fields
        out[name] = {
            'frame_bytes': len(frame),
            'encode_si_per_s': round(_rate(lambda: codec.encode(name, v, 1), 20000)),
            'encode_raw_per_s': round(_rate(lambda: codec.encode_raw(name, raw, 1), 20000)),
            'decode_per_s': round(_rate(lambda: codec.decode(frame), 20000)),
        }
    rng = np.random.default_rng(0)
    stream = b''.join(random_frame(codec, rng) for _ in range(20000))
    dec = StreamDecoder(codec)
    t0 = time.perf_counter()
    for i in range(0, len(stream), 256):
        dec.feed(stream[i : i + 256])
    dt = time.perf_counter() - t0
    out['stream_decode'] = {
        'frames_per_s': round(dec.stats.frames / dt),
        'bytes_per_s': round(len(stream) / dt),
    }
    return out


def bench_bpm() -> dict:
    """BPM line model throughput [payload bytes/s]: a 30-byte frame (telemetry), a 1 kB burst."""
    line = BpmLine(ber=1e-4, rate_error=0.01, rng=np.random.default_rng(1))
    out = {}
    for n in (30, 1024):
        data = bytes(range(256)) * (n // 256) + bytes(n % 256)
        reps = 2000 if n == 30 else 200
        out[f'{n}_bytes_per_s'] = round(_rate(lambda: line.transmit(data), reps) * n)
    return out


def _responder(port: str, baud: int, stop: mp.Event) -> None:
    """Arm side in its own process: an ArmEmulatorCore on the plant."""
    from raptor_driver.emulator_core import ArmEmulatorCore
    from raptor_dynamics.model import RaptorModel
    from raptor_dynamics.plant import FixedStepPlant

    codec = FrameCodec(load_frame_spec())
    model = RaptorModel.default()
    plant = FixedStepPlant(model)
    plant.reset(model.q_init)
    core = ArmEmulatorCore(codec, plant, hold_timeout=0.05, t0=time.monotonic())
    t = SerialTransport(port, baud)
    try:
        while not stop.is_set():
            data = t.read(0.05)
            for r in core.receive(data, time.monotonic()) if data else []:
                t.write(r.data)
    except (
        OSError
    ):  # the master end closed first at the end of a run (pyserial errors are OSErrors)
        pass
    t.close()


class _PtyMaster:
    """The master end of a pty as a transport (no line, no pacing: software overhead only)."""

    def __init__(self) -> None:
        self.fd, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.slave_path = os.ttyname(self._slave)

    def write(self, data: bytes) -> None:
        os.write(self.fd, data)

    def read(self, timeout: float) -> bytes:
        ready, _, _ = select.select([self.fd], [], [], timeout)
        return os.read(self.fd, 4096) if ready else b''

    def close(self) -> None:
        os.close(self.fd)
        os.close(self._slave)


def bench_poll(baud: int, seconds: float, line_code: bool, paced: bool = True) -> dict:
    """Back-to-back polling of an emulator process.

    paced: through the link simulator (its own process), which holds every byte
    for its wire time at `baud` on one half-duplex line. Not paced: straight over
    one pty, which carries bytes at memory speed, so the cycle is the software
    and OS overhead alone.
    """
    codec = FrameCodec(load_frame_spec())
    spec = codec.spec
    limit = wire_time(spec.frame_len('joint_command') + spec.frame_len('joint_telemetry'), baud)
    ctx = mp.get_context('spawn')
    stop = ctx.Event()
    sim_proc = None
    if paced:
        ports: mp.Queue = ctx.Queue()
        sim_proc = ctx.Process(target=_run_sim, args=(baud, line_code, ports, stop), daemon=True)
        sim_proc.start()
        port_a, port_b = ports.get(timeout=20)
        port = SerialTransport(port_a, baud)
    else:
        port = _PtyMaster()
        port_b = port.slave_path
    emu = ctx.Process(target=_responder, args=(port_b, baud, stop), daemon=True)
    emu.start()
    cfg = DriverConfig(
        cycle_period=1e-6,
        response_timeout=max(0.02, 5 * limit),
        turnaround=0.0,
        link_timeout=1.0,
        command_timeout=1.0,
    )
    core = DriverCore(codec, cfg, t0=time.monotonic())
    effort = [10.0, -20.0, 5.0, 1.0, 0.5, -0.5]
    round_trips: list[float] = []

    def run(until: float) -> None:
        while time.monotonic() < until:
            now = time.monotonic()
            core.set_effort(effort, now)
            frame = core.poll(now)
            if frame:
                port.write(frame)
            data = port.read(max(0.0, min(core.next_wake() - time.monotonic(), 0.05)))
            now = time.monotonic()
            if data and core.receive(data, now):
                round_trips.append(core.schedule.stats.last_round_trip)
            core.update(now)

    end = time.monotonic() + 10
    while core.last_telemetry is None and time.monotonic() < end:
        run(time.monotonic() + 0.05)
    assert core.request_arm(True, time.monotonic())[0], 'no telemetry from the emulator'
    run(time.monotonic() + 0.5)  # warm up
    round_trips.clear()
    s0 = (
        core.schedule.stats.responses,
        core.counters.commands_sent,
        time.monotonic(),
        core.schedule.stats.timeouts,
    )
    run(time.monotonic() + seconds)
    s = core.schedule.stats
    responses, commands, t1 = (
        s.responses - s0[0],
        core.counters.commands_sent - s0[1],
        time.monotonic(),
    )
    timeouts = s.timeouts - s0[3]
    stop.set()
    emu.join(5)
    if sim_proc:
        sim_proc.join(5)
    port.close()
    achieved = (t1 - s0[2]) / max(responses, 1)
    p50, p99 = (float(x) for x in np.percentile(np.array(round_trips) * 1e3, [50, 99]))
    rtt = {'round_trip_p50_ms': round(p50, 4), 'round_trip_p99_ms': round(p99, 4)}
    if not paced:
        return {
            'baud': baud,
            'paced': False,
            'overhead_cycle_ms': round(achieved * 1e3, 4),
            'wire_limit_cycle_ms': round(limit * 1e3, 4),
            'efficiency_if_not_overlapped': round(limit / (limit + achieved), 3),
            'responses': responses,
            'timeouts': timeouts,
            **rtt,
        }
    return {
        'baud': baud,
        'paced': True,
        'line_code': line_code,
        'wire_limit_cycle_ms': round(limit * 1e3, 4),
        'wire_limit_hz': round(1 / limit, 1),
        'achieved_cycle_ms': round(achieved * 1e3, 4),
        'achieved_hz': round(1 / achieved, 1),
        'efficiency': round(limit / achieved, 3),
        'commands_sent': commands,
        'responses': responses,
        'timeouts': timeouts,
        **rtt,
    }


def _run_sim(baud: int, line_code: bool, ports: mp.Queue, stop: mp.Event) -> None:
    with LinkSimulator(baud=baud, line_code=line_code, seed=0) as sim:
        ports.put((sim.port_a, sim.port_b))
        stop.wait()


def main() -> None:
    """Run every benchmark, print and write the JSON."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument('--seconds', type=float, default=5.0, help='duration of each poll-cycle run')
    ap.add_argument('--out', type=Path, default=Path(__file__).parent / 'results' / 'driver.json')
    args = ap.parse_args()
    codec = FrameCodec(load_frame_spec())
    result = {
        'machine': {
            'cpus': os.cpu_count(),
            'python': platform.python_version(),
            'load_avg_1min': round(os.getloadavg()[0], 2),
        }
    }
    result['codec'] = bench_codec(codec)
    print(json.dumps(result['codec'], indent=1), flush=True)
    result['bpm_line'] = bench_bpm()
    print(json.dumps(result['bpm_line']), flush=True)
    result['poll'] = []
    runs = (
        (115200, False, True),
        (1_000_000, False, True),
        (115200, True, True),
        (115200, False, False),
        (1_000_000, False, False),
    )
    for baud, line_code, paced in runs:
        r = bench_poll(baud, args.seconds, line_code, paced)
        print(json.dumps(r), flush=True)
        result['poll'].append(r)
    result['machine']['load_avg_1min_end'] = round(os.getloadavg()[0], 2)
    write_results(args.out, result)


if __name__ == '__main__':
    main()
