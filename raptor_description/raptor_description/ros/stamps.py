"""builtin_interfaces Time and Duration as integer nanoseconds or float seconds (pure).

`t` is anything with `sec` and `nanosec` (a Time, a Duration, a header stamp).
"""

from __future__ import annotations

import math
from typing import Any

NS_PER_S = 1_000_000_000


def to_ns(t: Any) -> int:
    """Nanoseconds of a Time or Duration."""
    return int(t.sec) * NS_PER_S + int(t.nanosec)


def to_s(t: Any) -> float:
    """Seconds of a Time or Duration."""
    return to_ns(t) * 1e-9


def from_ns(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a time in nanoseconds."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return sec, nanosec


def from_s(t: float) -> tuple[int, int]:
    """(sec, nanosec) of a time in seconds (nanosec rounded, at most 999999999)."""
    sec = math.floor(t)
    return int(sec), min(int(round((t - sec) * 1e9)), NS_PER_S - 1)
