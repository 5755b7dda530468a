"""Tether conditions (delay, jitter, loss) as a delay line: the pure core of tether_relay.

A stand-in for `tc netem` where the kernel lacks it: every message pushed at
time t [s] is skipped when it follows the last accepted one by less than
`min_interval` (a telemetry rate limit with slots
`min_interval` apart, counted apart from losses), dropped
with probability `loss`, or released at
t + delay + U(-jitter, +jitter), never before a message pushed earlier (a
tether is one link: no reordering, as DDS would discard a late older sample
anyway). Time is passed in; nothing here reads a clock.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math
import random
from typing import Generic, TypeVar

T = TypeVar('T')


@dataclass(frozen=True)
class TetherConditions:
    """One-way link conditions: delay and jitter [s], loss probability [0, 1)."""

    delay: float = 0.0
    jitter: float = 0.0
    loss: float = 0.0

    def __post_init__(self) -> None:
        for name in ('delay', 'jitter', 'loss'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f'{name} must be finite and >= 0, got {value}')
        if self.loss >= 1.0:
            raise ValueError(f'loss must be below 1, got {self.loss}')


@dataclass
class DelayLineStats:
    """Counts of one delay line since it was made."""

    received: int = 0
    throttled: int = 0
    dropped: int = 0
    released: int = 0

    @property
    def pending(self) -> int:
        """Messages accepted and not yet released."""
        return self.received - self.throttled - self.dropped - self.released


class DelayLine(Generic[T]):
    """FIFO of messages released after the tether delay, with random drops."""

    def __init__(
        self, conditions: TetherConditions, seed: int | None = None, min_interval: float = 0.0
    ) -> None:
        if not math.isfinite(min_interval) or min_interval < 0.0:
            raise ValueError(f'min_interval must be finite and >= 0, got {min_interval}')
        self.conditions = conditions
        self.min_interval = min_interval
        self.stats = DelayLineStats()
        self._next_slot = -math.inf
        self._rng = random.Random(seed)
        self._queue: deque[tuple[float, T]] = deque()
        self._last_release = -math.inf

    def push(self, t: float, item: T) -> bool:
        """Offer `item` received at `t` [s]; False when it is throttled or lost."""
        if not math.isfinite(t):
            raise ValueError(f't must be finite, got {t}')
        self.stats.received += 1
        if self.min_interval > 0.0:
            if t < self._next_slot - 1e-9:
                self.stats.throttled += 1
                return False
            # Slots advance by exactly min_interval (the mean rate is max_rate even when the
            # input jitters); after a gap the next slot is one interval from now.
            late = t - self._next_slot
            self._next_slot = (
                self._next_slot if late < self.min_interval else t
            ) + self.min_interval
        c = self.conditions
        if c.loss > 0.0 and self._rng.random() < c.loss:
            self.stats.dropped += 1
            return False
        jitter = self._rng.uniform(-c.jitter, c.jitter) if c.jitter > 0.0 else 0.0
        release = max(t + max(0.0, c.delay + jitter), self._last_release)
        self._last_release = release
        self._queue.append((release, item))
        return True

    def pop_due(self, t: float) -> list[T]:
        """Every message whose release time is <= `t` [s], oldest first."""
        out: list[T] = []
        while self._queue and self._queue[0][0] <= t:
            out.append(self._queue.popleft()[1])
        self.stats.released += len(out)
        return out

    def next_release(self) -> float | None:
        """Release time [s] of the oldest pending message, None when empty."""
        return self._queue[0][0] if self._queue else None


@dataclass(frozen=True)
class Route:
    """One topic carried over the tether.

    Message type, source, destination, rate limit [Hz] (0: none).
    """

    msg_type: str
    src: str
    dst: str
    max_rate: float = 0.0

    @property
    def min_interval(self) -> float:
        """Shortest accepted spacing of messages [s] (0: every message)."""
        return 1.0 / self.max_rate if self.max_rate > 0.0 else 0.0


def parse_route(text: str) -> Route:
    """Parse 'pkg/msg/Type src_topic dst_topic [max_rate_hz]'; ValueError naming what is wrong."""
    parts = text.split()
    if len(parts) not in (3, 4):
        raise ValueError(f'route {text!r}: expected "pkg/msg/Type src dst [max_rate_hz]"')
    msg_type, src, dst = parts[:3]
    try:
        max_rate = float(parts[3]) if len(parts) == 4 else 0.0
    except ValueError:
        max_rate = math.nan
    if not math.isfinite(max_rate) or max_rate < 0.0:
        raise ValueError(f'route {text!r}: max_rate {parts[3]!r} is not a rate >= 0 [Hz]')
    pieces = msg_type.split('/')
    if len(pieces) != 3 or pieces[1] != 'msg' or not all(pieces):
        raise ValueError(f'route {text!r}: type {msg_type!r} is not of the form pkg/msg/Type')
    if src == dst:
        raise ValueError(f'route {text!r}: source and destination are the same topic (a loop)')
    return Route(msg_type, src, dst, max_rate)
