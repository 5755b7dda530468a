"""Pure helpers of sim_plant: command check, watchdog, real-time schedule."""
import numpy as np

from raptor_dynamics.sim_core import CommandWatchdog, RealtimeSchedule, check_effort


def test_check_effort():
    limit = np.array([10.0, 10.0, 10.0, 1.0, 1.0, 1.0])
    tau, reason = check_effort([1, 2, 3, 0.5, 0.5, -1.0], limit)
    assert reason is None and tau.tolist() == [1, 2, 3, 0.5, 0.5, -1.0]
    assert check_effort([1.0] * 5, limit) == (None, 'wrong_length')
    assert check_effort([], limit) == (None, 'wrong_length')
    assert check_effort([0, 0, 0, float('nan'), 0, 0], limit) == (None, 'non_finite')
    assert check_effort([0, 0, 0, 0, 0, float('-inf')], limit) == (None, 'non_finite')
    tau, reason = check_effort([0, 0, 0, 0, 0, 9.9], limit)  # saturated at the limit
    assert reason is None and tau.tolist() == [0, 0, 0, 0, 0, 1.0]
    tau, reason = check_effort([-95.0, 0, 0, 0, 0, 0], limit)
    assert reason is None and tau[0] == -10.0
    assert check_effort([0, 0, 0, 0, 0, 10.01], limit) == (None, 'absurd')
    assert check_effort([1e300, 0, 0, 0, 0, 0], limit) == (None, 'absurd')


def test_watchdog_zeroes_stale_command_and_counts_trips():
    w = CommandWatchdog(0.1)
    assert w.stale(0.0) and not w.received_any()
    assert np.all(w.command(0.0) == 0.0) and w.trips == 0  # nothing received yet: not a trip
    w.accept(np.full(6, 2.0), 1.0)
    assert np.all(w.command(1.09) == 2.0)
    assert np.all(w.command(1.1001) == 0.0) and w.trips == 1
    w.command(1.5)
    assert w.trips == 1  # one trip per loss of commands
    w.accept(np.full(6, 3.0), 2.0)
    assert np.all(w.command(2.05) == 3.0)
    w.command(2.2)
    assert w.trips == 2


def test_schedule_keeps_step_with_the_clock_and_drops_a_backlog():
    s = RealtimeSchedule(dt=0.001, start=10.0, max_lag=0.1)
    assert s.due(10.0) == 0
    assert s.due(10.0021) == 2
    total = 2
    for k in range(1, 1000):  # irregular ticks: the step count follows wall time exactly
        total += s.due(10.0021 + k * 0.00173)
    assert total == int((0.0021 + 999 * 0.00173) / 0.001)
    assert s.dropped == 0
    # A 1 s stall: only max_lag worth of steps is caught up, the rest is dropped and shifts the map.
    before = s.done
    n = s.due(10.0021 + 999 * 0.00173 + 1.0)
    assert n == 100 and s.dropped == int((0.0021 + 999 * 0.00173 + 1.0) / 0.001) - before - 100
    assert s.shift == s.dropped * 0.001
    assert s.due(10.0021 + 999 * 0.00173 + 1.0 + 0.005) == 5
