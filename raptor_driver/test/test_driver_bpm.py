"""Bi-Phase Mark codec: line-code rules, round trip at +-3 % clock error, violations counted."""

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from raptor_driver.bpm import (
    bits_to_bytes,
    bpm_decode,
    bpm_encode,
    BpmLine,
    bytes_to_bits,
    oversample,
)

LEAD = 4


@settings(deadline=None)
@given(st.lists(st.integers(0, 1), min_size=1, max_size=200), st.integers(0, 1))
def test_transition_at_every_boundary_and_mid_bit_for_one(bits, start):
    levels = bpm_encode(np.array(bits), start_level=start, lead=LEAD)
    cells = levels[
        LEAD - 1 : LEAD + 2 * len(bits)
    ]  # the level before the first cell, then the cells
    for k, b in enumerate(bits):
        before, first, second = cells[2 * k], cells[2 * k + 1], cells[2 * k + 2]
        assert first != before, f'no boundary transition before bit {k}'
        assert (second != first) == bool(b), f'mid-bit transition wrong for bit {k}'


def test_uart_framing_layout():
    bits = bytes_to_bits(b'\x01\x80')
    assert bits.tolist() == [0, 1, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1]


@settings(max_examples=150, deadline=None)
@given(
    st.binary(min_size=1, max_size=120),
    st.floats(-0.03, 0.03),
    st.floats(0.0, 0.99),
    st.booleans(),
    st.sampled_from([4, 8, 16]),
)
def test_round_trip_with_clock_error(data, rate_error, phase, uart, osr):
    bits = bytes_to_bits(data, uart)
    samples = oversample(bpm_encode(bits), osr, rate_error, phase)
    res = bpm_decode(samples, osr)
    out, framing = bits_to_bytes(res.bits, uart)
    assert out == data and res.violations == 0 and framing == 0
    # Edge times are quantised to one sample over a burst of about 2 * len(bits) * osr samples.
    assert res.half_period == pytest.approx(osr / (1 + rate_error), rel=2.0 / (len(bits) * osr))


@pytest.mark.parametrize('rate_error', [-0.03, 0.0, 0.03])
def test_long_burst_follows_clock(rate_error):
    data = np.random.default_rng(3).integers(0, 256, 2000, dtype=np.uint8).tobytes()
    res = bpm_decode(oversample(bpm_encode(bytes_to_bits(data)), 8, rate_error, 0.5))
    assert bits_to_bytes(res.bits)[0] == data and res.violations == 0


@pytest.mark.parametrize('k', [1, 3, 7])
def test_injected_violations_counted(k):
    """Remove the boundary transition between two 0 bits: one violation each.

    The merged 4-half interval decodes as two 0s, so the data survive; the count shows the fault.
    """
    data = bytes(20)  # data bits all 0: every character has 0-0 boundaries
    bits = bytes_to_bits(data)
    levels = bpm_encode(bits, lead=LEAD)
    rng = np.random.default_rng(k)
    chars = rng.choice(len(data), k, replace=False)
    for c in chars:
        b = 10 * c + 3 + rng.integers(0, 5)  # a boundary between data bits b-1 and b (both 0)
        cell = LEAD + 2 * b
        levels[cell : cell + 2] ^= 1  # the whole bit cell inverted: its leading transition is gone
        levels[cell + 2 :] ^= 1
    res = bpm_decode(oversample(levels, 8, 0.02, 0.25))
    assert res.violations == k
    assert bits_to_bytes(res.bits) == (data, 0)


def test_extra_transition_counted():
    """A flipped half-bit inside a 0 cell adds two transitions: an odd run of halves."""
    levels = bpm_encode(bytes_to_bits(bytes(4)), lead=LEAD)
    levels[LEAD + 2 * 13 + 1] ^= 1  # second half of data bit 2 of character 1
    res = bpm_decode(oversample(levels, 8, -0.02, 0.6))
    assert res.violations >= 1


def test_random_symbol_flips_are_detected_or_counted():
    line = BpmLine(ber=2e-3, rng=np.random.default_rng(7))
    data = bytes(range(64))
    wrong = 0
    for _ in range(100):
        wrong += line.transmit(data) != data
    assert line.stats.symbol_flips > 50
    assert line.stats.violations + line.stats.framing_errors >= wrong > 0


def test_clean_line_is_transparent():
    line = BpmLine(rate_error=-0.025, rng=np.random.default_rng(0))
    data = bytes(range(256))
    assert line.transmit(data) == data and line.stats.violations == 0
