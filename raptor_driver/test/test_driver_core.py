"""Driver core: disarmed start, arming rules, effort gating, link loss and recovery."""

import math

import pytest

from raptor_driver.codec import FrameCodec
from raptor_driver.driver_core import check_timing, DriverConfig, DriverCore, LinkState
from raptor_driver.frame_spec import load_frame_spec

CODEC = FrameCodec(load_frame_spec())
CFG = DriverConfig(cycle_period=0.01, response_timeout=0.005, turnaround=0.0005, link_timeout=0.1)


def _answer(core, frame, q=(0.1,) * 6, flags=('brakes_on',)):
    sent = CODEC.decode(frame)
    return CODEC.encode('joint_telemetry', {'position': q, 'status': set(flags)}, sent.seq)


def _cycle(core, t, answer=True, **kw):
    """Run one poll cycle from t; return (sent frame, telemetry list).

    Events go to core.events_seen.
    """
    frame = core.poll(t)
    assert frame is not None
    tel = core.receive(_answer(core, frame, **kw), t + 0.002) if answer else []
    core.events_seen = core.update(t + 0.009)
    return CODEC.decode(frame), tel


def test_starts_disarmed_sends_heartbeats_and_refuses_arming_without_telemetry():
    core = DriverCore(CODEC, CFG)
    assert not core.armed and core.link is LinkState.WAITING
    assert core.request_arm(True, 0.0) == (False, 'refused: waiting for telemetry')
    core.set_effort([10.0] * 6, 0.0)
    sent, tel = _cycle(core, 0.0)
    assert sent.message == 'heartbeat' and CODEC.value(sent, 'arm_state') == 'disarmed'
    assert len(tel) == 1 and tel[0].position == pytest.approx((0.1,) * 6, abs=3e-5)
    assert core.link is LinkState.CONNECTED and core.events_seen == ['link up']


def test_armed_sends_only_efforts_received_after_arming():
    core = DriverCore(CODEC, CFG)
    _cycle(core, 0.0)
    core.set_effort([5.0] * 6, 0.005)
    assert core.request_arm(True, 0.01) == (True, 'armed')
    sent, _ = _cycle(core, 0.01)
    assert sent.message == 'heartbeat' and CODEC.value(sent, 'arm_state') == 'armed'
    assert core.set_effort([1.0, -2.0, 3.0, 0.0, 0.0, 135.0], 0.015) is None
    sent, _ = _cycle(core, 0.02)
    assert sent.message == 'joint_command'
    assert CODEC.value(sent, 'effort') == pytest.approx((1.0, -2.0, 3.0, 0.0, 0.0, 135.0))
    # A stale command is not repeated: heartbeat after command_timeout.
    sent, _ = _cycle(core, 0.2)
    assert sent.message == 'heartbeat'


@pytest.mark.parametrize(
    'effort, match',
    [
        ([0.0] * 5, 'expected 6'),
        ([math.nan] + [0.0] * 5, 'not finite'),
        ([0.0] * 5 + [136.0], r'effort\[5\]'),
        ([-1501.0] + [0.0] * 5, 'outside the limit'),
    ],
)
def test_efforts_outside_limits_refused_and_not_sent(effort, match):
    core = DriverCore(CODEC, CFG)
    _cycle(core, 0.0)
    core.request_arm(True, 0.01)
    core.set_effort([1.0] * 6, 0.01)
    reason = core.set_effort(effort, 0.011)
    assert reason and __import__('re').search(match, reason)
    assert core.counters.efforts_refused == 1
    sent, _ = _cycle(core, 0.02)
    assert CODEC.value(sent, 'effort') == pytest.approx((1.0,) * 6)  # the last good one


def test_link_loss_disarms_and_recovery_needs_new_arm():
    core = DriverCore(CODEC, CFG)
    _cycle(core, 0.0)
    core.request_arm(True, 0.01)
    t = 0.01
    lost_at = None
    while t < 0.3:
        core.set_effort([1.0] * 6, t)
        _cycle(core, t, answer=t < 0.05)
        if 'link lost' in core.events_seen:
            lost_at = t + 0.009
            break
        t += 0.01
    assert lost_at is not None and not core.armed
    assert lost_at - 0.042 <= CFG.link_timeout + CFG.cycle_period  # last answer at 0.042
    assert core.schedule.stats.timeouts >= 9
    t = round(lost_at + 0.001, 4)  # the next cycle slot
    sent, tel = _cycle(core, t)
    assert sent.message == 'heartbeat' and tel and core.link is LinkState.CONNECTED
    assert core.events_seen == ['link recovered'] and not core.armed
    core.set_effort([1.0] * 6, t + 0.01)
    sent, _ = _cycle(core, t + 0.01)
    assert sent.message == 'heartbeat'  # still disarmed: no motion without a new arm call
    assert core.request_arm(True, t + 0.02)[0]


def test_wrong_answers_rejected():
    core = DriverCore(CODEC, CFG)
    frame = core.poll(0.0)
    seq = CODEC.decode(frame).seq
    bad_seq = CODEC.encode(
        'joint_telemetry', {'position': [0.0] * 6, 'status': set()}, (seq + 1) % 256
    )
    wrong_type = CODEC.encode('heartbeat', {'arm_state': 0}, seq)
    implausible = CODEC.encode(
        'joint_telemetry', {'position': [4.0] + [0.0] * 5, 'status': set()}, seq
    )
    assert core.receive(bad_seq + wrong_type + implausible, 0.001) == []
    assert core.counters.telemetry_rejected == 2 and core.schedule.stats.stray == 1
    assert core.link is LinkState.WAITING


def test_timing_check():
    spec_frames = 20 + 28
    assert check_timing(CFG, CODEC, 115200) is None
    reason = check_timing(DriverConfig(cycle_period=0.004, response_timeout=0.0035), CODEC, 115200)
    assert 'response_timeout' in reason and f'{spec_frames * 10 / 115200 * 1e3:.2f} ms' in reason
