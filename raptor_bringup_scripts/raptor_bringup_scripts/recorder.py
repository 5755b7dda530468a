"""MCAP writing in rosbag2's layout, and a background writer with loss accounting.

`Rosbag2McapWriter` writes what rosbag2's MCAP storage writes: profile `ros2`,
one `ros2msg` schema per type (full definition text), channels with message
encoding `cdr` and metadata `offered_qos_profiles` + `topic_type_hash`,
zstd-compressed chunks with message indexes, summary with statistics, and the
`rosbag2` metadata record (the bag's metadata.yaml content, format version 9).

`QueuedRecorder` runs the writer in its own thread behind a bounded queue, so a
subscription callback only enqueues; a full queue drops (and counts) the
message. `flush()` requests are queued too: the chunk in progress is closed and
written, so a killed process loses only what arrived after the last flush. When
the writer fails (a full disk), writing stops: from then on every message is
dropped and counted at once, so memory stays bounded and received = written +
dropped holds exactly.
Times are nanoseconds passed in by the caller; nothing here reads a clock.
"""
from __future__ import annotations

import queue
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import yaml
from mcap.writer import CompressionType, IndexType, Writer

from raptor_bringup_scripts.msg_definitions import full_definition, type_hash

PROFILE = 'ros2'
LIBRARY = 'raptor_bringup_scripts mcap_record'
ROSBAG2_VERSION = 9


@dataclass
class TopicInfo:
    """A recorded topic and its message count."""

    channel_id: int
    name: str
    type: str
    offered_qos_profiles: str
    type_hash: str
    count: int = 0


class Rosbag2McapWriter:
    """Single-threaded MCAP writer producing rosbag2-compatible files."""

    def __init__(self, path: str | Path, chunk_size: int = 1024 * 1024, ros_distro: str = 'jazzy',
                 stream: BinaryIO | None = None) -> None:
        """Write to `path` (created, with its folder), or to `stream` (named `path` in the metadata)."""
        self.path = Path(path)
        if stream is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream: BinaryIO = open(self.path, 'wb') if stream is None else stream
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD,
                              index_types=IndexType.ALL)
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, TopicInfo] = {}
        self._distro = ros_distro
        self._start_ns: int | None = None
        self._end_ns = 0
        self._closed = False
        #: Messages written since the last successful flush (lost if the file cannot take them).
        self.unflushed = 0

    def add_topic(self, name: str, type_name: str, offered_qos_profiles: str,
                  topic_type_hash: str | None = None, definition: str | None = None) -> int:
        """Register a topic once (schema with the full definition: the installed type's, or
        `definition` as another recording holds it); returns its channel id."""
        if name in self.topics:
            return self.topics[name].channel_id
        if type_name not in self._schemas:
            text = full_definition(type_name) if definition is None else definition
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg', data=text.encode())
        digest = topic_type_hash if topic_type_hash else type_hash(type_name)
        channel = self._writer.register_channel(
            topic=name, message_encoding='cdr', schema_id=self._schemas[type_name],
            metadata={'offered_qos_profiles': offered_qos_profiles, 'topic_type_hash': digest})
        self.topics[name] = TopicInfo(channel, name, type_name, offered_qos_profiles, digest)
        return channel

    def write(self, topic: str, log_time_ns: int, data: bytes, publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message to the chunk in progress."""
        info = self.topics[topic]
        self._writer.add_message(channel_id=info.channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                                 sequence=info.count)
        info.count += 1
        self.unflushed += 1
        self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns, log_time_ns)
        self._end_ns = max(self._end_ns, log_time_ns)

    def flush(self) -> None:
        """Close the chunk in progress and push it to the file (survives a kill)."""
        self._writer.flush()
        self.unflushed = 0

    def bag_metadata(self) -> dict:
        """The rosbag2_bagfile_information mapping (format version 9)."""
        start = self._start_ns or 0
        duration = max(0, self._end_ns - start)
        count = sum(t.count for t in self.topics.values())
        return {
            'version': ROSBAG2_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t.name, 'type': t.type, 'serialization_format': 'cdr',
                                    'offered_qos_profiles': yaml.safe_load(t.offered_qos_profiles) or [],
                                    'type_description_hash': t.type_hash},
                 'message_count': t.count} for t in self.topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self.path.name],
            'files': [{'path': self.path.name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': count}],
            'custom_data': {},
            'ros_distro': self._distro,
        }

    def close(self) -> None:
        """Write the rosbag2 metadata record, the summary and the footer."""
        if self._closed:
            return
        self._closed = True
        self._writer.add_metadata('rosbag2', {
            'serialized_metadata': yaml.safe_dump(self.bag_metadata(), sort_keys=False),
            'ros_distro': self._distro})
        self._writer.finish()
        self._stream.close()


@dataclass
class RecorderStats:
    """Message counts of a QueuedRecorder."""

    received: int = 0
    written: int = 0
    dropped: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)


_FLUSH = object()


class QueuedRecorder:
    """A Rosbag2McapWriter fed through a bounded queue by a writer thread."""

    def __init__(self, writer: Rosbag2McapWriter, max_queue: int = 100_000) -> None:
        self.writer = writer
        self.stats = RecorderStats()
        self._queue: queue.Queue = queue.Queue(maxsize=max_queue)
        self._lock = threading.Lock()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name='mcap_writer', daemon=True)
        self._thread.start()

    @property
    def error(self) -> BaseException | None:
        """The exception that stopped the writer thread, if any."""
        return self._error

    def add_topic(self, name: str, type_name: str, offered_qos_profiles: str,
                  topic_type_hash: str | None = None) -> None:
        """Register a topic (done under the writer lock, before its first message); none after a failure."""
        if self._error is not None:
            return
        with self._lock:
            try:
                self.writer.add_topic(name, type_name, offered_qos_profiles, topic_type_hash)
            except OSError as exc:
                self._error = exc

    def put(self, topic: str, log_time_ns: int, data: bytes, publish_time_ns: int | None = None) -> bool:
        """Enqueue one message; False (and counted as dropped) when the queue is full or the writer failed."""
        self.stats.received += 1
        if self._error is not None:
            self.stats.dropped += 1
            return False
        try:
            self._queue.put_nowait((topic, log_time_ns, data, publish_time_ns))
            return True
        except queue.Full:
            self.stats.dropped += 1
            return False

    def flush(self) -> None:
        """Ask the writer thread to write out the chunk in progress."""
        try:
            self._queue.put_nowait(_FLUSH)
        except queue.Full:
            pass  # the writer is busy draining; its next flush request will land

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            if self._error is not None:
                self.stats.dropped += item is not _FLUSH  # drained, not written: the writer failed
                continue
            try:
                with self._lock:
                    if item is _FLUSH:
                        self.writer.flush()
                    else:
                        self.writer.write(*item)
                        self.stats.written += 1
                        self.stats.per_topic[item[0]] = self.stats.per_topic.get(item[0], 0) + 1
            except Exception as exc:  # noqa: BLE001 - reported by the node, writing stops
                self._error = exc
                # What was written since the last flush never reached the file: dropped, not written.
                self.stats.written -= self.writer.unflushed
                self.stats.dropped += self.writer.unflushed + (item is not _FLUSH)

    def close(self, timeout: float = 30.0) -> RecorderStats:
        """Drain the queue, finish the file (not after a writer failure); returns the final counts."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join(timeout)
        if self._error is None:
            with self._lock:
                try:
                    self.writer.close()
                except OSError as exc:
                    self._error = exc
                    self.stats.written -= self.writer.unflushed
                    self.stats.dropped += self.writer.unflushed
        return self.stats
