"""Shared rclpy shell of the driver nodes: a serial I/O thread beside the executor."""

from __future__ import annotations

from pathlib import Path
import sys
import threading
from typing import Any, Callable

from rclpy.node import Node
from rclpy.publisher import Publisher

from raptor_description.ros.node import run_node
from raptor_driver.transport import PortOpenError, SerialTransport


def run_serial_io_node(
    factory: Callable[[], 'SerialIoNode'], args: list[str] | None = None
) -> None:
    """Run `run_node` on rclpy's SingleThreadedExecutor, the one the I/O thread was tuned beside.

    See docs/live_graph.md, "hil.sh on this machine". A port that does not open is one line on
    stderr and exit code 1.
    """
    try:
        run_node(factory, args, events=False)
    except PortOpenError as exc:
        print(f'{Path(sys.argv[0]).name}: error: {exc}', file=sys.stderr)
        sys.exit(1)


class SerialIoNode(Node):
    """A Node whose `io_step()` runs in a loop on its own thread until `close()`.

    Publishing from that thread goes through `publish()`, which turns the error
    of a publisher whose context is shutting down (SIGINT) into a clean stop.
    """

    @staticmethod
    def prefer_io_thread() -> None:
        """Cut the GIL switch interval to 0.5 ms.

        An I/O thread woken by its port then gets the interpreter back quickly from the executor
        thread.
        """
        sys.setswitchinterval(5e-4)

    def start_io(self) -> None:
        """Start the I/O thread (call at the end of __init__; see `prefer_io_thread`)."""
        self.prefer_io_thread()
        self._stop = threading.Event()
        self._io = threading.Thread(target=self._io_run, name=f'{self.get_name()}_io', daemon=True)
        self._io.start()

    def io_step(self) -> None:
        """One pass of the I/O loop (must block for a bounded time)."""
        raise NotImplementedError

    def _io_run(self) -> None:
        while not self._stop.is_set():
            self.io_step()

    def read_port(self, transport: SerialTransport, timeout: float) -> bytes:
        """Bytes arriving within `timeout` s; b'' (logged, after a short pause) on an I/O error."""
        try:
            return transport.read(timeout)
        except OSError as exc:
            self.get_logger().error(
                f'serial read on {transport.url}: {exc}', throttle_duration_sec=1.0
            )
            self._stop.wait(0.02)
            return b''

    def publish(self, pub: Publisher, msg: Any) -> bool:
        """Publish from the I/O thread; False (and stop) once the context is shut down."""
        try:
            pub.publish(msg)
            return True
        except RuntimeError:
            if self.context.ok():
                raise
            self._stop.set()
            return False

    def stop_io(self) -> None:
        """Stop and join the I/O thread."""
        self._stop.set()
        self._io.join(timeout=2.0)
