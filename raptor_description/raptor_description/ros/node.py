"""The shared node layer: what every Raptor node is built with (rclpy; no maths here).

- `Params`: a node's declared and validated parameters, from its `ParamSpec` list;
- `DiagnosticsPublisher`: the node's `/diagnostics`, rate-limited, at once on a change of level;
- `LATCHED_QOS`, `lean_publisher`, `lean_subscription`: QoS, and endpoints without QoS event
  handlers;
- `run_node`, `run_nodes` (the main() of every node), `spin_nodes`, `events_executor_class`.

A node needs the pure parts of the layer too, so they are importable from here as well:
`ParamSpec` (`ros.params`), the levels and status helpers (`ros.diagnostics`).
"""

from __future__ import annotations

import difflib
import gc
import os
from pathlib import Path
import signal
import sys
import time
from typing import Any, Callable, Iterable, Mapping, Sequence

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

from raptor_description.ros.diagnostics import (
    diagnostic_status,
    ERROR,
    level_value,
    OK,
    STALE,
    WARN,
    with_loop_status,
)
from raptor_description.ros.params import (
    loop_rate_line,
    loop_rate_spec,
    ParameterError,
    ParamSpec,
)

__all__ = [
    'ERROR',
    'LATCHED_QOS',
    'OK',
    'STALE',
    'WARN',
    'DiagnosticsPublisher',
    'ParameterError',
    'ParamSpec',
    'Params',
    'diagnostic_status',
    'events_executor_class',
    'lean_publisher',
    'lean_subscription',
    'level_value',
    'loop_rate_line',
    'loop_rate_spec',
    'run_node',
    'run_nodes',
    'spin_node',
    'spin_nodes',
    'warn_unknown_parameters',
    'with_loop_status',
]

#: QoS for the URDF: late joiners get the last message (as robot_state_publisher).
LATCHED_QOS = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)


def lean_publisher(node: Node, msg_type: type, topic: str, qos: QoSProfile | int) -> Publisher:
    """Return a publisher without QoS event handlers, for the control loop's topics.

    rclpy gives every endpoint default handlers (incompatible QoS / type), which the
    executor adds to every wait round (`benchmarks/bench_latency.py` measures the cost). The
    loop's QoS is fixed in code; the other side of an incompatible pairing still warns.
    """
    return node.create_publisher(
        msg_type, topic, qos, event_callbacks=PublisherEventCallbacks(use_default_callbacks=False)
    )


def lean_subscription(
    node: Node,
    msg_type: type,
    topic: str,
    callback: Callable[[Any], None],
    qos: QoSProfile | int,
    raw: bool = False,
) -> Subscription:
    """Return a subscription without QoS event handlers (see `lean_publisher`).

    `raw`: the callback gets the serialized bytes (a size cap before deserializing,
    message_caps).
    """
    return node.create_subscription(
        msg_type,
        topic,
        callback,
        qos,
        event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
        raw=raw,
    )


class Params:
    """Declared, validated parameters of a node, read as attributes or by name.

    A set request is validated as a whole against every spec, the optional
    `cross_check(values) -> reason | None` and the optional `refuse_now(names) -> reason | None`
    (the names the request sets: parameters that are read-only in some states, e.g. while the
    arm moves); a refused request changes nothing. After an accepted change `on_change(names)`
    is called.
    """

    def __init__(
        self,
        node: Node,
        specs: Sequence[ParamSpec],
        cross_check: Callable[[Mapping[str, Any]], str | None] | None = None,
        on_change: Callable[[set[str]], None] | None = None,
        refuse_now: Callable[[set[str]], str | None] | None = None,
    ) -> None:
        self._specs = {s.name: s for s in specs}
        self._cross_check = cross_check
        self._on_change = on_change
        self._refuse_now = refuse_now
        self._values: dict[str, Any] = {}
        for s in specs:
            value = _declare(node, s)
            if s.bounds_problem(value) and not s.shape_problem(value):
                raise ParameterError(s, value)  # `allowed` says it all
            reason = s.validate(value)
            if reason:
                raise ParameterError(s, value, reason)
            self._values[s.name] = value
        reason = cross_check(self._values) if cross_check else None
        if reason:
            raise ParameterError(None, None, reason)
        node.add_on_set_parameters_callback(self._on_set)

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__['_values'][name]
        except KeyError as exc:
            raise AttributeError(name) from exc

    def __getitem__(self, name: str) -> Any:
        return self._values[name]

    def as_dict(self) -> dict[str, Any]:
        """Return a copy of the current values."""
        return dict(self._values)

    def _on_set(self, params: Iterable[rclpy.parameter.Parameter]) -> SetParametersResult:
        new = dict(self._values)
        changed: set[str] = set()
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            reason = spec.validate(p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            new[p.name] = p.value
            changed.add(p.name)
        reason = self._cross_check(new) if self._cross_check else None
        if not reason and self._refuse_now and changed:
            reason = self._refuse_now(changed)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        self._values = new
        if changed and self._on_change:
            self._on_change(changed)
        return SetParametersResult(successful=True)


def _declare(node: Node, spec: ParamSpec) -> Any:
    """Declare one parameter; a value rclpy refuses (range, type) is a ParameterError."""
    try:
        default = spec.declared_default(rclpy.parameter.Parameter.Type)
        return node.declare_parameter(spec.name, default, spec.descriptor()).value
    except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
        given = _overrides(node).get(spec.name)
        value = given.value if given is not None else None
        reason = ''
        if isinstance(exc, InvalidParameterTypeException):
            reason = f'{given.type_.name.lower()} given' if given is not None else str(exc)
            if isinstance(value, int) and isinstance(spec.default, float):
                reason += f': write {float(value)}'
        raise ParameterError(spec, value, reason) from None


def _overrides(node: Node) -> dict[str, rclpy.parameter.Parameter]:
    """Return the parameter values given to the node (`-p`, params files), by name.

    rclpy keeps them in `Node._parameter_overrides` and has no public accessor.
    """
    return dict(getattr(node, '_parameter_overrides', {}))


def warn_unknown_parameters(node: Node) -> list[str]:
    """Warn once about given parameter names the node does not have (misspelt, another node's).

    Return those names. rclpy ignores them silently; the warning names each, with the closest
    declared name when one is close.
    """
    declared = set(node._parameters)  # noqa: SLF001 - rclpy has no public list of declared names
    unknown = sorted(set(_overrides(node)) - declared)
    if unknown:
        hints = []
        for name in unknown:
            close = difflib.get_close_matches(name, sorted(declared), n=1)
            hints.append(f'{name} (did you mean {close[0]}?)' if close else name)
        node.get_logger().warning(
            f'unknown parameter{"s" if len(unknown) > 1 else ""} ignored: {", ".join(hints)}'
        )
    return unknown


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


def events_executor_class() -> type | None:
    """Return rclpy's EventsExecutor (rclpy.experimental, Jazzy >= 7.1.4), or None.

    None when this rclpy has none, or when `RAPTOR_EXECUTOR=single` asks for rclpy's
    SingleThreadedExecutor (for comparison, or if the events executor misbehaves); any other
    value than events or single is an error.
    """
    choice = os.environ.get('RAPTOR_EXECUTOR', 'events')
    if choice not in ('events', 'single'):
        raise ValueError(f'RAPTOR_EXECUTOR: {choice!r} is not events or single')
    if choice == 'single':
        return None
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        return None
    return EventsExecutor


def spin_nodes(
    nodes: Sequence[Node], events: bool = True, stop: Callable[[], bool] | None = None
) -> None:
    """Spin `nodes` on one executor until shutdown or `stop()`.

    The EventsExecutor when `events` and available: it runs the wait and the dispatch in C++
    (bench_latency compares the two). Its `spin()` fires no timer and holds a core in these
    wheels, so either executor is driven by `spin_once` in a loop, which also sees `stop`
    within 0.1 s.
    """
    events_class = events_executor_class() if events else None
    executor = rclpy.executors.SingleThreadedExecutor() if events_class is None else events_class()
    for node in nodes:
        executor.add_node(node)
    while rclpy.ok() and not (stop and stop()):
        executor.spin_once(timeout_sec=0.1)


_STOP_REQUESTED = False


def stop_requested() -> bool:
    """Whether this process was asked to stop (SIGINT/SIGTERM under run_nodes).

    The executor finishes the callback under way when the signal arrives (Python runs the handler
    inside it), so a supervision callback can read this to tell its own process's shutdown from a
    fault: the graph's other nodes stop around it and their messages cease.
    """
    return _STOP_REQUESTED


class StopSignals:
    """SIGINT and SIGTERM as a request to stop spinning, taken between callbacks.

    rclpy's own handlers shut the context down at once, under a running callback: its publish or
    log then fails ("publisher's context is invalid", a FATAL "Exception in timers callback"),
    and `close()` can neither log nor publish a last command. Here the executor loop stops, each
    node's `close()` runs with the context valid, and only then is rclpy shut down. A second
    signal acts at once (KeyboardInterrupt, or the default SIGTERM).
    """

    def __init__(self) -> None:
        self.received: int | None = None

    def install(self) -> None:
        """Handle SIGINT and SIGTERM in this (the main) thread."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum: int, _frame: Any) -> None:
        global _STOP_REQUESTED
        self.received = signum
        _STOP_REQUESTED = True
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)

    def __call__(self) -> bool:
        """Whether a stop was asked for."""
        return self.received is not None


def spin_node(node: Node, events: bool = True) -> None:
    """Spin one node until shutdown (see `spin_nodes`)."""
    spin_nodes([node], events)


def run_nodes(
    factories: Sequence[Callable[[], Node]], args: list[str] | None = None, events: bool = True
) -> int:
    """Init rclpy, create the nodes, spin them on one executor until SIGINT/SIGTERM, shut down.

    A node may end the process itself: it sets its attribute `exit_code` (an int; non-zero: it
    failed, and has logged why), the spinning stops after that callback, every node closes, and
    the exit code is returned (the first node's that set one; 0 otherwise).

    One node is a ROS 2 executable; several are a composition (one process, one executor,
    as ros2's component container). A node may define `close()` for work that must finish
    before exit (flush a file, zero an actuator); it runs on every exit path, before rclpy
    shuts down (`StopSignals`), so it may still log and publish. `events=False` keeps rclpy's
    SingleThreadedExecutor (a node that relies on callback groups). A parameter the node
    refuses at start, or a params file that does not parse, is one line on stderr and exit 2;
    given parameter names the node does not have are warned about by name.

    Once the nodes are built, everything allocated so far (modules, models, messages types)
    is moved out of the garbage collector's reach (`gc.freeze`), so that a full collection in
    the loop scans only what the loop allocates (`benchmarks/bench_gc.py`).
    """
    stop = StopSignals()
    _init_or_exit(args)
    stop.install()
    nodes: list[Node] = []
    refused: ParameterError | None = None
    try:
        for factory in factories:
            nodes.append(factory())
            warn_unknown_parameters(nodes[-1])
        gc.freeze()
        spin_nodes(nodes, events, lambda: stop() or _exit_code(nodes) is not None)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParameterError as exc:
        refused = exc
    except Exception:
        # A node that ends itself shuts the context down (mcap_replay at the end of the file),
        # and a callback running then fails (RCLError "context is invalid"): the exit asked for.
        if rclpy.ok():
            raise
    finally:
        for node in reversed(nodes):
            close = getattr(node, 'close', None)
            if callable(close):
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    if refused is not None:
        _refuse(str(refused))
    return _exit_code(nodes) or 0


def _exit_code(nodes: Sequence[Node]) -> int | None:
    """Return the first `exit_code` a node set, or None."""
    return next((c for c in (getattr(n, 'exit_code', None) for n in nodes) if c is not None), None)


def _refuse(text: str) -> None:
    """Exit 2 with one line on stderr: the parameter, the value and what is allowed."""
    print(f'{Path(sys.argv[0]).name}: {text}', file=sys.stderr, flush=True)
    sys.exit(2)


def _init_or_exit(args: list[str] | None) -> None:
    """rclpy.init; a params file or `-p` rule that does not parse is one line and exit 2."""
    # rcl logs its own ERROR line before it raises; the line below says what it means.
    rclpy.logging.set_logger_level('rcl', rclpy.logging.LoggingSeverity.FATAL)
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:
        text = ' '.join(str(exc).split())
        if 'param' not in text:
            raise
        # rcl's message: 'failed to initialize rcl: <what>, at <source file:line>, ...'
        text = text.removeprefix('failed to initialize rcl: ').split(', at /')[0].strip()
        _refuse(f'bad parameters: {text}')
    rclpy.logging.set_logger_level('rcl', rclpy.logging.LoggingSeverity.UNSET)


def run_node(
    factory: Callable[[], Node], args: list[str] | None = None, events: bool = True
) -> int:
    """Run one node as its own executable (see `run_nodes`); its exit code."""
    return run_nodes([factory], args, events)
