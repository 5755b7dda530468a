"""The tether delay line: delay, jitter bounds, loss rate, order, bad input."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

from raptor_bringup_scripts.tether.tether_relay import DelayLine, parse_route, TetherConditions


def _drain(
    line: DelayLine[int], pushes: list[float], step: float = 1e-3
) -> list[tuple[float, int]]:
    """Push item i at pushes[i], poll every `step` s; (release time, item) in release order."""
    out: list[tuple[float, int]] = []
    t, i = 0.0, 0
    end = max(pushes) + 2.0
    while t < end:
        while i < len(pushes) and pushes[i] <= t:
            line.push(pushes[i], i)
            i += 1
        out += [(t, item) for item in line.pop_due(t)]
        t += step
    return out


def test_fixed_delay_releases_each_message_after_the_delay() -> None:
    line: DelayLine[int] = DelayLine(TetherConditions(delay=0.2))
    pushes = [k * 0.01 for k in range(50)]
    out = _drain(line, pushes)
    assert [item for _, item in out] == list(range(50))
    for t, item in out:
        assert pushes[item] + 0.2 - 1e-9 <= t <= pushes[item] + 0.2 + 1.5e-3
    assert line.stats.released == 50 and line.stats.pending == 0


def test_nothing_is_released_before_its_time() -> None:
    line: DelayLine[str] = DelayLine(TetherConditions(delay=0.05))
    line.push(1.0, 'a')
    assert line.pop_due(1.049) == []
    assert line.next_release() == pytest.approx(1.05)
    assert line.pop_due(1.05) == ['a']
    assert line.next_release() is None


def test_jitter_stays_within_bounds_and_never_reorders() -> None:
    line: DelayLine[int] = DelayLine(TetherConditions(delay=0.05, jitter=0.01), seed=3)
    pushes = [k * 0.002 for k in range(2000)]
    out = _drain(line, pushes)
    assert [item for _, item in out] == list(range(2000))
    lat = [t - pushes[item] for t, item in out]
    assert min(lat) >= 0.04 - 1e-9
    assert max(lat) <= 0.06 + 0.0015  # FIFO hold never exceeds delay + jitter
    assert max(lat) - min(lat) > 0.015  # the jitter is really there


def test_loss_rate_matches_the_probability() -> None:
    line: DelayLine[int] = DelayLine(TetherConditions(loss=0.01), seed=11)
    accepted = sum(line.push(k * 1e-3, k) for k in range(20000))
    dropped = 20000 - accepted
    assert line.stats.dropped == dropped
    # binomial(20000, 0.01): mean 200, sd ~14
    assert 140 <= dropped <= 260


def test_same_seed_same_drops() -> None:
    def drops(seed: int) -> list[bool]:
        line: DelayLine[int] = DelayLine(
            TetherConditions(delay=0.1, jitter=0.01, loss=0.2), seed=seed
        )
        return [line.push(k * 0.01, k) for k in range(300)]

    assert drops(5) == drops(5)
    assert drops(5) != drops(6)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(0.0, 10.0), min_size=1, max_size=60),
    st.floats(0.0, 0.3),
    st.floats(0.0, 0.05),
)
def test_release_order_is_push_order(times: list[float], delay: float, jitter: float) -> None:
    line: DelayLine[int] = DelayLine(TetherConditions(delay=delay, jitter=jitter), seed=1)
    times = sorted(times)
    for i, t in enumerate(times):
        line.push(t, i)
    released = line.pop_due(times[-1] + delay + jitter + 1e-6)
    assert released == list(range(len(times)))


@pytest.mark.parametrize(
    'kwargs', [{'delay': -0.1}, {'jitter': math.nan}, {'loss': 1.0}, {'loss': -0.5}]
)
def test_bad_conditions_are_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        TetherConditions(**kwargs)


def test_non_finite_time_is_refused() -> None:
    line: DelayLine[int] = DelayLine(TetherConditions())
    with pytest.raises(ValueError, match='finite'):
        line.push(math.inf, 1)
    assert line.stats.received == 0


def test_parse_route() -> None:
    r = parse_route('trajectory_msgs/msg/JointTrajectory topside/joint_setpoint joint_setpoint')
    assert (r.msg_type, r.src, r.dst) == (
        'trajectory_msgs/msg/JointTrajectory',
        'topside/joint_setpoint',
        'joint_setpoint',
    )
    for bad, why in [
        ('a b', 'expected'),
        ('JointState a b', 'form'),
        ('x/srv/Y a b', 'form'),
        ('sensor_msgs/msg/JointState a a', 'loop'),
    ]:
        with pytest.raises(ValueError, match=why):
            parse_route(bad)


def test_rate_limit_keeps_one_message_per_interval() -> None:
    line: DelayLine[int] = DelayLine(TetherConditions(delay=0.01), min_interval=0.01)
    accepted = [k for k in range(500) if line.push(k * 0.002, k)]  # 500 Hz in, 100 Hz out
    assert accepted == list(range(0, 500, 5))
    assert line.stats.throttled == 400 and line.stats.dropped == 0


def test_route_rate_limit_field() -> None:
    r = parse_route('sensor_msgs/msg/JointState joint_states topside/joint_states 100')
    assert r.max_rate == 100.0 and r.min_interval == pytest.approx(0.01)
    assert parse_route('sensor_msgs/msg/JointState a b').min_interval == 0.0
    for bad in (
        'sensor_msgs/msg/JointState a b fast',
        'sensor_msgs/msg/JointState a b -1',
        'sensor_msgs/msg/JointState a b nan',
    ):
        with pytest.raises(ValueError, match='max_rate'):
            parse_route(bad)
    with pytest.raises(ValueError, match='min_interval'):
        DelayLine(TetherConditions(), min_interval=-1.0)


def test_rate_limit_mean_rate_holds_with_jittery_input() -> None:
    import random

    rng = random.Random(2)
    line: DelayLine[int] = DelayLine(TetherConditions(), min_interval=0.01)
    times = [k * 0.002 + rng.uniform(-5e-4, 5e-4) for k in range(5000)]  # 10 s at ~500 Hz
    accepted = sum(line.push(t, k) for k, t in enumerate(times))
    assert 995 <= accepted <= 1001
