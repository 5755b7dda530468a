"""Fuzzing the stream decoder in CI.

~40k inputs (random generator + hypothesis), only clean rejections.
"""

from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st
import numpy as np

from raptor_driver.codec import FrameCodec, StreamDecoder
from raptor_driver.frame_spec import load_frame_spec
from raptor_driver.fuzz import check_input, fuzz_input, FuzzTally, random_frame

CODEC = FrameCodec(load_frame_spec())


def test_generated_inputs_keep_invariants():
    rng = np.random.default_rng(20261213)
    decoder, tally = StreamDecoder(CODEC), FuzzTally()
    for _ in range(30_000):
        check_input(CODEC, decoder, fuzz_input(CODEC, rng), int(rng.integers(1, 64)), tally)
    assert tally.inputs == 30_000 and tally.frames > 5_000
    assert decoder.stats.crc_errors > 1_000 and decoder.stats.header_errors > 1_000
    assert tally.max_buffer <= decoder.max_buffer


def test_valid_frame_after_any_generated_input_is_found():
    rng = np.random.default_rng(7)
    for _ in range(2_000):
        decoder = StreamDecoder(CODEC)
        frame = random_frame(CODEC, rng)
        decoder.feed(fuzz_input(CODEC, rng))
        got = decoder.feed(frame)
        assert got and got[-1] == CODEC.decode(frame)


@settings(max_examples=4_000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.one_of(
            st.binary(max_size=80),
            st.sampled_from([random_frame(CODEC, np.random.default_rng(i)) for i in range(16)]),
            st.lists(st.sampled_from(b'\xa5\x5a\x10\x20\x30\x0c\x14\x01'), max_size=40).map(bytes),
        ),
        max_size=6,
    ).map(b''.join),
    st.integers(1, 60),
)
def test_hypothesis_streams_keep_invariants(data, chunk):
    decoder, tally = StreamDecoder(CODEC), FuzzTally()
    check_input(CODEC, decoder, data, chunk, tally)
    check_input(CODEC, decoder, data[::-1], chunk, tally)
