"""`/diagnostics` for every node: levels, statuses, the rate-limited publisher, loop timing."""

from __future__ import annotations

import time
from typing import Any, Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from raptor_description.loop_monitor import LoopStatus
from raptor_description.ros.qos import lean_publisher

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE


def diagnostic_status(
    name: str, hardware_id: str, level: int, message: str, values: Mapping[str, Any] | None = None
) -> DiagnosticStatus:
    """Return a DiagnosticStatus with the given key/values (stringified)."""
    return DiagnosticStatus(
        level=level if isinstance(level, bytes) else bytes([level]),
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=str(k), value=str(v)) for k, v in (values or {}).items()],
    )


class DiagnosticsPublisher:
    """Publishes one node's status on the absolute `/diagnostics` topic, rate-limited.

    A status is published at most once per `min_period` s (per status name), and at
    once when its level changes; calls in between are dropped. `due(level)` tells a
    caller whether a publish would go out, so that it can skip building the values.
    """

    def __init__(
        self, node: Node, hardware_id: str = 'kraft_raptor', min_period: float = 0.5
    ) -> None:
        self._node = node
        self._hw = hardware_id
        self._min_period = min_period
        self._last: dict[str | None, tuple[float, int]] = {}  # name -> (monotonic time, level)
        self._pub = lean_publisher(node, DiagnosticArray, '/diagnostics', 10)

    def due(self, level: int, name: str | None = None) -> bool:
        """Whether a status of this level would be published now."""
        last = self._last.get(name)
        return (
            last is None
            or last[1] != level_value(level)
            or time.monotonic() - last[0] >= self._min_period
        )

    def publish(
        self,
        level: int,
        message: str,
        values: Mapping[str, Any] | None = None,
        name: str | None = None,
        force: bool = False,
    ) -> bool:
        """Publish a single status named after the node (or `name`) when due (or `force`)."""
        if not (force or self.due(level, name)):
            return False
        self._last[name] = (time.monotonic(), level_value(level))
        status = diagnostic_status(
            name or self._node.get_fully_qualified_name(), self._hw, level, message, values
        )
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(msg)
        return True


def with_loop_status(
    level: int, message: str, values: dict[str, Any], loop: LoopStatus
) -> tuple[int, str, dict[str, Any]]:
    """Return a node's status with its loop timing added.

    Values, and the worse of the two levels.
    """
    values.update(loop.values())
    if loop.level > level_value(level):
        return loop.level, f'{loop.problem()}; {message}', values
    return level, message, values


def level_value(level: Any) -> int:
    """DiagnosticStatus.level as an int (it is a byte in some rclpy builds)."""
    return level[0] if isinstance(level, (bytes, bytearray)) else int(level)
