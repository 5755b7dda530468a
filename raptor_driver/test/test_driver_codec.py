"""Encoder/decoder properties: identity, single-bit errors rejected, resync after garbage."""

from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

from raptor_driver.codec import FrameCodec, FrameError, StreamDecoder
from raptor_driver.frame_spec import load_frame_spec

SPEC = load_frame_spec()
CODEC = FrameCodec(SPEC)


def _raw_fields(message):
    """Strategy: raw integers for every field of `message`."""
    parts = {}
    for f in SPEC.messages[message].fields:
        ints = st.integers(f.raw_min, f.raw_max)
        parts[f.name] = st.tuples(*[ints] * f.count) if f.count > 1 else ints
    return st.fixed_dictionaries(parts)


frames = st.sampled_from(sorted(SPEC.messages)).flatmap(
    lambda m: st.tuples(st.just(m), _raw_fields(m), st.integers(0, 255), st.integers(0, 255))
)


@settings(deadline=None)
@given(frames)
def test_encode_decode_identity(case):
    message, fields, seq, address = case
    data = CODEC.encode_raw(message, fields, seq, address)
    assert len(data) == SPEC.frame_len(message)
    frame = CODEC.decode(data)
    assert (frame.message, frame.seq, frame.address, dict(frame.fields)) == (
        message,
        seq,
        address,
        fields,
    )
    assert StreamDecoder(CODEC).feed(data) == [frame]


@settings(deadline=None)
@given(st.lists(st.floats(-3000.0, 3000.0), min_size=6, max_size=6), st.floats(-1.0, 1.0))
def test_si_round_trip_within_half_a_step(efforts, jaw_rate):
    frame = CODEC.decode(CODEC.encode('joint_command', {'effort': efforts, 'jaw_rate': jaw_rate}))
    back = CODEC.value(frame, 'effort')
    assert all(abs(a - b) <= 0.05 + 1e-9 for a, b in zip(back, efforts))
    assert abs(CODEC.value(frame, 'jaw_rate') - jaw_rate) <= 0.005 + 1e-9


@settings(deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(0.0, 0.2))
def test_jaw_fields_round_trip_in_position_command_and_telemetry(jaw_rate, opening):
    """The jaw rate (steps of 0.01) in the position command, the opening (10 um) in the telemetry.

    Full open/close (+-1) and the jaw's whole stroke (0 .. 0.2 m) fit.
    """
    command = CODEC.decode(
        CODEC.encode(
            'joint_position_command',
            {'position': [0.1] * 6, 'velocity': [0.0] * 6, 'jaw_rate': jaw_rate},
        )
    )
    assert abs(CODEC.value(command, 'jaw_rate') - jaw_rate) <= 0.005 + 1e-9
    telemetry = CODEC.decode(
        CODEC.encode(
            'joint_telemetry', {'position': [0.0] * 6, 'status': set(), 'jaw_opening': opening}
        )
    )
    assert abs(CODEC.value(telemetry, 'jaw_opening') - opening) <= 5e-6 + 1e-12


@settings(max_examples=60, deadline=None)
@given(frames)
def test_every_single_bit_error_rejected(case):
    data = CODEC.encode_raw(*case)
    for bit in range(8 * len(data)):
        bad = bytearray(data)
        bad[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(FrameError):
            CODEC.decode(bytes(bad))
        dec = StreamDecoder(CODEC)
        assert dec.feed(bytes(bad)) == [], f'bit {bit}'
        assert (
            dec.stats.crc_errors + dec.stats.header_errors + dec.stats.bytes_discarded > 0
            or len(dec)
        )


@settings(deadline=None)
@given(st.binary(max_size=300), frames, st.integers(1, 40))
def test_garbage_then_valid_frame_is_decoded(garbage, case, chunk):
    data = CODEC.encode_raw(*case)
    dec = StreamDecoder(CODEC)
    stream = garbage + data
    got = dec.feed_iter(stream[i : i + chunk] for i in range(0, len(stream), chunk))
    expected = CODEC.decode(data)
    assert got and got[-1] == expected
    assert len(dec) <= dec.max_buffer
    if not garbage:
        assert got == [expected] and dec.stats.bytes_discarded == 0


@settings(deadline=None)
@given(frames, st.integers(1, 26))
def test_cut_frame_then_valid_frame(case, cut):
    data = CODEC.encode_raw(*case)
    cut = min(cut, len(data) - 1)
    dec = StreamDecoder(CODEC)
    assert dec.feed(data[:cut] + data) == [CODEC.decode(data)]


def test_drop_partial_releases_a_stalled_candidate():
    dec = StreamDecoder(CODEC)
    telemetry = CODEC.encode(
        'joint_telemetry', {'position': [0.0] * 6, 'status': set(), 'jaw_opening': 0.0}, 1
    )
    beat = CODEC.encode('heartbeat', {'arm_state': 'armed'}, 2)
    assert dec.feed(telemetry[:10] + beat[:6]) == []  # a cut frame, then the start of another
    assert dec.drop_partial() == [] and dec.buffered == beat[:6]
    assert dec.feed(beat[6:]) == [CODEC.decode(beat)]


def test_counters_and_values():
    dec = StreamDecoder(CODEC)
    good = CODEC.encode(
        'joint_telemetry',
        {'position': [0.5] * 6, 'status': {'brakes_on'}, 'jaw_opening': 0.1},
        seq=9,
    )
    bad = bytearray(good)
    bad[10] ^= 0x04
    got = dec.feed(b'\x00\x01\x02' + bytes(bad) + good)
    assert [f.seq for f in got] == [9]
    assert dec.stats.crc_errors == 1 and dec.stats.resyncs == 1 and dec.stats.frames == 1
    assert dec.stats.bytes_discarded == 3 + len(bad)
    assert CODEC.value(got[0], 'status') == frozenset({'brakes_on'})
    scale = SPEC.messages['joint_telemetry'].field('position').scale
    assert all(abs(p - 0.5) < scale for p in CODEC.value(got[0], 'position'))


@pytest.mark.parametrize(
    'values, match',
    [
        ({'effort': [1e6] + [0.0] * 5, 'jaw_rate': 0.0}, 'outside the field range'),
        ({'effort': [float('nan')] + [0.0] * 5, 'jaw_rate': 0.0}, 'not finite'),
        ({'effort': [0.0] * 5, 'jaw_rate': 0.0}, 'expected 6 values'),
        ({'effort': [0.0] * 6}, "missing field 'jaw_rate'"),
        (
            {'effort': [0.0] * 6, 'jaw_rate': 1.5},
            'jaw_rate: 1.5 outside the field range -1.28..1.27',
        ),
        ({'effort': [0.0] * 6, 'jaw_rate': -2.0}, 'jaw_rate: -2.0 outside the field range'),
        ({'effort': [0.0] * 6, 'jaw_rate': float('inf')}, 'jaw_rate: inf is not finite'),
        ({}, 'missing field'),
    ],
)
def test_encode_refuses_bad_values(values, match):
    with pytest.raises(FrameError, match=match):
        CODEC.encode('joint_command', values)


@pytest.mark.parametrize(
    'opening, match',
    [
        (0.5, 'outside the field range'),
        (-0.4, 'outside the field range'),
        (float('nan'), 'not finite'),
    ],
)
def test_encode_refuses_a_jaw_opening_outside_its_field(opening, match):
    with pytest.raises(FrameError, match=f'jaw_opening: .*{match}'):
        CODEC.encode(
            'joint_telemetry', {'position': [0.0] * 6, 'status': set(), 'jaw_opening': opening}
        )
