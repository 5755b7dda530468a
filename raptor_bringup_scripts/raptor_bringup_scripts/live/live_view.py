"""The bookkeeping of live_view (the Foxglove WebSocket bridge), without rclpy.

- `ChannelBook`: which ROS topics are advertised as WebSocket channels, and which clients
  are subscribed to each. A topic is subscribed in ROS only while at least one client is
  subscribed to its channel: `subscribe` says when the first client arrives,
  `unsubscribe` when the last one leaves.
- `PublishPolicy`: whether a channel advertised by a client may publish into the graph
  (off unless enabled; only the allow-listed topics; CDR only; the topic's own type, or
  geometry_msgs/Twist into a TwistStamped topic, as Foxglove's Teleop panel sends it).
- Parameter names and values: Foxglove's `/ns/node.param` names, and conversion between
  Python values and rcl_interfaces ParameterValue fields (duck-typed, no import here).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

from raptor_bringup_scripts.topic_selection import resolve, TopicSelection

TWIST = 'geometry_msgs/msg/Twist'
TWIST_STAMPED = 'geometry_msgs/msg/TwistStamped'
#: The encoding of every channel, both ways: CDR bytes as the middleware carries them.
ENCODING = 'cdr'


def normalize_type(name: str) -> str:
    """'pkg/msg/Type' from 'pkg/msg/Type' or 'pkg/Type' (as clients may name a schema)."""
    parts = [p for p in name.strip().split('/') if p]
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    return '/'.join(parts)


@dataclass
class TopicChannel:
    """One ROS topic advertised as a WebSocket channel (`present`: it has a publisher now)."""

    topic: str
    type_name: str
    channel_id: int | None = None
    clients: set[int] = field(default_factory=set)
    present: bool = True


class ChannelBook:
    """Topics advertised as channels and the clients subscribed to each.

    The caller creates the SDK channel for each topic that `update` returns as added and
    tells the book its id (`bind`); `subscribe`/`unsubscribe` then return the topic when
    its ROS subscription is to be created (first client) or destroyed (last client).
    A channel is never closed (foxglove-sdk 0.30's Channel.close can deadlock against a
    client's subscribe in flight): a topic that loses its publishers stays advertised,
    absent, with its clients, and is subscribed again when it comes back with its type.
    """

    def __init__(self, wanted: set[str] | None = None, excluded: set[str] | None = None) -> None:
        self.selection = TopicSelection(
            None if wanted is None else frozenset(wanted), frozenset(excluded or ())
        )
        self.topics: dict[str, TopicChannel] = {}
        self._by_channel: dict[int, str] = {}

    def eligible(self, topic: str) -> bool:
        """Whether a topic may be advertised at all (topics / exclude_topics)."""
        return self.selection.admits(topic)

    def update(
        self, published: dict[str, str]
    ) -> tuple[list[tuple[str, str]], list[str], list[str]]:
        """Compare with the topics that have a publisher now ({topic: type}).

        Returns (added [(topic, type)]: new channels to create; gone [topic]: present topics
        that lost their publishers or changed type; back [topic]: absent topics published
        again with their type). A topic that changed type is in gone and then in added (its
        old channel is left to the caller, unbound).
        """
        gone = [
            t for t, ch in self.topics.items() if ch.present and published.get(t) != ch.type_name
        ]
        for t in gone:
            self.topics[t].present = False
        for t in [
            t
            for t, ch in self.topics.items()
            if not ch.present and t in published and published[t] != ch.type_name
        ]:
            self._forget(t)  # another type now: a new channel
        back = [
            t
            for t, ch in self.topics.items()
            if not ch.present and published.get(t) == ch.type_name
        ]
        for t in back:
            self.topics[t].present = True
        added = [
            (t, ty)
            for t, ty in sorted(published.items())
            if t not in self.topics and self.eligible(t)
        ]
        for t, ty in added:
            self.topics[t] = TopicChannel(t, ty)
        return added, gone, back

    def bind(self, topic: str, channel_id: int) -> None:
        """Record the SDK channel id of a topic."""
        self.topics[topic].channel_id = channel_id
        self._by_channel[channel_id] = topic

    def forget(self, topic: str) -> None:
        """Drop a topic that could not be advertised."""
        self._forget(topic)

    def _forget(self, topic: str) -> None:
        ch = self.topics.pop(topic)
        if ch.channel_id is not None:
            self._by_channel.pop(ch.channel_id, None)

    def topic_of(self, channel_id: int) -> str | None:
        """Return the topic of a channel id (None when unknown or retyped)."""
        return self._by_channel.get(channel_id)

    def subscribe(self, client_id: int, channel_id: int) -> str | None:
        """Record a client's subscription.

        Return the topic when it is the first subscriber of a present topic.
        """
        topic = self._by_channel.get(channel_id)
        if topic is None:
            return None
        ch = self.topics[topic]
        first = not ch.clients
        ch.clients.add(client_id)
        return topic if first and ch.present else None

    def unsubscribe(self, client_id: int, channel_id: int) -> str | None:
        """Record that a client unsubscribed (or left).

        Return the topic when no subscriber is left (and it is present).
        """
        topic = self._by_channel.get(channel_id)
        if topic is None:
            return None
        ch = self.topics[topic]
        if client_id not in ch.clients:
            return None
        ch.clients.discard(client_id)
        return None if ch.clients or not ch.present else topic

    def subscribed(self) -> list[str]:
        """Present topics with at least one subscribed client (those to subscribe in ROS)."""
        return [t for t, ch in self.topics.items() if ch.clients and ch.present]


@dataclass(frozen=True)
class Accept:
    """A client channel that may publish.

    Into `topic` as `ros_type`; `wrap_twist` when a geometry_msgs/Twist is to be stamped into the
    topic's TwistStamped.
    """

    topic: str
    ros_type: str
    wrap_twist: bool = False


@dataclass(frozen=True)
class Refuse:
    """A client channel that may not publish, and why.

    `retry` when no node uses the topic yet (decided again when the graph changes).
    """

    reason: str
    retry: bool = False


class PublishPolicy:
    """Which client-advertised channels may publish into the graph."""

    def __init__(self, enabled: bool, allowed: set[str]) -> None:
        self.enabled = enabled
        self.allowed = allowed

    def decide(
        self,
        topic: str,
        schema_name: str,
        encoding: str,
        namespace: str,
        graph_types: dict[str, list[str]],
    ) -> Accept | Refuse:
        """Accept or refuse a client channel on `topic` (relative names resolve in `namespace`).

        `graph_types` is {topic: [types]} of the graph (publishers or subscribers): a topic
        nobody uses, or of another type, is refused.
        """
        if not self.enabled:
            return Refuse('client publishing is off (live_view parameter client_publish)')
        name = resolve(topic, namespace)
        if name not in self.allowed:
            return Refuse(
                f'{name} is not one of the topics clients may publish to: {sorted(self.allowed)}'
            )
        if encoding != ENCODING:
            return Refuse(f'{name}: encoding {encoding!r} is not supported (only {ENCODING!r})')
        types = graph_types.get(name) or []
        if not types:
            return Refuse(f'{name}: no node in the graph uses this topic (yet)', retry=True)
        if len(types) != 1:
            return Refuse(f'{name}: several types in the graph {types}')
        want = types[0]
        got = normalize_type(schema_name)
        if got == want:
            return Accept(name, want)
        if got == TWIST and want == TWIST_STAMPED:
            return Accept(name, want, wrap_twist=True)
        return Refuse(f'{name} carries {want}, not {got or "(no schema)"}')


# rcl_interfaces/msg/ParameterType values.
(
    NOT_SET,
    BOOL,
    INTEGER,
    DOUBLE,
    STRING,
    BYTE_ARRAY,
    BOOL_ARRAY,
    INTEGER_ARRAY,
    DOUBLE_ARRAY,
    STRING_ARRAY,
) = range(10)
_FIELD = {
    BOOL: 'bool_value',
    INTEGER: 'integer_value',
    DOUBLE: 'double_value',
    STRING: 'string_value',
    BYTE_ARRAY: 'byte_array_value',
    BOOL_ARRAY: 'bool_array_value',
    INTEGER_ARRAY: 'integer_array_value',
    DOUBLE_ARRAY: 'double_array_value',
    STRING_ARRAY: 'string_array_value',
}


def param_name(node: str, name: str) -> str:
    """Foxglove's name of parameter `name` of node `node` (fully qualified).

    '/raptor/dls_ik.damping'.
    """
    return f'{node}.{name}'


def split_param_name(full: str) -> tuple[str, str] | None:
    """(node, parameter) of '/raptor/dls_ik.damping' (node names have no dots), or None."""
    node, dot, name = full.partition('.')
    if not dot or not node.startswith('/') or not name:
        return None
    return node, name


def from_ros(value) -> tuple[int, object]:
    """(type, Python value) of an rcl_interfaces ParameterValue (None when NOT_SET)."""
    kind = int(value.type)
    if kind not in _FIELD:
        return NOT_SET, None
    v = getattr(value, _FIELD[kind])
    if kind == BYTE_ARRAY:
        return kind, bytes(b[0] if isinstance(b, bytes) else int(b) for b in v)
    if kind in (BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY):
        return kind, [x.item() if hasattr(x, 'item') else x for x in v]
    return kind, v


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: object) -> bool:
    return (_is_int(v) or isinstance(v, float)) and math.isfinite(float(v))


def to_ros(value: object, kind: int) -> tuple[int, object]:
    """(type, value) for a parameter of type `kind` (NOT_SET: inferred) from a client's value.

    Raises ValueError when the value does not fit the type; a whole number is accepted for
    a double (a client cannot always tell 1 from 1.0).
    """
    if kind == NOT_SET:
        kind = _infer(value)
    if kind == BOOL and isinstance(value, bool):
        return kind, value
    if kind == INTEGER and (_is_int(value) or (isinstance(value, float) and value.is_integer())):
        return kind, int(value)
    if kind == DOUBLE and _is_number(value):
        return kind, float(value)
    if kind == STRING and isinstance(value, str):
        return kind, value
    if kind == BYTE_ARRAY and isinstance(value, (bytes, bytearray)):
        return kind, bytes(value)
    if isinstance(value, list):
        if kind == BOOL_ARRAY and all(isinstance(v, bool) for v in value):
            return kind, list(value)
        if kind == INTEGER_ARRAY and all(_is_int(v) for v in value):
            return kind, [int(v) for v in value]
        if kind == DOUBLE_ARRAY and all(_is_number(v) for v in value):
            return kind, [float(v) for v in value]
        if kind == STRING_ARRAY and all(isinstance(v, str) for v in value):
            return kind, list(value)
    raise ValueError(f'{value!r} is not a value of parameter type {kind}')


def _infer(value: object) -> int:
    if isinstance(value, bool):
        return BOOL
    if _is_int(value):
        return INTEGER
    if isinstance(value, float):
        return DOUBLE
    if isinstance(value, str):
        return STRING
    if isinstance(value, (bytes, bytearray)):
        return BYTE_ARRAY
    if isinstance(value, list) and value:
        for kind in (BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY):
            try:
                return to_ros(value, kind)[0]
            except ValueError:
                continue
    raise ValueError(f'cannot tell the parameter type of {value!r}')


def field_name(kind: int) -> str:
    """Return the ParameterValue field that holds a value of type `kind`."""
    return _FIELD[kind]
