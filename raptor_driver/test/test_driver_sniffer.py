"""serial_sniffer: raw chunks, gap-separated bursts and decoded frames in MCAP.

Clean close on SIGINT.
"""

import json
import os
import time
import tty

from mcap.reader import make_reader

from raptor_driver.codec import FrameCodec
from raptor_driver.frame_spec import load_frame_spec
from raptor_driver.sniffer_core import GapFramer

CODEC = FrameCodec(load_frame_spec())


def test_gap_framer_splits_on_idle():
    g = GapFramer(gap_ns=1000)
    assert g.feed(b'ab', 0) == [] and g.feed(b'c', 500) == []
    (b,) = g.feed(b'd', 2000)
    assert (b.t_start_ns, b.t_end_ns, b.data) == (0, 500, b'abc')
    assert g.idle(2500) == [] and g.idle(3001)[0].data == b'd'
    assert g.flush() == []


def _read(path):
    out = {}
    with open(path, 'rb') as f:
        reader = make_reader(f)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        for schema, channel, msg in reader.iter_messages():
            assert channel.message_encoding == 'json' and schema.encoding == 'jsonschema'
            out.setdefault(channel.topic, []).append(json.loads(msg.data))
    return out, meta


def test_capture_to_mcap_and_clean_sigint(procs, tmp_path):
    master, slave = os.openpty()
    tty.setraw(slave)
    path = tmp_path / 'capture.mcap'
    proc = procs.start(
        [
            'serial_sniffer',
            '--ros-args',
            '-p',
            f'port:={os.ttyname(slave)}',
            '-p',
            f'output:={path}',
            '-p',
            'gap:=0.02',
        ]
    )
    deadline = time.monotonic() + 20
    while 'capturing' not in procs.log(proc):
        assert time.monotonic() < deadline and proc.poll() is None, procs.log(proc)
        time.sleep(0.05)
    good = [
        CODEC.encode(
            'joint_telemetry',
            {'position': [0.1 * i] * 6, 'status': {'armed'}, 'jaw_opening': 0.01 * i},
            i,
        )
        for i in range(4)
    ]
    corrupt = bytearray(CODEC.encode('heartbeat', {'arm_state': 'armed'}, 9))
    corrupt[5] ^= 0x01
    bursts = [good[0], b'\x00garbage' + good[1], bytes(corrupt), good[2] + good[3]]
    for chunk in bursts:
        os.write(master, chunk)
        time.sleep(0.15)
    assert procs.stop(proc) == 0, procs.log(proc)
    topics, meta = _read(path)
    raw = b''.join(bytes.fromhex(m['data_hex']) for m in topics['/serial/raw'])
    assert raw == b''.join(bursts)
    assert [bytes.fromhex(m['data_hex']) for m in topics['/serial/bursts']] == bursts
    frames = topics['/serial/frames']
    assert [f['seq'] for f in frames] == [0, 1, 2, 3]
    assert all(
        f['message'] == 'joint_telemetry' and f['values']['status'] == ['armed'] for f in frames
    )
    assert abs(frames[2]['values']['position'][0] - 0.2) < 1e-4
    assert (
        abs(frames[3]['values']['jaw_opening'] - 0.03) < 1e-5
        and frames[3]['raw']['jaw_opening'] == 3000
    )
    assert [bytes.fromhex(f['hex']) for f in frames] == good
    (stats,) = topics['/serial/stats']
    assert stats['frames'] == 4 and stats['crc_errors'] + stats['header_errors'] >= 1
    assert meta['capture']['port'] == os.ttyname(slave) and meta['capture']['gap_s'] == '0.02'
    os.close(master)
    os.close(slave)
