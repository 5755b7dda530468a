"""Node `tether_relay`: carries topics over a simulated tether (delay, jitter, loss).

Used where `tc netem` is missing: the topside nodes publish and subscribe on
`topside/...` names, this relay (on the topside) forwards each route's
serialized messages after the tether delay, with random drops, so that DDS
still carries every message across the real network between the hosts.
Killing the relay is a link drop.
"""

from __future__ import annotations

import importlib
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from raptor_bringup_scripts.tether.tether_relay import (
    DelayLine,
    parse_route,
    Route,
    TetherConditions,
)
from raptor_description.ros.node import DiagnosticsPublisher, OK, Params, ParamSpec, run_node, WARN

DEFAULT_ROUTES = [
    'trajectory_msgs/msg/JointTrajectory topside/joint_setpoint joint_setpoint',
    'std_msgs/msg/Float64 topside/gripper_cmd gripper_cmd',
    'sensor_msgs/msg/JointState joint_states topside/joint_states 100',
]

#: Accepts reliable and best-effort publishers alike.
_SUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.BEST_EFFORT
)
#: Matches reliable and best-effort subscribers alike.
_PUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.RELIABLE
)


def _routes_ok(value: list[str]) -> str | None:
    try:
        routes = [parse_route(r) for r in value]
    except ValueError as exc:
        return f'routes: {exc}'
    if not routes:
        return 'routes: at least one route is needed'
    return None


def _message_class(msg_type: str) -> Any:
    pkg, _, name = msg_type.split('/')
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f'route type {msg_type} cannot be imported: {exc}') from exc


SPECS = [
    ParamSpec(
        'routes',
        DEFAULT_ROUTES,
        'Topics carried: "pkg/msg/Type src dst [max_rate_hz]" each (telemetry rate limit).',
        check=_routes_ok,
        fixed_length=False,
        read_only=True,
    ),
    ParamSpec('delay', 0.0, 'One-way delay [s].', min=0.0, max=10.0, read_only=True),
    ParamSpec(
        'jitter', 0.0, 'Uniform jitter +- [s] on the delay.', min=0.0, max=1.0, read_only=True
    ),
    ParamSpec(
        'loss', 0.0, 'Probability that a message is dropped.', min=0.0, max=0.99, read_only=True
    ),
    ParamSpec('seed', 0, 'Seed of the drop/jitter random stream.', min=0, read_only=True),
    ParamSpec(
        'poll_period', 0.001, 'Release timer period [s].', min=1e-4, max=0.05, read_only=True
    ),
]


class TetherRelay(Node):
    """One delay line per route, released by a short-period timer."""

    def __init__(self) -> None:
        super().__init__('tether_relay')
        self.params = Params(self, SPECS)
        p = self.params
        conditions = TetherConditions(p.delay, p.jitter, p.loss)
        self._clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._lines: list[tuple[Route, DelayLine[bytes], Any]] = []
        for i, text in enumerate(p.routes):
            route = parse_route(text)
            cls = _message_class(route.msg_type)
            line: DelayLine[bytes] = DelayLine(
                conditions, seed=p.seed + i, min_interval=route.min_interval
            )
            pub = self.create_publisher(cls, route.dst, _PUB_QOS)
            self.create_subscription(
                cls,
                route.src,
                lambda data, ln=line: ln.push(self._now(), data),
                _SUB_QOS,
                raw=True,
            )
            self._lines.append((route, line, pub))
        self._diag = DiagnosticsPublisher(self)
        self.create_timer(p.poll_period, self._release)
        self.create_timer(1.0, self._report)
        self.get_logger().info(
            f'tether relay: delay {p.delay * 1e3:.0f} ms, jitter {p.jitter * 1e3:.0f} ms, '
            f'loss {p.loss * 100:.1f} %, routes: ' + '; '.join(p.routes)
        )

    def _now(self) -> float:
        return self._clock.now().nanoseconds * 1e-9

    def _release(self) -> None:
        now = self._now()
        for _, line, pub in self._lines:
            for data in line.pop_due(now):
                pub.publish(data)

    def _report(self) -> None:
        values: dict[str, Any] = {}
        for route, line, _ in self._lines:
            s = line.stats
            values.update(
                {
                    f'{route.src} received': s.received,
                    f'{route.src} throttled': s.throttled,
                    f'{route.src} dropped': s.dropped,
                    f'{route.src} forwarded': s.released,
                }
            )
        silent = [r.src for r, ln, _ in self._lines if ln.stats.received == 0]
        level, text = (
            (WARN, 'no messages yet on ' + ', '.join(silent)) if silent else (OK, 'relaying')
        )
        self._diag.publish(level, text, values)


def main(args: list[str] | None = None) -> None:
    """Entry point."""
    run_node(TetherRelay, args)
