"""Fuzz the RS-485 stream decoder with a million generated inputs (default).

Inputs from raptor_driver.fuzz.fuzz_input (garbage, valid / bit-flipped / cut /
shifted frames, header-alphabet noise) are fed in random chunks to one
long-lived decoder; every input is checked with check_input (only Frames of
known types, each present in the stream; bounded buffer; every byte accounted
for). Any other exception is a failure. Writes benchmarks/results/driver_fuzz.json.

    .venv/bin/python benchmarks/fuzz_driver_decoder.py [--inputs 1000000] [--seed 1]
"""

from __future__ import annotations

import argparse
from dataclasses import asdict
import json
from pathlib import Path
import time
import traceback

from bench_common import write_results
import numpy as np

from raptor_driver.codec import FrameCodec, StreamDecoder
from raptor_driver.frame_spec import load_frame_spec
from raptor_driver.fuzz import check_input, fuzz_input, FuzzTally


def main() -> None:
    """Run the fuzz loop, print progress, write the JSON summary."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument('--inputs', type=int, default=1_000_000)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument(
        '--out', type=Path, default=Path(__file__).parent / 'results' / 'driver_fuzz.json'
    )
    args = ap.parse_args()
    codec = FrameCodec(load_frame_spec())
    rng = np.random.default_rng(args.seed)
    decoder, tally = StreamDecoder(codec), FuzzTally()
    failures: list[str] = []
    t0 = time.perf_counter()
    for i in range(args.inputs):
        data = fuzz_input(codec, rng)
        try:
            check_input(codec, decoder, data, int(rng.integers(1, 64)), tally)
        except Exception:  # noqa: BLE001 - any exception is a finding, recorded with its input
            failures.append(f'input {i} ({data.hex()}):\n{traceback.format_exc()}')
            decoder, tally = StreamDecoder(codec), FuzzTally()
            if len(failures) >= 10:
                break
        if (i + 1) % 100_000 == 0:
            print(
                f'{i + 1} inputs, {time.perf_counter() - t0:.0f} s, {tally.frames} frames, '
                f'{len(failures)} failures',
                flush=True,
            )
    elapsed = time.perf_counter() - t0
    result = {
        'inputs': tally.inputs,
        'seed': args.seed,
        'bytes': tally.bytes,
        'frames_decoded': tally.frames,
        'max_buffer_bytes': tally.max_buffer,
        'buffer_bound_bytes': decoder.max_buffer,
        'decoder_stats': asdict(decoder.stats),
        'failures': len(failures),
        'seconds': round(elapsed, 1),
        'inputs_per_second': round(tally.inputs / elapsed),
    }
    print(json.dumps(result, indent=2))
    for f in failures:
        print(f)
    write_results(args.out, result)
    raise SystemExit(1 if failures else 0)


if __name__ == '__main__':
    main()
