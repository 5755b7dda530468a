"""Arm emulator core: answers with encoder counts, moves on commands, holds when they stop."""

import numpy as np
import pytest

from raptor_driver.codec import FrameCodec
from raptor_driver.emulator_core import ArmEmulatorCore
from raptor_driver.frame_spec import load_frame_spec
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
    cmd = CODEC.encode('joint_command', {'effort': effort}, 1)
    replies = core.receive(cmd, 0.0)
    assert replies[0].effort == pytest.approx(tuple(effort), abs=0.05)
    assert 'brakes_on' not in CODEC.value(_telemetry(replies), 'status')
    f = _telemetry(core.receive(CODEC.encode('joint_command', {'effort': effort}, 2), 0.04))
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
    telemetry = CODEC.encode('joint_telemetry', {'position': [0.0] * 6, 'status': set()}, 1)
    assert core.receive(other + telemetry, 0.0) == []
    assert core.counters.ignored == 2
