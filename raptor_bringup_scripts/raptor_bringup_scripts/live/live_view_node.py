"""live_view: the running graph in Foxglove, over a Foxglove WebSocket server (foxglove-sdk).

Every `discovery_period` s the graph is scanned; each topic with a publisher becomes a
channel (schema: the full `ros2msg` definition, as the recorder writes it; encoding
`cdr`). A topic is subscribed in ROS only while a WebSocket client is subscribed to its
channel, with a raw subscription whose CDR bytes go to the clients unchanged, so an idle
live_view costs a graph scan a second. The subscriptions are polled every `poll_period` s
(`topic_tap`, as mcap_record's): best effort for volatile topics (no acknowledgements asked
of the loop's publishers), reliable and transient local for latched ones (the URDF,
/tf_static), whose last messages are sent again when another client subscribes. Channels are
never closed (see `live_view.ChannelBook`): a topic without publishers stays advertised.

Clients may publish (`client_publish`, off by default) only into `publish_topics`
(twist_cmd, joy), only CDR of the topic's type (or geometry_msgs/Twist into twist_cmd, as
Foxglove's Teleop panel sends it, stamped now with an empty frame: dls_ik's default_frame);
what they publish enters those topics as any joystick's messages, so the graph's own checks
apply. Parameters of the nodes in this node's namespace are read (and with
`parameters:=write` set) through their parameter services; the asset handler serves the
URDF as package://raptor_description/urdf/raptor.urdf.
The SDK's callbacks run on its own threads: they only queue work for the executor's
thread, which alone touches rclpy (parameter requests wait for its answer, bounded).
"""

from __future__ import annotations

from collections import deque
from pathlib import Path
import queue
import threading
import time
import traceback

import foxglove
from foxglove import Channel, Schema
from foxglove.websocket import Capability, ServerListener, StatusLevel
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from raptor_bringup_scripts.live import live_view as lv
from raptor_bringup_scripts.live.live_view_params import SPECS
from raptor_bringup_scripts.live.subprotocol_front import SubprotocolFront
from raptor_bringup_scripts.recording.msg_definitions import full_definition, message_class
from raptor_bringup_scripts.recording.qos_node import from_rclpy, to_rclpy
from raptor_bringup_scripts.ros.parameter_bridge import ParameterBridge
from raptor_bringup_scripts.ros.topic_tap import TopicTap
from raptor_bringup_scripts.topic_selection import resolve_all, TopicSelection
from raptor_description.ros.node import (
    DiagnosticsPublisher,
    lean_publisher,
    OK,
    Params,
    run_node,
    WARN,
)
from raptor_description.rosbag2_qos import Qos
from raptor_description.urdf_gen import default_urdf_path

URDF_ASSET = 'package://raptor_description/urdf/raptor.urdf'


_LEAN = SubscriptionEventCallbacks(use_default_callbacks=False)


class _Listener(ServerListener):
    """The SDK's callbacks (its threads): queue the event, wake the executor."""

    def __init__(self, node: 'LiveViewNode') -> None:
        self._node = node

    def on_subscribe(self, client, channel) -> None:
        self._node.post(('subscribe', client.id, channel.id))

    def on_unsubscribe(self, client, channel) -> None:
        self._node.post(('unsubscribe', client.id, channel.id))

    def on_client_advertise(self, client, channel) -> None:
        self._node.post(
            (
                'advertise',
                client.id,
                channel.id,
                channel.topic,
                channel.encoding,
                channel.schema_name or '',
            )
        )

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self._node.post(('unadvertise', client.id, client_channel_id))

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        self._node.post_message(client.id, client_channel_id, bytes(data))

    def on_get_parameters(
        self, client, param_names: list[str], request_id: str | None = None
    ) -> list:
        return self._node.parameter_request('get', list(param_names))

    def on_set_parameters(self, client, parameters: list, request_id: str | None = None) -> list:
        return self._node.parameter_request('set', list(parameters))

    def on_parameters_subscribe(self, param_names: list[str]) -> None:
        self._node.post(('param_subscribe', list(param_names)))

    def on_parameters_unsubscribe(self, param_names: list[str]) -> None:
        self._node.post(('param_unsubscribe', list(param_names)))


class LiveViewNode(ParameterBridge, Node):
    """The Foxglove WebSocket bridge of the running graph."""

    def __init__(self) -> None:
        super().__init__('live_view')
        self.params = Params(self, SPECS)
        ns = self.get_namespace()
        chosen = TopicSelection.of(self.params.topics, self.params.exclude_topics, ns)
        self.book = lv.ChannelBook(chosen.wanted, chosen.excluded)
        self.policy = lv.PublishPolicy(
            self.params.client_publish, resolve_all(self.params.publish_topics, ns) or set()
        )
        self._events: queue.SimpleQueue = queue.SimpleQueue()
        self._pending_messages = 0
        self._lock = threading.Lock()
        self._wake = self.create_guard_condition(self._drain)
        self.tap = TopicTap(self)
        self._channels: dict[str, Channel] = {}
        self._retyped: list[
            Channel
        ] = []  # channels of topics that changed type (kept, see ChannelBook)
        self._latched: dict[str, deque] = {}  # transient-local topic -> its last messages
        self._poll_timer = None
        self._client_pubs: dict[
            str, tuple[object, int]
        ] = {}  # topic -> (publisher, client channels)
        self._client_channels: dict[tuple[int, int], lv.Accept | lv.Refuse] = {}
        self._retry: dict[
            tuple[int, int], tuple[str, str, str]
        ] = {}  # refused until a node uses the topic
        self._param_clients: dict[tuple[str, str], object] = {}
        self._param_names: set[str] = set()
        self._param_events = None
        self._skipped: set[str] = set()
        self.counts = {
            'forwarded': 0,
            'client_published': 0,
            'client_refused': 0,
            'client_dropped': 0,
            'client_malformed': 0,
            'parameter_requests': 0,
            'errors': 0,
        }
        self.diagnostics = DiagnosticsPublisher(self)
        self.fx = foxglove.Context()
        self.server = self._start_server()
        self.url = f'ws://{self.params.host}:{self.front.port}'
        self.get_logger().info(
            f'live view: {self.url} (client_publish={self.params.client_publish}, '
            f'parameters={self.params.parameters})'
        )
        self.create_timer(self.params.discovery_period, self._discover)
        self.create_timer(self.params.diagnostics_period, self._report)
        self._discover()

    # -- server ---------------------------------------------------------------------------
    def _start_server(self):
        """Start the SDK's server on 127.0.0.1 (any free port) behind a `SubprotocolFront`.

        The front listens on `host` at `port` or the next free one; it also takes clients that
        offer only `foxglove.websocket.v1`, which the SDK refuses.
        """
        caps = []
        if self.params.client_publish:
            caps.append(Capability.ClientPublish)
        if self.params.parameters != 'off':
            caps.append(Capability.Parameters)
        server = foxglove.start_server(
            name=f'raptor {self.get_fully_qualified_name()}',
            host='127.0.0.1',
            port=0,
            capabilities=caps,
            server_listener=_Listener(self),
            supported_encodings=[lv.ENCODING],
            asset_handler=_asset,
            context=self.fx,
        )
        first = self.params.port
        ports = [0] if first == 0 else range(first, min(first + self.params.port_search, 65536))
        error = None
        for port in ports:
            front = SubprotocolFront(self.params.host, port, server.port)
            try:
                front.start()
                self.front = front
                return server
            except OSError as exc:  # the port is taken
                error = exc
        server.stop()
        raise RuntimeError(
            f'live_view: no free port in {first}..{first + self.params.port_search - 1} '
            f'on {self.params.host}: {error}'
        )

    def post(self, event: tuple) -> None:
        """Queue an event from the SDK's threads for the executor's thread."""
        self._events.put(event)
        self._wake.trigger()

    def post_message(self, client_id: int, channel_id: int, data: bytes) -> None:
        """Queue a client's message (bounded: beyond max_pending it is dropped and counted)."""
        with self._lock:
            if self._pending_messages >= self.params.max_pending:
                self.counts['client_dropped'] += 1
                return
            self._pending_messages += 1
        self.post(('message', client_id, channel_id, data))

    def _drain(self) -> None:
        while True:
            try:
                event = self._events.get_nowait()
            except queue.Empty:
                return
            kind, args = event[0], event[1:]
            if kind == 'message':
                with self._lock:
                    self._pending_messages -= 1
            try:
                getattr(self, f'_on_{kind}')(*args)
            except Exception:  # noqa: BLE001 - one client's request must not end the viewer
                self.counts['errors'] += 1
                self.get_logger().error(
                    f'handling {kind} {args[:2]} failed:\n{traceback.format_exc()}'
                )
                if kind == 'param_job':
                    args[0].done.set()

    # -- topics -> channels ------------------------------------------------------------------
    def _discover(self) -> None:
        published: dict[str, str] = {}
        graph = self._graph_types()
        for name, types in graph.items():
            if name in self._skipped or len(types) != 1 or not self.book.eligible(name):
                continue
            if self.count_publishers(name) > 0:
                published[name] = types[0]
        for key, (topic, encoding, schema) in list(self._retry.items()):
            self._on_advertise(*key, topic, encoding, schema, graph)
        added, gone, back = self.book.update(published)
        for topic in gone:
            self._unsubscribe_ros(topic)
            self.get_logger().info(
                f'{topic} has no publisher any more (its channel stays advertised)'
            )
        for topic in back:
            self.get_logger().info(f'{topic} is published again')
            if self.book.topics[topic].clients:
                self._subscribe_ros(topic)
        for topic, type_name in added:
            if (
                topic in self._channels
            ):  # it changed type: its old channel stays, unbound (never closed)
                self._retyped.append(self._channels.pop(topic))
            try:
                message_class(type_name)
                definition = full_definition(type_name)
            except (ImportError, AttributeError, LookupError, ValueError) as exc:
                self._skipped.add(topic)
                self.book.forget(topic)
                self.get_logger().warning(
                    f'not offering {topic}: type {type_name} unavailable ({exc})'
                )
                continue
            channel = Channel(
                topic,
                schema=Schema(name=type_name, encoding='ros2msg', data=definition.encode()),
                message_encoding=lv.ENCODING,
                context=self.fx,
            )
            self._channels[topic] = channel
            self.book.bind(topic, channel.id())
            self.get_logger().info(f'channel {channel.id()}: {topic} [{type_name}]')

    def _on_subscribe(self, client_id: int, channel_id: int) -> None:
        topic = self.book.subscribe(client_id, channel_id)
        if topic is not None:
            self._subscribe_ros(topic)
        else:
            topic = self.book.topic_of(channel_id)
            if topic in self._latched:  # the ROS side already had its latched messages
                for data, stamp in self._latched[topic]:
                    self._channels[topic].log(data, log_time=stamp)

    def _on_unsubscribe(self, client_id: int, channel_id: int) -> None:
        topic = self.book.unsubscribe(client_id, channel_id)
        if topic is not None:
            self._unsubscribe_ros(topic)

    def _subscribe_ros(self, topic: str) -> None:
        type_name = self.book.topics[topic].type_name
        offers = [from_rclpy(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
        latched = bool(offers) and all(o.transient_local for o in offers)
        depth = max([self.params.qos_depth] + [o.depth for o in offers if latched])
        qos = Qos(
            history=1, depth=depth, reliability=1 if latched else 2, durability=1 if latched else 2
        )
        if latched:
            self._latched[topic] = deque(maxlen=depth)

        def forward(data: bytes, received_ns: int | None, _source_ns: int | None) -> None:
            stamp = received_ns or time.time_ns()
            self._channels[topic].log(data, log_time=stamp)
            self.counts['forwarded'] += 1
            latched = self._latched.get(topic)
            if latched is not None:
                latched.append((data, stamp))

        self.tap.add(topic, message_class(type_name), to_rclpy(qos), forward, _LEAN)
        if self._poll_timer is None:
            self._poll_timer = self.create_timer(self.params.poll_period, self.tap.poll)
        self.get_logger().info(f'forwarding {topic} (latched={latched})')

    def _unsubscribe_ros(self, topic: str) -> None:
        self._latched.pop(topic, None)
        if not self.tap.remove(topic):
            return
        self.get_logger().info(f'stopped forwarding {topic}')
        if not len(self.tap) and self._poll_timer is not None:
            self.destroy_timer(self._poll_timer)
            self._poll_timer = None

    # -- client publishing -------------------------------------------------------------------
    def _graph_types(self) -> dict[str, list[str]]:
        return dict(self.get_topic_names_and_types())

    def _on_advertise(
        self,
        client_id: int,
        channel_id: int,
        topic: str,
        encoding: str,
        schema: str,
        graph: dict[str, list[str]] | None = None,
    ) -> None:
        decision = self.policy.decide(
            topic,
            schema,
            encoding,
            self.get_namespace(),
            self._graph_types() if graph is None else graph,
        )
        key = (client_id, channel_id)
        retrying = key in self._retry
        self._client_channels[key] = decision
        if isinstance(decision, lv.Refuse):
            if decision.retry:  # decided again at each discovery round while the channel exists
                self._retry[key] = (topic, encoding, schema)
            if not retrying:
                self.get_logger().warning(
                    f'client {client_id} may not publish on {topic}: {decision.reason}'
                )
                self.server.publish_status(
                    f'live_view refuses {topic}: {decision.reason}', StatusLevel.Warning
                )
            return
        self._retry.pop(key, None)
        pub, users = self._client_pubs.get(decision.topic, (None, 0))
        if pub is None:
            pub = lean_publisher(self, message_class(decision.ros_type), decision.topic, 10)
        self._client_pubs[decision.topic] = (pub, users + 1)
        self.get_logger().info(
            f'client {client_id} publishes {schema} on {decision.topic}'
            + (' (stamped into TwistStamped)' if decision.wrap_twist else '')
        )

    def _on_unadvertise(self, client_id: int, channel_id: int) -> None:
        self._retry.pop((client_id, channel_id), None)
        decision = self._client_channels.pop((client_id, channel_id), None)
        if not isinstance(decision, lv.Accept):
            return
        pub, users = self._client_pubs.pop(decision.topic)
        if users > 1:
            self._client_pubs[decision.topic] = (pub, users - 1)
        else:
            self.destroy_publisher(pub)

    def _on_message(self, client_id: int, channel_id: int, data: bytes) -> None:
        decision = self._client_channels.get((client_id, channel_id))
        if not isinstance(decision, lv.Accept):
            self.counts['client_refused'] += 1
            self.get_logger().warning(
                f'client {client_id}: message on channel {channel_id} refused',
                throttle_duration_sec=5.0,
            )
            return
        try:
            if decision.wrap_twist:
                twist = deserialize_message(data, Twist)
                msg = TwistStamped(twist=twist)
                msg.header.stamp = self.get_clock().now().to_msg()
            else:
                msg = deserialize_message(data, message_class(decision.ros_type))
        except Exception as exc:  # noqa: BLE001 - any undecodable bytes are refused
            self.counts['client_malformed'] += 1
            self.get_logger().warning(
                f'client {client_id}: malformed message for {decision.topic}: {exc}',
                throttle_duration_sec=5.0,
            )
            return
        self._client_pubs[decision.topic][0].publish(msg)
        self.counts['client_published'] += 1

    # -- reporting and exit ----------------------------------------------------------------
    def _values(self) -> dict:
        clients = {c for ch in self.book.topics.values() for c in ch.clients}
        return {
            'url': self.url,
            'channels': len(self.book.topics),
            'clients_subscribed': len(clients),
            'topics_forwarded': len(self.tap),
            'client_channels': len(self._client_channels),
            'connections': self.front.connections,
            'connections_websocket_v1': self.front.legacy,
            **self.counts,
        }

    def _report(self) -> None:
        refused = (
            self.counts['client_refused']
            + self.counts['client_malformed']
            + self.counts['client_dropped']
        )
        if self.counts['errors']:
            self.diagnostics.publish(
                WARN, 'errors handling client requests (see the log)', self._values()
            )
        else:
            self.diagnostics.publish(
                WARN if refused else OK,
                'client messages refused' if refused else 'serving',
                self._values(),
            )

    def close(self) -> None:
        """Stop the WebSocket server and print the counts."""
        self.front.close()
        self.server.stop()
        print(
            f'live_view: {self.url} stopped; '
            + ', '.join(f'{k} {v}' for k, v in self._values().items() if k != 'url'),
            flush=True,
        )


def _asset(uri: str) -> bytes | None:
    """Return the URDF for the asset URI (nothing else is served)."""
    if uri != URDF_ASSET:
        return None
    return Path(default_urdf_path()).read_bytes()


def main(args: list[str] | None = None) -> None:
    """Entry point (`live_view --ros-args -p port:=8765`)."""
    run_node(
        LiveViewNode, args, events=False
    )  # the tap's PolledGroup needs an executor that honours can_execute


if __name__ == '__main__':
    main()
