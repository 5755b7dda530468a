"""The raw-topic tap of mcap_record and live_view: serialized messages, taken by polling.

Each tapped topic has a raw subscription in a callback group the executor never runs; `poll()`
takes what every subscription holds (at most DRAIN_MAX each, so no topic starves the others) and
hands each message to the topic's sink with the middleware's receipt and source times [ns]. An
executor round per message costs far more Python than a take (bench_latency measures the
recorder's CPU).
"""

from __future__ import annotations

from typing import Callable

from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile

#: Messages taken per topic and poll at most.
DRAIN_MAX = 200

#: sink(serialized message, receipt time [ns] or None, source time [ns] or None)
Sink = Callable[[bytes, 'int | None', 'int | None'], None]


class PolledGroup(CallbackGroup):
    """Callback group the executor never runs.

    Its subscriptions are left out of the wait set, and the tap takes their messages itself.
    """

    def can_execute(self, entity) -> bool:
        """Never: the executor skips these entities."""
        return False

    def beginning_execution(self, entity) -> bool:
        """Never starts (see can_execute)."""
        return False

    def ending_execution(self, entity) -> None:
        """Nothing to release."""


class TopicTap:
    """Raw subscriptions of one node, polled; a node using it spins with `events=False`."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self._group = PolledGroup()
        self._subs: dict[str, object] = {}
        self._sinks: dict[str, Sink] = {}

    @property
    def topics(self) -> list[str]:
        """The tapped topics, in the order they were added."""
        return list(self._subs)

    def __len__(self) -> int:
        return len(self._subs)

    def add(
        self, topic: str, msg_type: type, qos: QoSProfile, sink: Sink, event_callbacks=None
    ) -> None:
        """Tap `topic` (its message class `msg_type`) with `qos`; its messages go to `sink`."""
        self._sinks[topic] = sink

        def on_message(data: bytes) -> None:  # only if an executor ran the polled group after all
            sink(data, None, None)

        self._subs[topic] = self._node.create_subscription(
            msg_type,
            topic,
            on_message,
            qos,
            raw=True,
            callback_group=self._group,
            event_callbacks=event_callbacks,
        )

    def remove(self, topic: str) -> bool:
        """Stop tapping `topic`; False when it was not tapped."""
        sub = self._subs.pop(topic, None)
        self._sinks.pop(topic, None)
        if sub is None:
            return False
        self._node.destroy_subscription(sub)
        return True

    def poll(self) -> None:
        """Take what every subscription holds (at most DRAIN_MAX each) into its sink."""
        for topic, sub in self._subs.items():
            sink = self._sinks[topic]
            for _ in range(DRAIN_MAX):
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, True)
                if taken is None:
                    break
                data, info = taken
                sink(
                    data,
                    info.get('received_timestamp') or None,
                    info.get('source_timestamp') or None,
                )

    def close(self) -> None:
        """Destroy every subscription."""
        for topic in list(self._subs):
            self.remove(topic)
