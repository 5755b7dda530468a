"""LoopMonitor: achieved rate, worst period and the low-rate stretch of a loop, time passed in."""

import pytest

from raptor_description.loop_monitor import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, LoopMonitor


def run(monitor: LoopMonitor, start: float, end: float, period: float) -> float:
    t = start
    while t < end - 1e-12:
        monitor.tick(t)
        t += period
    return t


def test_a_loop_at_its_rate_is_ok_and_not_judged_in_its_first_window():
    m = LoopMonitor(100.0)
    run(m, 0.0, 0.5, 0.01)
    early = m.status(0.5)
    assert not early.judged and early.level == LEVEL_OK
    run(m, 0.5, 3.0, 0.01)
    s = m.status(3.0)
    assert s.judged and s.level == LEVEL_OK
    assert s.rate_hz == pytest.approx(100.0, abs=1.0)
    assert s.worst_period_s == pytest.approx(0.01, abs=1e-6)
    assert s.values()['loop_judged'] == 'true' and s.problem() == ''


def test_rate_levels_warn_below_95_and_error_below_80_percent():
    m = LoopMonitor(100.0)
    run(m, 0.0, 2.0, 1 / 90.0)
    assert m.status(2.0).level == LEVEL_WARN
    m = LoopMonitor(100.0)
    run(m, 0.0, 2.0, 1 / 70.0)
    s = m.status(2.0)
    assert s.level == LEVEL_ERROR and 'Hz of 100 Hz nominal' in s.problem()


def test_a_stall_shows_as_worst_period_and_a_stopped_loop_as_a_growing_low_stretch():
    m = LoopMonitor(100.0)
    t = run(m, 0.0, 2.0, 0.01)
    t = run(m, t + 0.3, 3.0, 0.01)  # a 0.3 s stall at t = 2 s
    s = m.status(3.0)
    assert s.worst_period_s == pytest.approx(0.31, abs=0.011)
    assert s.level == LEVEL_ERROR  # 71 ticks in the last second: low from here
    for now in (3.5, 4.0, 4.5, 5.0):  # then the loop stops: reported every 0.5 s
        s = m.status(now)
    assert s.level == LEVEL_ERROR and s.rate_hz == 0.0
    assert s.low_s == pytest.approx(2.0) and s.longest_low_s == pytest.approx(2.0)
    assert s.worst_period_s == pytest.approx(1.0)  # the open gap counts, within the window
    run(m, 5.0, 7.0, 0.01)  # recovered: the stretch ends, the longest stays
    s = m.status(7.0)
    assert s.level == LEVEL_OK and s.low_s == 0.0 and s.longest_low_s == pytest.approx(2.0)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        LoopMonitor(0.0)
    with pytest.raises(ValueError):
        LoopMonitor(100.0, window=-1.0)
