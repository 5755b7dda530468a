"""Passive serial capture into MCAP (pure core: time is passed in, in ns since the epoch).

Channels (all JSON, schema = JSON Schema):
- `/serial/raw`: every chunk read from the port, `{"t_ns", "length", "data_hex"}`.
- `/serial/bursts`: bytes grouped by inter-byte gaps (a gap longer than `gap_s`
  ends a burst: the guessed frame boundaries of an unknown protocol),
  `{"t_start_ns", "t_end_ns", "length", "data_hex"}`.
- `/serial/frames`: frames the frame spec decodes (anywhere in the stream),
  `{"t_ns", "message", "address", "seq", "raw", "values", "hex"}`.
- `/serial/stats`: written at close, the stream decoder's counters.
MCAP metadata record `capture`: port, baud, frame spec, gap.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import json
from pathlib import Path
from typing import Any, Mapping

from mcap.writer import CompressionType, Writer

from raptor_driver.codec import Frame, FrameCodec, StreamDecoder

_SCHEMAS = {
    '/serial/raw': {'t_ns': 'integer', 'length': 'integer', 'data_hex': 'string'},
    '/serial/bursts': {
        't_start_ns': 'integer',
        't_end_ns': 'integer',
        'length': 'integer',
        'data_hex': 'string',
    },
    '/serial/frames': {
        't_ns': 'integer',
        'message': 'string',
        'address': 'integer',
        'seq': 'integer',
        'raw': 'object',
        'values': 'object',
        'hex': 'string',
    },
    '/serial/stats': {
        'frames': 'integer',
        'crc_errors': 'integer',
        'header_errors': 'integer',
        'resyncs': 'integer',
        'bytes_discarded': 'integer',
        'bytes_in': 'integer',
    },
}


@dataclass(frozen=True)
class Burst:
    """Bytes between two idle gaps: first and last arrival time [ns]."""

    t_start_ns: int
    t_end_ns: int
    data: bytes


class GapFramer:
    """Groups timestamped chunks into bursts separated by idle gaps longer than `gap_ns`."""

    def __init__(self, gap_ns: int) -> None:
        self.gap_ns = gap_ns
        self._buf = bytearray()
        self._t0 = self._t1 = 0

    def feed(self, data: bytes, t_ns: int) -> list[Burst]:
        """Add a chunk that arrived at t_ns; returns the burst it closed, if any."""
        out = self.idle(t_ns)
        if not self._buf:
            self._t0 = t_ns
        self._buf += data
        self._t1 = t_ns
        return out

    def idle(self, t_ns: int) -> list[Burst]:
        """Close the open burst if the line has been quiet for longer than the gap at t_ns."""
        if self._buf and t_ns - self._t1 > self.gap_ns:
            return self.flush()
        return []

    def flush(self) -> list[Burst]:
        """Close the open burst now."""
        if not self._buf:
            return []
        burst = Burst(self._t0, self._t1, bytes(self._buf))
        self._buf.clear()
        return [burst]


class SnifferRecorder:
    """Writes a capture to an MCAP file; `close()` flushes the open burst and finishes the file."""

    def __init__(
        self,
        path: str | Path,
        codec: FrameCodec,
        gap_s: float,
        metadata: Mapping[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, 'wb')
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile='', library='raptor_driver serial_sniffer')
        self._channels = {}
        for topic, props in _SCHEMAS.items():
            schema = {'type': 'object', 'properties': {k: {'type': v} for k, v in props.items()}}
            sid = self._writer.register_schema(
                name=topic.rsplit('/', 1)[-1],
                encoding='jsonschema',
                data=json.dumps(schema).encode(),
            )
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding='json', schema_id=sid
            )
        self._writer.add_metadata('capture', {k: str(v) for k, v in (metadata or {}).items()})
        self.codec = codec
        self.decoder = StreamDecoder(codec)
        self.framer = GapFramer(int(gap_s * 1e9))
        self.counts = dict.fromkeys(_SCHEMAS, 0)
        self._last_t = 0
        self._closed = False

    def add_chunk(self, data: bytes, t_ns: int) -> None:
        """Record one chunk read at t_ns."""
        self._last_t = t_ns
        self._write(
            '/serial/raw', t_ns, {'t_ns': t_ns, 'length': len(data), 'data_hex': data.hex()}
        )
        for b in self.framer.feed(data, t_ns):
            self._burst(b)
        for f in self.decoder.feed(data):
            self._frame(f, t_ns)

    def tick(self, t_ns: int) -> None:
        """Let an idle line close the open burst."""
        for b in self.framer.idle(t_ns):
            self._burst(b)

    def _burst(self, b: Burst) -> None:
        self._write(
            '/serial/bursts',
            b.t_end_ns,
            {
                't_start_ns': b.t_start_ns,
                't_end_ns': b.t_end_ns,
                'length': len(b.data),
                'data_hex': b.data.hex(),
            },
        )

    def _frame(self, f: Frame, t_ns: int) -> None:
        values: dict[str, Any] = {}
        for name in f.fields:
            v = self.codec.value(f, name)
            values[name] = sorted(v) if isinstance(v, frozenset) else v
        data = self.codec.encode_raw(f.message, f.fields, f.seq, f.address)
        self._write(
            '/serial/frames',
            t_ns,
            {
                't_ns': t_ns,
                'message': f.message,
                'address': f.address,
                'seq': f.seq,
                'raw': dict(f.fields),
                'values': values,
                'hex': data.hex(),
            },
        )

    def _write(self, topic: str, t_ns: int, msg: Mapping[str, Any]) -> None:
        self._writer.add_message(
            self._channels[topic],
            log_time=t_ns,
            publish_time=t_ns,
            data=json.dumps(msg).encode(),
            sequence=self.counts[topic],
        )
        self.counts[topic] += 1

    def close(self) -> None:
        """Flush the open burst, write the decoder counters, finish and close the file."""
        if self._closed:
            return
        self._closed = True
        for b in self.framer.flush():
            self._burst(b)
        self._write('/serial/stats', self._last_t, asdict(self.decoder.stats))
        self._writer.finish()
        self._file.close()
