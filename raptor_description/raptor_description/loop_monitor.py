"""A loop's own view of its timing: achieved rate and worst period over the last second.

Pure (no rclpy): the node calls `tick(now)` once per loop cycle and `status(now)` when it
reports. Times are seconds on a monotonic clock.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

#: Diagnostic levels, as diagnostic_msgs/DiagnosticStatus numbers them.
LEVEL_OK, LEVEL_WARN, LEVEL_ERROR = 0, 1, 2
WARN_FRACTION = 0.95  # below this fraction of the nominal rate: WARN
ERROR_FRACTION = 0.80  # below this fraction: ERROR


@dataclass(frozen=True)
class LoopStatus:
    """What a loop reports: rates in Hz, periods and durations in s."""

    nominal_hz: float
    rate_hz: float
    worst_period_s: float
    level: int
    low_s: float  # current stretch below ERROR_FRACTION of nominal [s]
    longest_low_s: float  # longest such stretch since start [s]
    judged: bool  # False during the first window (too early to judge)

    def values(self) -> dict[str, str]:
        """Key/values for /diagnostics."""
        return {
            'loop_nominal_hz': f'{self.nominal_hz:.1f}',
            'loop_rate_hz': f'{self.rate_hz:.1f}',
            'loop_worst_period_ms': f'{self.worst_period_s * 1e3:.1f}',
            'loop_longest_low_s': f'{self.longest_low_s:.2f}',
            'loop_judged': str(self.judged).lower(),
        }

    def problem(self) -> str:
        """Return a short text when the level is not OK, else ''."""
        if self.level == LEVEL_OK:
            return ''
        return (
            f'loop at {self.rate_hz:.0f} Hz of {self.nominal_hz:.0f} Hz nominal '
            f'(worst period {self.worst_period_s * 1e3:.0f} ms)'
        )


class LoopMonitor:
    """Counts the ticks of one loop in a sliding window of `window` s."""

    def __init__(self, nominal_hz: float, window: float = 1.0) -> None:
        if not nominal_hz > 0.0 or not window > 0.0:
            raise ValueError(f'nominal_hz {nominal_hz} and window {window} must be > 0')
        self.nominal_hz = float(nominal_hz)
        self.window = float(window)
        self._ticks: deque[float] = deque()
        self._before: float | None = None  # the last tick that left the window
        self._first: float | None = None
        self._last_status: float | None = None
        self._low_s = 0.0
        self._longest_low_s = 0.0

    def tick(self, now: float) -> None:
        """Record one completed cycle at `now`."""
        ticks = self._ticks
        ticks.append(now)
        if self._first is None:
            self._first = now
        limit = now - self.window
        while ticks[0] < limit:
            self._before = ticks.popleft()

    def status(self, now: float) -> LoopStatus:
        """Rate and worst period over [now - window, now]; updates the low-rate stretch."""
        ticks = self._ticks
        limit = now - self.window
        while ticks and ticks[0] < limit:
            self._before = ticks.popleft()
        rate = len(ticks) / self.window
        # Every period that ends in the window counts, and so does the gap since the last tick:
        # a stopped loop shows its stop.
        edges = [*([] if self._before is None else [self._before]), *ticks, now]
        worst = min(max((b - a for a, b in zip(edges, edges[1:])), default=0.0), self.window)
        judged = self._first is not None and now - self._first >= self.window
        fraction = rate / self.nominal_hz
        level = LEVEL_OK
        if judged and fraction < ERROR_FRACTION:
            level = LEVEL_ERROR
        elif judged and fraction < WARN_FRACTION:
            level = LEVEL_WARN
        if level == LEVEL_ERROR and self._last_status is not None:
            self._low_s += now - self._last_status
            self._longest_low_s = max(self._longest_low_s, self._low_s)
        elif level != LEVEL_ERROR:
            self._low_s = 0.0
        self._last_status = now
        return LoopStatus(
            self.nominal_hz, rate, worst, level, self._low_s, self._longest_low_s, judged
        )
