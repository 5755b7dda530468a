"""Tether conditions (delay, jitter, loss) as a delay line: the pure core of tether_relay.

A stand-in for `tc netem` where the kernel lacks it: every message pushed at
time t [s] is dropped with probability `loss`, or released at
t + delay + U(-jitter, +jitter), never before a message pushed earlier (a
tether is one link: no reordering, as DDS would discard a late older sample
anyway). Time is passed in; nothing here reads a clock.
"""
from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass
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
    dropped: int = 0
    released: int = 0

    @property
    def pending(self) -> int:
        """Messages accepted and not yet released."""
        return self.received - self.dropped - self.released


class DelayLine(Generic[T]):
    """FIFO of messages released after the tether delay, with random drops."""

    def __init__(self, conditions: TetherConditions, seed: int | None = None) -> None:
        self.conditions = conditions
        self.stats = DelayLineStats()
        self._rng = random.Random(seed)
        self._queue: deque[tuple[float, T]] = deque()
        self._last_release = -math.inf

    def push(self, t: float, item: T) -> bool:
        """Offer `item` received at `t` [s]; False when the link drops it."""
        if not math.isfinite(t):
            raise ValueError(f't must be finite, got {t}')
        self.stats.received += 1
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
    """One topic carried over the tether: message type, source and destination topic."""

    msg_type: str
    src: str
    dst: str


def parse_route(text: str) -> Route:
    """Parse 'pkg/msg/Type src_topic dst_topic'; ValueError naming what is wrong."""
    parts = text.split()
    if len(parts) != 3:
        raise ValueError(f'route {text!r}: expected "pkg/msg/Type src dst"')
    msg_type, src, dst = parts
    pieces = msg_type.split('/')
    if len(pieces) != 3 or pieces[1] != 'msg' or not all(pieces):
        raise ValueError(f'route {text!r}: type {msg_type!r} is not of the form pkg/msg/Type')
    if src == dst:
        raise ValueError(f'route {text!r}: source and destination are the same topic (a loop)')
    return Route(msg_type, src, dst)
