"""Transport on loop:// and ptys; the link simulator relays, paces, corrupts and cuts."""

import time

import pytest

from raptor_driver.codec import FrameCodec, StreamDecoder
from raptor_driver.frame_spec import load_frame_spec
from raptor_driver.link_sim import LinkSimulator
from raptor_driver.transport import SerialTransport, wire_time

CODEC = FrameCodec(load_frame_spec())


def _read_until(port, n, timeout=2.0):
    out = b''
    end = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < end:
        out += port.read(0.05)
    return out


def test_loop_url_round_trip():
    t = SerialTransport('loop://', 115200)
    t.write(b'hello')
    assert _read_until(t, 5) == b'hello'
    assert t.read(0.01) == b''
    t.close()


def test_rs485_mode_refused_clearly_on_a_pty():
    with LinkSimulator() as sim:
        with pytest.raises(OSError, match='RS-485'):
            SerialTransport(sim.port_a, 115200, rs485=True)


def test_bad_url_is_a_clear_error():
    with pytest.raises(OSError, match='cannot open serial port'):
        SerialTransport('/dev/does-not-exist-raptor', 115200)


def test_clean_link_both_directions_and_wire_time():
    with LinkSimulator(baud=9600, tap=True, seed=1) as sim:
        a, b = SerialTransport(sim.port_a, 9600), SerialTransport(sim.port_b, 9600)
        tap = SerialTransport(sim.port_tap, 9600)
        frame = CODEC.encode('heartbeat', {'arm_state': 'armed'}, seq=1)
        t0 = time.monotonic()
        a.write(frame)
        got = _read_until(b, len(frame))
        elapsed = time.monotonic() - t0
        assert got == frame
        assert elapsed >= wire_time(len(frame), 9600) * 0.95  # paced at the line rate
        b.write(frame[::-1])
        assert _read_until(a, len(frame)) == frame[::-1]
        assert _read_until(tap, 2 * len(frame)) == frame + frame[::-1]
        for p in (a, b, tap):
            p.close()


def test_cut_loses_everything_until_restored():
    with LinkSimulator(baud=115200, seed=2) as sim:
        a, b = SerialTransport(sim.port_a, 115200), SerialTransport(sim.port_b, 115200)
        sim.cut()
        a.write(b'lost bytes')
        assert _read_until(b, 1, timeout=0.2) == b''
        sim.restore()
        a.write(b'kept')
        assert _read_until(b, 4) == b'kept'
        assert sim.stats['a_to_b'].bytes_lost_cut == 10
        a.close()
        b.close()


def test_noisy_link_corrupts_but_decoder_only_passes_good_frames():
    with LinkSimulator(baud=1_000_000, ber=2e-3, seed=3) as sim:
        a, b = SerialTransport(sim.port_a, 1_000_000), SerialTransport(sim.port_b, 1_000_000)
        dec = StreamDecoder(CODEC)
        sent = {}
        got = []
        for seq in range(200):
            frame = CODEC.encode(
                'joint_command',
                {'effort': [seq * 0.1, -seq, 0, 1, 2, 3], 'jaw_rate': 0.5},
                seq=seq,
            )
            sent[seq] = CODEC.decode(frame)
            a.write(frame)
            got += dec.feed(b.read(0.003))
        got += dec.feed(_read_until(b, 10**6, timeout=0.3))
        stats = sim.stats['a_to_b']
        assert stats.line.symbol_flips > 100
        assert 0 < len(got) < 200
        assert all(f == sent[f.seq] for f in got)  # nothing corrupt passes
        assert dec.stats.crc_errors + dec.stats.header_errors > 0
        a.close()
        b.close()


def _inverted(data: bytes) -> bytes:
    return bytes(b ^ 0xFF for b in data)


def test_an_in_process_device_answers_behind_the_line_at_its_rate():
    """The arm end as a function: each burst reaches it, its answer goes back on the line."""
    heard = []

    def device(data: bytes, now: float) -> bytes:
        heard.append(data)
        return _inverted(data)

    with LinkSimulator(baud=9600, tap=True, seed=4, device=device) as sim:
        assert sim.port_b is None
        a, tap = SerialTransport(sim.port_a, 9600), SerialTransport(sim.port_tap, 9600)
        frame = CODEC.encode('heartbeat', {'arm_state': 'armed'}, seq=1)
        t0 = time.monotonic()
        a.write(frame)
        back = _read_until(a, len(frame))
        elapsed = time.monotonic() - t0
        assert b''.join(heard) == frame and back == _inverted(frame)
        assert elapsed >= 2 * wire_time(len(frame), 9600) * 0.95  # there and back, one line
        assert _read_until(tap, 2 * len(frame)) == frame + _inverted(frame)
        assert sim.stats['a_to_b'].bytes_delivered == sim.stats['b_to_a'].bytes_delivered
        sim.cut()
        a.write(frame)
        assert _read_until(a, 1, timeout=0.2) == b'' and b''.join(heard) == frame
        a.close()
        tap.close()


@pytest.mark.filterwarnings('ignore::pytest.PytestUnhandledThreadExceptionWarning')
def test_a_device_that_fails_stops_the_line_and_keeps_the_error():
    def device(data: bytes, now: float) -> bytes:
        raise ValueError('the emulated arm broke')

    with LinkSimulator(baud=115200, device=device) as sim:
        a = SerialTransport(sim.port_a, 115200)
        a.write(b'request')
        end = time.monotonic() + 2.0
        while sim.is_alive() and time.monotonic() < end:
            time.sleep(0.01)
        assert not sim.is_alive() and isinstance(sim.error, ValueError), sim.error
        a.close()
