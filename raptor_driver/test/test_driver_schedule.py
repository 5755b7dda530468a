"""Half-duplex poll schedule: cycle timing, response matching, timeouts, turnaround."""

import pytest

from raptor_driver.schedule import PollSchedule, PollState


def test_cycle_rate_and_turnaround():
    s = PollSchedule(cycle_period=0.01, response_timeout=0.004, turnaround=0.001)
    assert s.due(0.0)
    seq = s.begin(0.0)
    assert not s.due(0.002) and s.state is PollState.WAITING
    assert s.response(0.003, seq)
    assert s.state is PollState.TURNAROUND and s.stats.last_round_trip == pytest.approx(0.003)
    assert not s.due(0.0035)  # quiet line
    assert not s.due(0.009)  # idle but before the next cycle
    assert s.next_event() == pytest.approx(0.01)
    assert s.due(0.01)


def test_timeout_counted_and_late_answer_is_stray():
    s = PollSchedule(0.01, 0.004, 0.0005)
    seq = s.begin(0.0)
    assert not s.check(0.0039)
    assert s.check(0.004) and s.stats.timeouts == 1
    assert not s.response(0.0045, seq) and s.stats.stray == 1
    assert s.due(0.01)


def test_wrong_sequence_is_stray():
    s = PollSchedule(0.01, 0.004, 0.0)
    seq = s.begin(0.0)
    assert not s.response(0.001, (seq + 1) & 0xFF)
    assert s.response(0.002, seq)
    assert (s.stats.responses, s.stats.stray) == (1, 1)


def test_sequence_wraps_and_late_cycles_are_skipped():
    s = PollSchedule(0.001, 0.0005, 0.0)
    t = 0.0
    seqs = []
    for _ in range(300):
        while not s.due(t):
            t = s.next_event()
        seqs.append(s.begin(t))
        s.response(t + 0.0002, seqs[-1])
    assert seqs[:3] == [0, 1, 2] and seqs[256] == 0
    assert t == pytest.approx(0.299)  # exactly one cycle each
    s.due(t + 0.0105)
    s.begin(t + 0.0105)
    assert s.stats.skipped_cycles == 9  # slot t+0.001 served late, t+0.002..t+0.010 skipped
    assert s.next_event() == pytest.approx(t + 0.0105 + 0.0005)  # waiting for the answer
    assert s.check(t + 0.011) and s.stats.timeouts == 1
    assert s.next_event() == pytest.approx(t + 0.011)


def test_bad_config_refused():
    with pytest.raises(ValueError):
        PollSchedule(0.0, 0.001, 0.0)


def test_answer_read_after_the_deadline_before_the_master_gave_up_is_late_not_lost():
    s = PollSchedule(cycle_period=0.01, response_timeout=0.004, turnaround=0.001)
    assert s.due(0.0)
    seq = s.begin(0.0)
    assert s.response(0.0045, seq)  # no check() in between: the master had not timed it out
    assert (s.stats.responses, s.stats.late, s.stats.timeouts, s.stats.stray) == (1, 1, 0, 0)
    assert s.due(0.01)
    seq = s.begin(0.01)
    assert s.response(0.012, seq) and s.stats.late == 1  # in time
