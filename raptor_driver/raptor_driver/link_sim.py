"""Link simulator: two ptys joined by a relay that models a half-duplex BPM line.

Bytes written on one side go through a `BpmLine` (encode, half-bit symbol flips
at `ber`, sampling with a clock error, clock recovery, UART deframing), may be
dropped (`drop_rate` per byte), are delayed by `delay` s plus their wire time at
`baud` on one shared (half-duplex) line, and come out on the other side. `cut()`
pulls the cable: everything sent is lost until `restore()`. With `tap=True` a
third pty receives a copy of everything delivered in both directions (a bus
listener for serial_sniffer). Runs in a daemon thread of the calling process.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import errno
import heapq
import os
import select
import threading
import time
import tty

import numpy as np

from raptor_driver.bpm import BpmLine, LineStats
from raptor_driver.transport import wire_time


@dataclass
class _Pty:
    master: int
    slave: int
    path: str

    @classmethod
    def open(cls) -> '_Pty':
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        return cls(master, slave, os.ttyname(slave))

    def close(self) -> None:
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass


@dataclass
class RelayStats:
    """Counters of one direction of the relay."""

    line: LineStats = field(default_factory=LineStats)
    bytes_dropped: int = 0
    bytes_lost_cut: int = 0
    bytes_delivered: int = 0
    overflow: int = 0


class LinkSimulator:
    """Two pty endpoints `port_a` (topside) and `port_b` (arm) joined through a line model."""

    def __init__(
        self,
        baud: int = 115200,
        ber: float = 0.0,
        delay: float = 0.0,
        drop_rate: float = 0.0,
        rate_error: float = 0.0,
        line_code: bool = True,
        tap: bool = False,
        seed: int | None = None,
    ) -> None:
        if baud <= 0 or not 0 <= ber < 0.5 or delay < 0 or not 0 <= drop_rate <= 1:
            raise ValueError('need baud > 0, 0 <= ber < 0.5, delay >= 0, 0 <= drop_rate <= 1')
        rng = np.random.default_rng(seed)
        self.baud, self.delay, self.drop_rate, self.line_code = baud, delay, drop_rate, line_code
        self._rng = rng
        self._a, self._b = _Pty.open(), _Pty.open()
        self._tap = _Pty.open() if tap else None
        self._lines = {
            self._a.master: BpmLine(
                ber, rate_error, rng=np.random.default_rng(rng.integers(2**63))
            ),
            self._b.master: BpmLine(
                ber, rate_error, rng=np.random.default_rng(rng.integers(2**63))
            ),
        }
        self.stats = {
            'a_to_b': RelayStats(self._lines[self._a.master].stats),
            'b_to_a': RelayStats(self._lines[self._b.master].stats),
        }
        self._cut = threading.Event()
        self._stop = threading.Event()
        self._wake_r, self._wake_w = os.pipe()
        self._thread = threading.Thread(target=self._run, name='link_sim', daemon=True)

    @property
    def port_a(self) -> str:
        """Device path of the topside end."""
        return self._a.path

    @property
    def port_b(self) -> str:
        """Device path of the arm end."""
        return self._b.path

    @property
    def port_tap(self) -> str | None:
        """Device path of the listen-only tap (None without tap)."""
        return self._tap.path if self._tap else None

    def start(self) -> 'LinkSimulator':
        """Start relaying."""
        self._thread.start()
        return self

    def cut(self) -> None:
        """Pull the cable: bytes in both directions are lost."""
        self._cut.set()

    def restore(self) -> None:
        """Plug the cable back in."""
        self._cut.clear()

    @property
    def is_cut(self) -> bool:
        """True while the cable is pulled."""
        return self._cut.is_set()

    def stop(self) -> None:
        """Stop the relay and close the ptys."""
        self._stop.set()
        os.write(self._wake_w, b'x')
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for p in (self._a, self._b, self._tap):
            if p:
                p.close()
        os.close(self._wake_r)
        os.close(self._wake_w)

    def __enter__(self) -> 'LinkSimulator':
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ---- relay thread -------------------------------------------------------
    def _run(self) -> None:
        ends = {
            self._a.master: (self._b.master, self.stats['a_to_b']),
            self._b.master: (self._a.master, self.stats['b_to_a']),
        }
        queue: list[tuple[float, int, int, bytes]] = []  # (due, order, dest fd, data)
        line_free = 0.0
        order = 0
        while not self._stop.is_set():
            timeout = max(0.0, queue[0][0] - time.monotonic()) if queue else 0.1
            ready, _, _ = select.select(
                [self._a.master, self._b.master, self._wake_r], [], [], timeout
            )
            now = time.monotonic()
            for fd in ready:
                if fd == self._wake_r:
                    continue
                try:
                    data = os.read(fd, 4096)
                except OSError as exc:
                    if exc.errno in (errno.EAGAIN, errno.EIO):
                        continue
                    raise
                dest, stats = ends[fd]
                start = max(now + self.delay, line_free)
                line_free = start + wire_time(len(data), self.baud)
                if self._cut.is_set():
                    stats.bytes_lost_cut += len(data)
                    continue
                data = self._impair(fd, data, stats)
                heapq.heappush(queue, (line_free, order, dest, data))
                order += 1
            while queue and queue[0][0] <= time.monotonic():
                _, _, dest, data = heapq.heappop(queue)
                stats = self.stats['a_to_b' if dest == self._b.master else 'b_to_a']
                self._deliver(dest, data, stats)

    def _impair(self, fd: int, data: bytes, stats: RelayStats) -> bytes:
        if self.drop_rate > 0:
            keep = self._rng.random(len(data)) >= self.drop_rate
            stats.bytes_dropped += int(len(data) - keep.sum())
            data = bytes(np.frombuffer(data, dtype=np.uint8)[keep])
        return self._lines[fd].transmit(data) if self.line_code else data

    def _deliver(self, dest: int, data: bytes, stats: RelayStats) -> None:
        if not data or self._cut.is_set():
            stats.bytes_lost_cut += len(data) if self._cut.is_set() else 0
            return
        for fd in (dest, self._tap.master if self._tap else None):
            if fd is None:
                continue
            try:
                os.write(fd, data)
            except BlockingIOError:
                stats.overflow += len(data)
        stats.bytes_delivered += len(data)
