"""mcap_record: records the graph's topics into one rosbag2-compatible MCAP file or bag directory.

A bag directory is a split recording. Every `discovery_period` the graph is scanned; each new
topic with at least one
publisher (all topics, or those in `topics`, minus `exclude_topics`) gets a raw
subscription whose QoS matches the publishers (reliable / transient local only
when every publisher offers it, as rosbag2 does), and the serialized bytes go to
the writer thread unchanged (`/tf` and `/tf_static` from state_publisher as any other
topic). The chunk in progress is written every `flush_period` s; SIGINT/SIGTERM finish the
file. The subscriptions are polled, not spun: every `poll_period` s the node takes what
each one holds (an executor round per message costs far more Python than a take;
bench_latency measures the recorder's CPU). Log time is the middleware's
receipt time of each message and publish time its source time, so neither depends
on the polling.
Counts (received/written/dropped) go to /diagnostics and are printed at exit.
"""

from __future__ import annotations

from datetime import datetime, timezone
from pathlib import Path
import time

from rclpy.node import Node

from raptor_bringup_scripts.recording.msg_definitions import message_class
from raptor_bringup_scripts.recording.qos_node import from_rclpy, to_rclpy
from raptor_bringup_scripts.recording.recorder import (
    QueuedRecorder,
    Rosbag2McapWriter,
    SplitBagWriter,
)
from raptor_bringup_scripts.ros.topic_tap import TopicTap
from raptor_bringup_scripts.topic_selection import selection_specs, TopicSelection
from raptor_description.ros.node import (
    DiagnosticsPublisher,
    ERROR,
    OK,
    Params,
    ParamSpec,
    run_node,
    WARN,
)
from raptor_description.rosbag2_qos import request_for_offers, to_yaml

SPECS = [
    ParamSpec(
        'output',
        '',
        'MCAP file to write (a bag directory with max_file_duration); empty: '
        'raptor_<UTC time>.mcap (raptor_<UTC time>/) in the working directory.',
        read_only=True,
    ),
    ParamSpec(
        'max_file_duration',
        0.0,
        'Split into files of this many seconds of log time each, in a '
        'rosbag2 bag directory with metadata.yaml [s]; 0: one file.',
        min=0.0,
        max=86400.0,
        read_only=True,
    ),
    *selection_specs('recorded'),
    ParamSpec(
        'discovery_period',
        0.5,
        'Graph scan period for new topics [s].',
        min=0.05,
        max=10.0,
        read_only=True,
    ),
    ParamSpec(
        'flush_period',
        0.5,
        'The chunk in progress is written at this period [s] (<= 1).',
        min=0.05,
        max=1.0,
        read_only=True,
    ),
    ParamSpec(
        'chunk_size',
        1048576,
        'Uncompressed size at which a chunk is closed early [bytes].',
        min=4096,
        max=1 << 28,
        read_only=True,
    ),
    ParamSpec(
        'queue_size',
        200000,
        'Messages buffered for the writer thread before dropping.',
        min=100,
        max=10_000_000,
        read_only=True,
    ),
    ParamSpec(
        'qos_depth',
        1000,
        'KEEP_LAST depth of the recording subscriptions.',
        min=1,
        max=100000,
        read_only=True,
    ),
    ParamSpec(
        'diagnostics_period',
        1.0,
        'Period of the /diagnostics report [s].',
        min=0.1,
        max=60.0,
        read_only=True,
    ),
    ParamSpec(
        'ros_distro', 'jazzy', 'ros_distro written into the rosbag2 metadata.', read_only=True
    ),
    ParamSpec(
        'poll_period',
        0.02,
        "Every topic's queued messages are taken at this period [s] "
        '(log times are receipt times, independent of it); at most qos_depth per topic wait.',
        min=0.001,
        max=0.1,
        read_only=True,
    ),
]


class McapRecordNode(Node):
    """Discovers topics and feeds their raw messages to a QueuedRecorder."""

    def __init__(self) -> None:
        super().__init__('mcap_record')
        self.params = Params(self, SPECS)
        p = self.params
        split = p.max_file_duration > 0.0
        out = p.output or datetime.now(timezone.utc).strftime(
            'raptor_%Y%m%d_%H%M%S' + ('' if split else '.mcap')
        )
        self.path = Path(out).resolve()
        writer = (
            SplitBagWriter(self.path, p.max_file_duration, p.chunk_size, p.ros_distro)
            if split
            else Rosbag2McapWriter(self.path, p.chunk_size, p.ros_distro)
        )
        self.recorder = QueuedRecorder(writer, p.queue_size)
        self._chosen = TopicSelection.of(p.topics, p.exclude_topics, self.get_namespace())
        self.tap = TopicTap(self)
        self._skipped: set[str] = set()
        self.diagnostics = DiagnosticsPublisher(self)
        self._closed = False
        self._error_reported = False
        self.create_timer(self.params.discovery_period, self._discover)
        self.create_timer(self.params.flush_period, self.recorder.flush)
        self.create_timer(self.params.poll_period, self._poll)
        self.create_timer(self.params.diagnostics_period, self._report)
        self.get_logger().info(
            f'recording to {self.path}'
            + (f' (a bag directory, a new file every {p.max_file_duration:g} s)' if split else '')
        )
        self._discover()

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self.tap.topics or name in self._skipped or not self._chosen.admits(name):
                continue
            infos = self.get_publishers_info_by_topic(name)
            if not infos:
                continue  # subscribers only so far: wait for a publisher to learn its QoS
            self._subscribe(name, types, infos)

    def _subscribe(self, name: str, types: list[str], infos: list) -> None:
        type_name = types[0]
        if len(types) > 1:
            self.get_logger().warning(f'{name} has several types {types}; recording {type_name}')
        try:
            msg_type = message_class(type_name)
        except (ImportError, AttributeError, ValueError) as exc:
            self._skipped.add(name)
            self.get_logger().warning(
                f'not recording {name}: type {type_name} is not installed ({exc})'
            )
            return
        offers = [from_rclpy(i.qos_profile) for i in infos]
        hashes = [
            i.topic_type_hash for i in infos if getattr(i.topic_type_hash, 'version', -1) == 1
        ]
        digest = f'RIHS01_{hashes[0].value.hex()}' if hashes else None
        self.recorder.add_topic(name, type_name, to_yaml(offers), digest)
        request = request_for_offers(offers, self.params.qos_depth)

        def record(data: bytes, received_ns: int | None, source_ns: int | None) -> None:
            log_time_ns = received_ns or self.get_clock().now().nanoseconds
            self.recorder.put(name, log_time_ns, data, source_ns)

        self.tap.add(name, msg_type, to_rclpy(request), record)
        self.get_logger().info(
            f'recording {name} [{type_name}] reliable={request.reliable} '
            f'transient_local={request.transient_local}'
        )

    def _poll(self) -> None:
        """Take what every tapped topic holds into the recorder (see topic_tap)."""
        if self.recorder.error is not None and not self._error_reported:
            self._error_reported = True
            self.get_logger().error(
                f'writing {self.path} failed: {self.recorder.error}; recording stopped, '
                'every message from now on is dropped and counted'
            )
            self._report()
        self.tap.poll()

    def _counts(self) -> dict[str, int | str]:
        s = self.recorder.stats
        return {
            'received': s.received,
            'written': s.written,
            'dropped': s.dropped,
            'topics': len(self.tap),
            'file': str(self.path),
        }

    def _report(self) -> None:
        values = self._counts()
        if self.recorder.error is not None:
            self.diagnostics.publish(ERROR, f'writer stopped: {self.recorder.error}', values)
        elif self.recorder.stats.dropped:
            self.diagnostics.publish(WARN, 'messages dropped', values)
        else:
            self.diagnostics.publish(OK, 'recording', values)

    def close(self) -> None:
        """Finish the MCAP file (summary, rosbag2 metadata) and print the counts."""
        if self._closed:
            return
        self._closed = True
        self._poll()  # what arrived since the last poll
        topics = len(self.tap)
        self.tap.close()
        t0 = time.monotonic()
        stats = self.recorder.close()
        failed = (
            f'; WRITING FAILED: {self.recorder.error}' if self.recorder.error is not None else ''
        )
        summary = (
            f'mcap_record: {self.path}: received {stats.received}, written {stats.written}, '
            f'dropped {stats.dropped}, {topics} topics, closed in '
            f'{time.monotonic() - t0:.2f} s{failed}'
        )
        print(summary, flush=True)
        for topic, count in sorted(stats.per_topic.items()):
            print(f'  {topic}: {count}', flush=True)


def main(args: list[str] | None = None) -> None:
    """Entry point (`mcap_record --ros-args -p output:=run.mcap`)."""
    run_node(
        McapRecordNode, args, events=False
    )  # the tap's PolledGroup needs an executor that honours can_execute


if __name__ == '__main__':
    main()
