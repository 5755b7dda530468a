"""Fuzzing of the stream decoder: input generators and the invariants every input must keep.

Used by the CI test (tens of thousands of inputs) and by
benchmarks/fuzz_driver_decoder.py (the million-input run).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from raptor_driver.codec import Frame, FrameCodec, StreamDecoder


class FuzzFailure(AssertionError):
    """An invariant of the stream decoder was broken."""


def random_frame(codec: FrameCodec, rng: np.random.Generator) -> bytes:
    """Return a valid frame of a random type with random raw fields, sequence and address."""
    msgs = list(codec.spec.messages.values())
    msg = msgs[rng.integers(len(msgs))]
    fields = {}
    for f in msg.fields:
        vals = tuple(int(v) for v in rng.integers(f.raw_min, f.raw_max, f.count, endpoint=True))
        fields[f.name] = vals if f.count > 1 else vals[0]
    return codec.encode_raw(msg.name, fields, int(rng.integers(256)), int(rng.integers(256)))


def fuzz_input(codec: FrameCodec, rng: np.random.Generator) -> bytes:
    """One input: garbage, frames, mutated/cut frames or header-alphabet noise, mixed."""
    spec = codec.spec
    alphabet = np.frombuffer(
        spec.sync
        + bytes(m.id for m in spec.messages.values())
        + bytes(m.payload_len for m in spec.messages.values())
        + b'\x00\x01\xff',
        dtype=np.uint8,
    )
    parts = []
    for _ in range(int(rng.integers(1, 5))):
        kind = int(rng.integers(6))
        if kind == 0:
            parts.append(rng.integers(0, 256, int(rng.integers(0, 120)), dtype=np.uint8).tobytes())
        elif kind == 1:
            parts.append(random_frame(codec, rng))
        elif kind == 2:  # bit flips
            b = bytearray(random_frame(codec, rng))
            for bit in rng.integers(0, 8 * len(b), int(rng.integers(1, 4))):
                b[bit // 8] ^= 1 << int(bit % 8)
            parts.append(bytes(b))
        elif kind == 3:  # cut frame
            b = random_frame(codec, rng)
            parts.append(b[: int(rng.integers(1, len(b)))])
        elif kind == 4:  # header-alphabet noise: many false syncs and plausible headers
            parts.append(rng.choice(alphabet, int(rng.integers(1, 80))).tobytes())
        else:  # byte insert/delete inside a frame
            b = bytearray(random_frame(codec, rng))
            i = int(rng.integers(len(b)))
            if rng.random() < 0.5:
                del b[i]
            else:
                b.insert(i, int(rng.integers(256)))
            parts.append(bytes(b))
    return b''.join(parts)


@dataclass
class FuzzTally:
    """What a fuzz run over one decoder saw."""

    inputs: int = 0
    bytes: int = 0
    frames: int = 0
    framed_bytes: int = 0
    max_buffer: int = 0


def check_input(
    codec: FrameCodec, decoder: StreamDecoder, data: bytes, chunk: int, tally: FuzzTally
) -> list[Frame]:
    """Feed `data` in chunks of `chunk` bytes; raise FuzzFailure if an invariant breaks.

    Invariants: only Frame objects of known types come out, each re-encodes to
    bytes present in the stream (buffered leftover + input); the buffer stays
    within its bound; every byte is accounted for (in a frame, discarded or
    still buffered). `tally` must belong to this decoder.
    """
    stream = decoder.buffered + data
    out: list[Frame] = []
    for i in range(0, max(len(data), 1), chunk):
        out += decoder.feed(data[i : i + chunk])
        if len(decoder) > decoder.max_buffer:
            raise FuzzFailure(f'buffer {len(decoder)} B over its bound {decoder.max_buffer} B')
        tally.max_buffer = max(tally.max_buffer, len(decoder))
    for f in out:
        if not isinstance(f, Frame) or f.message not in codec.spec.messages:
            raise FuzzFailure(f'unexpected output {f!r}')
        if codec.encode_raw(f.message, f.fields, f.seq, f.address) not in stream:
            raise FuzzFailure(f'decoded frame {f} is not in the stream')
    tally.inputs += 1
    tally.bytes += len(data)
    tally.frames += len(out)
    tally.framed_bytes += sum(codec.spec.frame_len(f.message) for f in out)
    s = decoder.stats
    if s.bytes_in != tally.framed_bytes + s.bytes_discarded + len(decoder):
        raise FuzzFailure(
            f'bytes unaccounted: in {s.bytes_in}, framed {tally.framed_bytes}, '
            f'discarded {s.bytes_discarded}, buffered {len(decoder)}'
        )
    return out
