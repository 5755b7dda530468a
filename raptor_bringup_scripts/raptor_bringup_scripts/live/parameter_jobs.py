"""live_view's parameter requests, without rclpy: the job, the names by node, Foxglove values.

A client's getParameters/setParameters request becomes a `ParamJob`, which the node's executor
thread answers through the nodes' parameter services (`ros.parameter_bridge`) while the SDK's
thread waits on it, bounded.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import threading

from foxglove.websocket import Parameter, ParameterType

from raptor_bringup_scripts.live import live_view as lv


@dataclass
class ParamJob:
    """One getParameters/setParameters request, answered on the executor's thread."""

    kind: str
    items: list  # names (get) or foxglove Parameters (set)
    done: threading.Event = field(default_factory=threading.Event)
    result: dict[str, tuple[int, object]] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)
    pending: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)

    def put(self, name: str, kind_value: tuple[int, object]) -> None:
        """One parameter's value (type, value) as a node holds it."""
        with self.lock:
            self.result[name] = kind_value

    def values(self) -> dict[str, tuple[int, object]]:
        """Return a copy of the values gathered so far."""
        with self.lock:
            return dict(self.result)

    def start(self) -> None:
        """One more service call outstanding."""
        self.pending += 1

    def finish(self) -> None:
        """Mark the service call answered (or given up)."""
        self.pending -= 1
        if self.pending <= 0:
            self.done.set()


def by_node(names: list[str], errors: list[str]) -> dict[str, list[str]]:
    """Group '/node.parameter' names by node; a name that is not one goes to `errors`."""
    grouped: dict[str, list[str]] = {}
    for full in names:
        split = lv.split_param_name(full)
        if split is None:
            errors.append(f'{full!r} is not a /node.parameter name')
            continue
        grouped.setdefault(split[0], []).append(split[1])
    return grouped


def to_foxglove(name: str, kind_value: tuple[int, object]) -> Parameter:
    """Return a node's parameter (type, value) as a Foxglove Parameter."""
    kind, value = kind_value
    hint = {
        lv.DOUBLE: ParameterType.Float64,
        lv.DOUBLE_ARRAY: ParameterType.Float64Array,
        lv.BYTE_ARRAY: ParameterType.ByteArray,
    }.get(kind)
    return Parameter(name, value=value, type=hint) if hint else Parameter(name, value=value)
