"""Driver core: disarmed start, arming, effort and jaw command gating, link loss and recovery."""

import dataclasses
import math

import pytest

from raptor_driver.codec import FrameCodec
from raptor_driver.driver_config import check_timing, DriverConfig
from raptor_driver.driver_core import DriverCore, LinkState
from raptor_driver.frame_spec import default_spec_path, load_frame_spec, parse_frame_spec

CODEC = FrameCodec(load_frame_spec())
CFG = DriverConfig(cycle_period=0.01, response_timeout=0.005, turnaround=0.0005, link_timeout=0.1)


def _answer(core, frame, q=(0.1,) * 6, flags=('brakes_on',), jaw=0.05):
    sent = CODEC.decode(frame)
    return CODEC.encode(
        'joint_telemetry', {'position': q, 'status': set(flags), 'jaw_opening': jaw}, sent.seq
    )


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
    assert tel[0].jaw == pytest.approx(0.05, abs=1e-5)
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
        ([-1501.0] + [0.0] * 5, 'beyond the limit'),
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
        'joint_telemetry',
        {'position': [0.0] * 6, 'status': set(), 'jaw_opening': 0.0},
        (seq + 1) % 256,
    )
    wrong_type = CODEC.encode('heartbeat', {'arm_state': 0}, seq)
    implausible = CODEC.encode(
        'joint_telemetry',
        {'position': [4.0] + [0.0] * 5, 'status': set(), 'jaw_opening': 0.0},
        seq,
    )
    assert core.receive(bad_seq + wrong_type + implausible, 0.001) == []
    assert core.counters.telemetry_rejected == 2 and core.schedule.stats.stray == 1
    assert core.link is LinkState.WAITING


def test_telemetry_with_an_implausible_jaw_opening_rejected():
    core = DriverCore(CODEC, CFG)
    seq = CODEC.decode(core.poll(0.0)).seq
    implausible_jaw = CODEC.encode(
        'joint_telemetry',
        {'position': [0.0] * 6, 'status': set(), 'jaw_opening': CFG.jaw_upper + 0.01},
        seq,
    )
    assert core.receive(implausible_jaw, 0.001) == []
    assert core.counters.telemetry_rejected == 1
    assert core.link is LinkState.WAITING


def test_timing_check():
    spec_frames = 23 + 32  # command and telemetry frames, CRC-32C
    assert check_timing(CFG, CODEC, 115200) is None
    reason = check_timing(DriverConfig(cycle_period=0.004, response_timeout=0.0035), CODEC, 115200)
    assert 'response_timeout' in reason and f'{spec_frames * 10 / 115200 * 1e3:.2f} ms' in reason


def _armed_core(cfg=CFG):
    core = DriverCore(CODEC, cfg)
    _cycle(core, 0.0)
    assert core.request_arm(True, 0.01)[0]
    return core


def test_gripper_cmd_is_sent_in_the_command_frame_and_0_once_stale():
    core = _armed_core()
    assert core.set_gripper(0.5, 0.015) is None
    core.set_effort([1.0] * 6, 0.015)
    sent, _ = _cycle(core, 0.02)
    assert sent.message == 'joint_command' and CODEC.value(sent, 'jaw_rate') == pytest.approx(0.5)
    assert core.set_gripper(-1.0, 0.025) is None
    t = 0.03
    while t < 0.025 + CFG.gripper_timeout - 0.01:  # fresh: the close command each cycle
        core.set_effort([1.0] * 6, t)
        sent, _ = _cycle(
            core, t + 1e-4
        )  # just after the cycle's slot (0.01 steps do not add up exactly)
        assert CODEC.value(sent, 'jaw_rate') == pytest.approx(-1.0), t
        t = round(t + 0.01, 4)
    t = 0.24  # the cycle after 0.025 + gripper_timeout
    core.set_effort([1.0] * 6, t)
    sent, _ = _cycle(core, t)  # the gripper_cmd is older than gripper_timeout: stop
    assert sent.message == 'joint_command' and CODEC.value(sent, 'jaw_rate') == 0.0
    assert core.status(t)['jaw_rate_sent'] == 0.0 and core.status(t)[
        'jaw_opening_mm'
    ] == pytest.approx(50.0)


@pytest.mark.parametrize(
    'value, match',
    [
        (math.nan, 'not finite'),
        (math.inf, 'not finite'),
        (1.5, 'out of range'),
        (-1.01, 'out of range'),
        (1e300, 'out of range'),
    ],
)
def test_gripper_cmd_out_of_range_or_not_finite_is_refused_counted_and_not_sent(value, match):
    core = _armed_core()
    assert core.set_gripper(0.25, 0.012) is None
    reason = core.set_gripper(value, 0.013)
    assert reason and match in reason and 'expected -1 .. +1' in reason
    assert core.counters.gripper_refused == 1 and core.counters.last_refusal == reason
    core.set_effort([1.0] * 6, 0.015)
    sent, _ = _cycle(core, 0.02)
    assert CODEC.value(sent, 'jaw_rate') == pytest.approx(
        0.25
    )  # the last good one, not the refused
    assert core.status(0.02)['gripper_refused'] == 1


def test_a_refused_gripper_cmd_alone_sends_0():
    core = _armed_core()
    assert core.set_gripper(math.nan, 0.012)
    core.set_effort([1.0] * 6, 0.015)
    sent, _ = _cycle(core, 0.02)
    assert CODEC.value(sent, 'jaw_rate') == 0.0


def test_disarm_and_link_loss_send_no_jaw_rate_and_rearming_needs_a_new_gripper_cmd():
    core = _armed_core()
    core.set_gripper(1.0, 0.015)
    core.set_effort([1.0] * 6, 0.015)
    sent, _ = _cycle(core, 0.02)
    assert CODEC.value(sent, 'jaw_rate') == 1.0
    core.request_arm(False, 0.025)
    core.set_gripper(1.0, 0.026)
    assert core.jaw_rate(0.03) == 0.0
    sent, _ = _cycle(core, 0.03)
    assert sent.message == 'heartbeat' and core.jaw_rate_sent == 0.0  # the arm holds: jaw stopped
    assert core.request_arm(True, 0.035)[0]
    core.set_effort([1.0] * 6, 0.036)
    sent, _ = _cycle(core, 0.04)  # the gripper_cmd from before arming is not sent
    assert sent.message == 'joint_command' and CODEC.value(sent, 'jaw_rate') == 0.0
    t = 0.05
    while core.armed:  # no answers: link lost
        core.set_gripper(-0.5, t)
        core.set_effort([1.0] * 6, t)
        _cycle(core, t, answer=False)
        t = round(t + 0.01, 4)
    assert core.jaw_rate(t) == 0.0
    sent, _ = _cycle(core, t)
    assert sent.message == 'heartbeat'


def test_position_mode_carries_the_jaw_rate_in_setpoint_and_hold_frames():
    core = _armed_core(dataclasses.replace(CFG, command_mode='position'))
    core.set_gripper(-0.3, 0.015)
    sent, _ = _cycle(
        core, 0.02
    )  # no setpoint yet: a hold frame, the jaw still follows its command
    assert sent.message == 'joint_position_command' and CODEC.value(
        sent, 'jaw_rate'
    ) == pytest.approx(-0.3)
    assert core.set_setpoint([0.1] * 6, 0.025) is None
    sent, _ = _cycle(core, 0.03)
    assert CODEC.value(sent, 'jaw_rate') == pytest.approx(-0.3)
    sent, _ = _cycle(core, 0.3)
    assert CODEC.value(sent, 'jaw_rate') == 0.0  # stale gripper_cmd


def test_timing_check_names_a_missing_jaw_field():
    data = __import__('yaml').safe_load(default_spec_path().read_text())
    fields = data['messages']['joint_telemetry']['fields']
    data['messages']['joint_telemetry']['fields'] = [
        f for f in fields if f['name'] != 'jaw_opening'
    ]
    codec = FrameCodec(parse_frame_spec(data))
    assert (
        check_timing(CFG, codec, 115200)
        == "the frame spec's joint_telemetry has no jaw_opening field (the jaw)"
    )


def _telemetry_for(frame, q):
    return CODEC.encode(
        'joint_telemetry',
        {'position': q, 'status': set(), 'jaw_opening': 0.05},
        CODEC.decode(frame).seq,
    )


def test_telemetry_implying_more_than_twice_a_velocity_limit_is_rejected():
    """Attack 6: CRC-valid telemetry with +0.45 rad jumps every other frame was published."""
    core = DriverCore(CODEC, CFG)
    q = [0.1] * 6
    published = []
    for k in range(20):
        t = k * 0.01 + 1e-4  # just after the cycle's slot (0.01 steps do not add up exactly)
        true_q = [0.1 + 0.005 * k] + q[1:]  # joint 1 at 0.5 rad/s, half its limit
        sent = [true_q[0] + 0.45 * (k % 2)] + true_q[1:]  # every other frame jumps
        published += core.receive(_telemetry_for(core.poll(t), sent), t + 0.002)
        core.update(t + 0.009)
    assert len(published) == 10 and core.counters.telemetry_too_fast == 10
    assert all(
        abs(tel.position[0] - (0.1 + 0.005 * round(tel.t / 0.01))) < 1e-3 for tel in published
    )
    assert core.link is LinkState.CONNECTED


def test_fewer_than_80_percent_valid_answers_for_half_a_second_disarm():
    """Attack 6: with every second answer corrupt the driver stayed armed at 41-48 Hz."""
    core = _armed_core()
    events, t, k = [], 0.02, 0
    while core.armed and t < 2.0:
        core.set_effort([1.0] * 6, t)
        frame = core.poll(t + 1e-4)
        if k % 2 == 0:  # every second answer lost (or corrupt: the same to the master)
            core.receive(_telemetry_for(frame, [0.1] * 6), t + 0.002)
        events += core.update(t + 0.009)
        t, k = round(t + 0.01, 4), k + 1
    assert events == ['link degraded'] and not core.armed
    # A whole window of requests first, then below 80 % for a window on end.
    assert 1.0 <= t - 0.02 <= 1.0 + 0.05
    assert core.counters.degraded_disarms == 1 and core.link is LinkState.CONNECTED
    assert 'below 80%' in core.degraded
    assert core.request_arm(True, t)[1].startswith('refused: link degraded')
    for _ in range(60):  # every answer valid again for more than a window: arming is allowed
        frame = core.poll(t + 1e-4)
        core.receive(_telemetry_for(frame, [0.1] * 6), t + 0.002)
        core.update(t + 0.009)
        t = round(t + 0.01, 4)
    assert core.degraded == '' and core.request_arm(True, t) == (True, 'armed')


def test_an_effort_limit_beyond_the_frame_field_is_refused_by_the_timing_check():
    """Attack 3: an effort beyond the frame field's range raised in the I/O thread."""
    data = __import__('yaml').safe_load(default_spec_path().read_text())
    data['messages']['joint_command']['fields'][0]['scale'] = 0.01  # +-327.67 N m
    codec = FrameCodec(parse_frame_spec(data))
    reason = check_timing(CFG, codec, 115200)
    assert reason and "beyond the frame spec's joint_command.effort range +-327.67" in reason


def test_driver_config_limits_are_raptor_yaml():
    from raptor_description.config import load_config

    arm = load_config().joints
    assert DriverConfig().effort_limit == tuple(arm.effort)
    assert DriverConfig().velocity_limit == tuple(arm.velocity)
    assert DriverConfig().setpoint_upper == tuple(arm.position_upper)


def test_the_timing_check_refuses_what_rs485_driver_refuses():
    """DriverConfig owns the driver's timeouts: the node's parameters are its fields, one range."""
    from raptor_description.settings import settings_of
    from raptor_driver.rs485_driver_node import SPECS

    specs = {s.name: s for s in SPECS}
    for name, setting in settings_of(DriverConfig).items():
        spec = specs[name]
        assert (spec.default, spec.min, spec.max, spec.choices, spec.read_only) == (
            getattr(DriverConfig(), name),
            setting.min,
            setting.max,
            setting.choices,
            True,
        )
    for name, value in (('link_timeout', 0.6), ('command_timeout', 0.0), ('gripper_timeout', 1.0)):
        assert specs[name].validate(value)
        reason = check_timing(dataclasses.replace(CFG, **{name: value}), CODEC, 115200)
        assert reason and reason.startswith(f'{name}: {value}'), reason
