"""Starting nodes: the executor choice, spinning, `run_node` / `run_nodes` (each main())."""

from __future__ import annotations

import gc
import os
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def events_executor_class() -> type | None:
    """Return rclpy's EventsExecutor (rclpy.experimental, Jazzy >= 7.1.4), or None.

    None when this rclpy has none, or when `RAPTOR_EXECUTOR=single` asks for rclpy's
    SingleThreadedExecutor (for comparison, or if the events executor misbehaves).
    """
    if os.environ.get('RAPTOR_EXECUTOR', 'events') == 'single':
        return None
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        return None
    return EventsExecutor


def spin_nodes(nodes: Sequence[Node], events: bool = True) -> None:
    """Spin `nodes` on one executor until shutdown: the EventsExecutor when `events` and available.

    The EventsExecutor runs the wait and the dispatch in C++ (bench_latency compares the two).
    Its `spin()` fires no timer and holds a core in these wheels, so it is driven by
    `spin_once` in a loop, which works.
    """
    events_class = events_executor_class() if events else None
    executor = rclpy.executors.SingleThreadedExecutor() if events_class is None else events_class()
    for node in nodes:
        executor.add_node(node)
    if events_class is None:
        executor.spin()
        return
    while rclpy.ok():
        executor.spin_once(timeout_sec=0.1)


def spin_node(node: Node, events: bool = True) -> None:
    """Spin one node until shutdown (see `spin_nodes`)."""
    spin_nodes([node], events)


def run_nodes(
    factories: Sequence[Callable[[], Node]], args: list[str] | None = None, events: bool = True
) -> None:
    """Init rclpy, create the nodes, spin them on one executor until SIGINT/SIGTERM, shut down.

    One node is a ROS 2 executable; several are a composition (one process, one executor,
    as ros2's component container). A node may define `close()` for work that must finish
    before exit (flush a file, zero an actuator); it runs on every exit path. `events=False`
    keeps rclpy's SingleThreadedExecutor (a node that relies on callback groups).

    Once the nodes are built, everything allocated so far (modules, models, messages types)
    is moved out of the garbage collector's reach (`gc.freeze`), so that a full collection in
    the loop scans only what the loop allocates (`benchmarks/bench_gc.py`).
    """
    rclpy.init(args=args)
    nodes: list[Node] = []
    try:
        for factory in factories:
            nodes.append(factory())
        gc.freeze()
        spin_nodes(nodes, events)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # SIGINT/SIGTERM shut the context down under a running callback, whose publish then
        # fails (RCLError "context is invalid"): that is the requested exit, not a failure.
        if rclpy.ok():
            raise
    finally:
        for node in reversed(nodes):
            close = getattr(node, 'close', None)
            if callable(close):
                close()
            node.destroy_node()
        try:
            rclpy.try_shutdown()
        except Exception:
            # The SIGINT handler may shut the context down between try_shutdown's check and its
            # own shutdown (RCLError "rcl_shutdown already called"): the exit asked for.
            if rclpy.ok():
                raise


def run_node(
    factory: Callable[[], Node], args: list[str] | None = None, events: bool = True
) -> None:
    """Run one node as its own executable (see `run_nodes`)."""
    run_nodes([factory], args, events)
