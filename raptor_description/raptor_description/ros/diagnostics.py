"""`/diagnostics` statuses: the levels, a status from key/values, loop timing (pure).

`ros.node.DiagnosticsPublisher` publishes them.
"""

from __future__ import annotations

from typing import Any, Mapping

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from raptor_description.loop_monitor import LoopStatus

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
