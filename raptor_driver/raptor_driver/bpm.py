"""Bi-Phase Mark (FM-1) line code, UART character framing and a noisy line model (pure core).

Bits go on the line as half-bit symbol levels: the level toggles at every bit
boundary and also mid-bit for a 1. A burst is `lead` idle half-bits at the start
level, the bits, a closing boundary transition, then `lead` idle half-bits.

Character framing (`uart=True`, the default): each byte is start bit 0, eight
data bits LSB first, stop bit 1 (10 bits per byte, as a UART feeding an RS-485
transceiver). With `uart=False` the bytes' bits go raw, LSB first, 8 per byte.

The receiver samples the level `samples_per_half` times per nominal half-bit.
Clock recovery measures the time between transitions, classifies each interval
as a half (1) or full (2) bit against a local estimate of the half-bit period
(a running mean over `clock_window` intervals, so a rate error of several per
cent is followed), and pairs halves into 1s. Code violations: an interval that
is neither a half nor a full bit within `tolerance`, or an odd number of halves
between two boundaries.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

UART_BITS = 10


def bytes_to_bits(data: bytes, uart: bool = True) -> np.ndarray:
    """Line bits (uint8 0/1) of `data`: LSB first, with start/stop bits if `uart`."""
    raw = np.unpackbits(np.frombuffer(bytes(data), dtype=np.uint8), bitorder='little')
    if not uart:
        return raw
    frames = np.empty((len(data), UART_BITS), dtype=np.uint8)
    frames[:, 0] = 0
    frames[:, 1:9] = raw.reshape(-1, 8)
    frames[:, 9] = 1
    return frames.ravel()


def bits_to_bytes(bits: np.ndarray, uart: bool = True) -> tuple[bytes, int]:
    """Bytes from line bits and the count of framing errors (stop bit 0: byte dropped).

    With `uart`, 1s between characters are idle and a 0 is a start bit.
    """
    bits = np.asarray(bits, dtype=np.uint8)
    if not uart:
        n = len(bits) // 8 * 8
        return np.packbits(bits[:n], bitorder='little').tobytes(), 0
    n = len(bits)
    if (
        n % UART_BITS == 0
        and not bits[0::UART_BITS].any()
        and bits[UART_BITS - 1 :: UART_BITS].all()
    ):
        return np.packbits(bits.reshape(-1, UART_BITS)[:, 1:9], bitorder='little').tobytes(), 0
    out = bytearray()
    errors = 0
    starts = np.flatnonzero(bits == 0)
    i, k = 0, 0
    while k < len(starts):
        i = starts[k]
        if i + UART_BITS > n:
            break
        if bits[i + UART_BITS - 1]:
            out.append(int(np.packbits(bits[i + 1 : i + 9], bitorder='little')[0]))
        else:
            errors += 1
        k = np.searchsorted(starts, i + UART_BITS)
    return bytes(out), errors


def bpm_encode(bits: np.ndarray, start_level: int = 1, lead: int = 4) -> np.ndarray:
    """Half-bit symbol levels (uint8 0/1) for `bits`, framed by `lead` idle half-bits."""
    bits = np.asarray(bits, dtype=np.uint8)
    transitions = np.zeros(2 * len(bits) + 1, dtype=np.uint8)
    transitions[0::2] = 1
    transitions[1::2] = bits
    levels = (start_level + np.cumsum(transitions)) & 1
    return np.concatenate(
        [
            np.full(lead, start_level & 1, dtype=np.uint8),
            levels.astype(np.uint8),
            np.full(max(lead - 1, 0), levels[-1], dtype=np.uint8),
        ]
    )


def oversample(
    levels: np.ndarray, samples_per_half: int = 8, rate_error: float = 0.0, phase: float = 0.0
) -> np.ndarray:
    """Return the receiver's samples of a symbol stream sent `rate_error` (e.g. 0.03) fast.

    A half-bit lasts samples_per_half / (1 + rate_error) samples; `phase` in half-bits.
    """
    step = (1.0 + rate_error) / samples_per_half
    n = int((len(levels) - phase) / step)
    idx = np.minimum((np.arange(n) * step + phase).astype(np.int64), len(levels) - 1)
    return np.asarray(levels, dtype=np.uint8)[idx]


@dataclass
class BpmResult:
    """Decoder output: line bits, code violations and the recovered half-bit period [samples]."""

    bits: np.ndarray
    violations: int
    half_period: float


def bpm_decode(
    samples: np.ndarray,
    samples_per_half: int = 8,
    tolerance: float = 0.3,
    clock_window: int = 64,
    max_gap_bits: int = 2 * UART_BITS,
) -> BpmResult:
    """Recover bits from an oversampled level stream (see the module docstring).

    A violating interval of n half-bits stands for min(n // 2, max_gap_bits) 0s.
    """
    s = np.asarray(samples, dtype=np.int8)
    edges = np.flatnonzero(s[1:] != s[:-1]) + 1
    if len(edges) < 2:
        return BpmResult(np.zeros(0, dtype=np.uint8), 0, float(samples_per_half))
    d = np.diff(edges).astype(np.float64)
    n0 = np.rint(d / samples_per_half)
    ok0 = (n0 == 1) | (n0 == 2)
    # Local clock: running sums of duration and half-bit count over good intervals.
    w = min(clock_window, len(d))
    kernel = np.ones(w)
    dur = np.convolve(np.where(ok0, d, 0.0), kernel, mode='same')
    cnt = np.convolve(np.where(ok0, n0, 0.0), kernel, mode='same')
    period = np.where(cnt > 0, dur / np.maximum(cnt, 1.0), float(samples_per_half))
    r = d / period
    n = np.rint(r)
    good = ((n == 1) | (n == 2)) & (np.abs(r - n) <= tolerance)
    half = good & (n == 1)
    sep = ~half  # full bits and violations end a run of halves
    # Position of each half within its run (0-based): halves at odd positions close a 1.
    run_id = np.cumsum(sep)
    run_start = np.flatnonzero(np.r_[True, sep[:-1] | (run_id[1:] != run_id[:-1])])
    run_of = np.searchsorted(run_start, np.arange(len(d)), side='right') - 1
    pos = np.arange(len(d)) - run_start[run_of]
    counts = np.where(good & (n == 2), 1, 0)
    counts = np.where(half & (pos % 2 == 1), 1, counts)
    bad = ~good
    counts = np.where(bad, np.minimum(n // 2, max_gap_bits).astype(np.int64), counts)
    values = np.where(half, 1, 0).astype(np.uint8)
    bits = np.repeat(values, counts.astype(np.int64))
    # Odd runs of halves (a lost or extra transition) are violations too.
    run_len = (
        np.bincount(run_id[half], minlength=run_id[-1] + 1) if half.any() else np.zeros(1, int)
    )
    violations = int(bad.sum() + np.count_nonzero(run_len % 2))
    mean_period = float(dur.sum() / cnt.sum()) if cnt.sum() else float(samples_per_half)
    return BpmResult(bits, violations, mean_period)


@dataclass
class LineStats:
    """Counters of a BpmLine."""

    bytes_in: int = 0
    bytes_out: int = 0
    symbols: int = 0
    symbol_flips: int = 0
    violations: int = 0
    framing_errors: int = 0


@dataclass
class BpmLine:
    """A noisy BPM line: encode, flip half-bit symbols with probability `ber`, sample, decode.

    `ber` is the probability that one half-bit symbol is received inverted.
    """

    ber: float = 0.0
    rate_error: float = 0.0
    samples_per_half: int = 8
    uart: bool = True
    rng: np.random.Generator = field(default_factory=np.random.default_rng)
    stats: LineStats = field(default_factory=LineStats)

    def transmit(self, data: bytes) -> bytes:
        """Return what the far end's UART delivers for `data` sent as one burst."""
        if not data:
            return b''
        levels = bpm_encode(bytes_to_bits(data, self.uart))
        self.stats.bytes_in += len(data)
        self.stats.symbols += len(levels)
        if self.ber > 0:
            k = self.rng.binomial(len(levels), self.ber)
            if k:
                where = self.rng.integers(0, len(levels), k)
                levels[where] ^= 1
                self.stats.symbol_flips += k
        phase = float(self.rng.random()) if self.ber > 0 or self.rate_error else 0.0
        res = bpm_decode(
            oversample(levels, self.samples_per_half, self.rate_error, phase),
            self.samples_per_half,
        )
        out, framing = bits_to_bytes(res.bits, self.uart)
        self.stats.violations += res.violations
        self.stats.framing_errors += framing
        self.stats.bytes_out += len(out)
        return out
