"""Arm emulator core: encoder counts, moves on commands, holds when they stop; the jaw."""

import numpy as np
import pytest

from raptor_driver.codec import FrameCodec
from raptor_driver.emulator_core import ArmEmulatorCore
from raptor_driver.frame_spec import load_frame_spec
from raptor_dynamics.actuated_plant import build_plant, PlantConfig
from raptor_dynamics.model import RaptorModel
from raptor_dynamics.plant import FixedStepPlant

CODEC = FrameCodec(load_frame_spec())
MODEL = RaptorModel.default()


def _core():
    plant = FixedStepPlant(MODEL)
    plant.reset(MODEL.q_init)
    return ArmEmulatorCore(CODEC, plant, hold_timeout=0.05)


def _telemetry(replies):
    assert len(replies) == 1
    f = CODEC.decode(replies[0].data)
    assert f.message == 'joint_telemetry'
    assert CODEC.value(f, 'position') == pytest.approx(replies[0].position, abs=0)
    assert CODEC.value(f, 'jaw_opening') == pytest.approx(replies[0].jaw, abs=0)
    return f


def test_heartbeat_answered_holding_in_place():
    core = _core()
    f = _telemetry(core.receive(CODEC.encode('heartbeat', {'arm_state': 'disarmed'}, 5), 0.0))
    assert f.seq == 5 and CODEC.value(f, 'status') == {'holding', 'brakes_on'}
    q0 = CODEC.value(f, 'position')
    f = _telemetry(core.receive(CODEC.encode('heartbeat', {'arm_state': 'disarmed'}, 6), 1.0))
    assert CODEC.value(f, 'position') == q0  # brakes hold against gravity


def test_command_moves_then_hold_after_timeout():
    core = _core()
    g = MODEL.gravity(MODEL.q_init)
    effort = np.clip(g + np.array([100.0, 0, 0, 0, 0, 0]), -MODEL.effort_limit, MODEL.effort_limit)
    cmd = CODEC.encode('joint_command', {'effort': effort, 'jaw_rate': 0.0}, 1)
    replies = core.receive(cmd, 0.0)
    assert replies[0].effort == pytest.approx(tuple(effort), abs=0.05)
    assert 'brakes_on' not in CODEC.value(_telemetry(replies), 'status')
    f = _telemetry(
        core.receive(CODEC.encode('joint_command', {'effort': effort, 'jaw_rate': 0.0}, 2), 0.04)
    )
    q1 = np.array(CODEC.value(f, 'position'))
    assert q1[0] > MODEL.q_init[0] + 1e-4  # joint 1 pushed by +100 N m
    core.update(0.2)  # commands stopped: hold
    assert core.holding and core.counters.holds == 1
    f = _telemetry(core.receive(CODEC.encode('heartbeat', {'arm_state': 'armed'}, 3), 0.5))
    q2 = np.array(CODEC.value(f, 'position'))
    assert CODEC.value(f, 'status') == {'holding', 'brakes_on', 'armed'}
    core.update(1.5)
    f = _telemetry(core.receive(CODEC.encode('heartbeat', {'arm_state': 'armed'}, 4), 1.5))
    assert np.array(CODEC.value(f, 'position')) == pytest.approx(q2, abs=0)


def test_frames_for_others_ignored():
    core = _core()
    other = CODEC.encode('heartbeat', {'arm_state': 0}, 1, address=0x07)
    telemetry = CODEC.encode(
        'joint_telemetry', {'position': [0.0] * 6, 'status': set(), 'jaw_opening': 0.0}, 1
    )
    assert core.receive(other + telemetry, 0.0) == []
    assert core.counters.ignored == 2


def _drive_jaw(core, jaw_rate, t0, t1, raw=False):
    """Send joint_commands every 10 ms on [t0, t1) with gravity-holding efforts and `jaw_rate`.

    Return the openings sent.
    """
    effort = MODEL.gravity(core.plant.q)
    openings = []
    for i, t in enumerate(np.arange(t0, t1, 0.01)):
        if raw:  # a raw jaw_rate integer, e.g. beyond +-1 (the field reaches +-1.27)
            eff = tuple(int(round(e / 0.1)) for e in effort)
            cmd = CODEC.encode_raw('joint_command', {'effort': eff, 'jaw_rate': jaw_rate}, i % 256)
        else:
            cmd = CODEC.encode('joint_command', {'effort': effort, 'jaw_rate': jaw_rate}, i % 256)
        openings.append(CODEC.value(_telemetry(core.receive(cmd, float(t))), 'jaw_opening'))
    return np.array(openings)


def test_jaw_opens_and_closes_at_its_speed_and_stops_at_its_limits():
    core = _core()
    jaw = MODEL.cfg.jaw
    assert core.jaw.opening == jaw.initial_opening == 0.0
    opened = _drive_jaw(core, 1.0, 0.0, 3.0)
    assert np.all(np.diff(opened) >= 0) and opened[-1] == pytest.approx(
        jaw.position_upper, abs=1e-5
    )
    mid = opened[100] - opened[50]  # 0.5 s at full speed, past the valve's time constant
    assert mid == pytest.approx(0.5 * jaw.velocity, rel=0.02)
    assert np.sum(opened >= jaw.position_upper - 1e-5) > 50  # it stayed at the upper limit
    closed = _drive_jaw(core, -1.0, 3.0, 6.0)
    assert np.all(np.diff(closed) <= 0) and closed[-1] == pytest.approx(
        jaw.position_lower, abs=1e-5
    )
    assert core.jaw.speed == 0.0


def test_jaw_rate_beyond_one_is_clipped_and_hold_stops_the_jaw():
    core = _core()
    openings = _drive_jaw(core, 127, 0.0, 1.0, raw=True)  # 1.27 on the wire
    assert core.counters.commands == 100
    assert openings[-1] - openings[-51] == pytest.approx(
        0.5 * MODEL.cfg.jaw.velocity, rel=0.02
    )  # not 1.27 x
    core.update(1.5)  # commands stopped: hold, the jaw's command is 0
    assert core.holding
    coast = core.jaw.opening - openings[-1]
    assert (
        0.0 <= coast < 1.5 * MODEL.cfg.jaw.velocity * MODEL.cfg.jaw.time_constant
    )  # its lag, no more
    f = _telemetry(core.receive(CODEC.encode('heartbeat', {'arm_state': 'armed'}, 1), 3.0))
    assert (
        CODEC.value(f, 'jaw_opening') == pytest.approx(core.jaw.opening, abs=1e-5)
        and core.jaw.speed == 0.0
    )


def test_out_of_range_commands_are_refused_with_the_fault_flag_and_the_last_good_one_stays():
    """Attack 6: a CRC-valid frame with 1.7-24x a joint's torque limit was applied unclamped."""
    core = _core()
    good = np.clip(MODEL.gravity(MODEL.q_init), -MODEL.effort_limit, MODEL.effort_limit)
    core.receive(CODEC.encode('joint_command', {'effort': good, 'jaw_rate': 0.0}, 1), 0.0)
    for seq, effort in enumerate(
        (
            [0.0, 2200.0 * 1.4, 0, 0, 0, 0],  # the shoulder at 1.4x
            [0, 0, 0, 0, 135.0 * 24, 0],  # the wrist at 24x (3240 N m)
            [0, 0, 0, 0, 0, -135.2],  # just beyond the wrist's limit, past the frame's step
        ),
        start=2,
    ):
        replies = core.receive(
            CODEC.encode('joint_command', {'effort': effort, 'jaw_rate': 0.0}, seq), 0.01
        )
        f = _telemetry(replies)
        assert replies[0].effort is None and 'fault' in CODEC.value(f, 'status')
        assert 'beyond the limit' in core.last_refusal
    assert core.counters.refused == 3 and core.counters.commands == 1
    assert np.allclose(core._tau, good, atol=0.05)  # the last valid command is in force
    # A command at exactly the limits passes (it went through the frame's 0.1 N m rounding).
    at_limit = CODEC.encode(
        'joint_command', {'effort': tuple(MODEL.effort_limit), 'jaw_rate': 0.0}, 9
    )
    assert core.receive(at_limit, 0.02)[0].effort is not None


def test_hydraulic_arm_effort_frames_torque_servo_hold_locks_position_frames_servo():
    """On the hydraulic arm each kind of frame drives its servo, and a hold closes the valves.

    The emulated arm matches a batch HydraulicArm given the same decoded commands: effort frames
    are the torque servo's demand (`advance`), position frames the position servo's setpoint
    (`advance_position`), a hold is `advance_locked`: the trapped oil keeps carrying the load.
    """
    cfg = MODEL.cfg
    arm, batch = (build_plant(PlantConfig('hydraulic'), cfg) for _ in range(2))
    core = ArmEmulatorCore(CODEC, arm, hold_timeout=0.05)
    t, seq = 0.0, 0
    tau = MODEL.gravity(MODEL.q_init) + np.array([150.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    held = None
    for _ in range(30):  # effort frames every 10 ms, each held until the next
        r = core.receive(CODEC.encode('joint_command', {'effort': tau, 'jaw_rate': 0.0}, seq), t)
        if held is not None:
            batch.advance(held, 0.01)
        held, t, seq = r[0].effort, t + 0.01, seq + 1
    core.update(t - 0.01 + 0.05 + 0.5)  # the commands stop: 50 ms later the valves close
    batch.advance(held, 0.05)
    batch.advance_locked(0.5)
    assert core.holding and arm.q[0] > MODEL.q_init[0] + 1e-3
    np.testing.assert_array_equal(arm.q, batch.q)
    np.testing.assert_array_equal(arm.pressures, batch.pressures)
    assert np.abs(arm.actuator_torque[1] - MODEL.gravity(arm.q)[1]) < 0.05 * 1110  # held
    t = t - 0.01 + 0.55
    target = arm.q + np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    q_set = None
    for _ in range(50):  # position frames every 10 ms
        frame = {'position': target, 'velocity': [0.0] * 6, 'jaw_rate': 0.0}
        r = core.receive(CODEC.encode('joint_position_command', frame, seq), t)
        assert r[0].setpoint is not None and not core.holding
        if q_set is not None:
            batch.advance_position(q_set, 0.01, np.zeros(6))
        q_set, t, seq = np.array(r[0].setpoint), t + 0.01, seq + 1
    core.update(t - 0.01)
    np.testing.assert_array_equal(arm.q, batch.q)
    assert abs(arm.q[1] - target[1]) < 0.01  # the shoulder went to its setpoint
