"""Hydraulic actuators.

Dead band, spool lag, flow (speed) limit, relief (torque) limit, position servo.
"""

import dataclasses
import math

import numpy as np
import pytest

from raptor_description.config import load_config
from raptor_dynamics.hydraulics import (
    apply_dead_band,
    HydraulicPlant,
    hydraulics_from_mapping,
    load_hydraulics,
    ValveActuator,
)
from raptor_dynamics.model import RaptorModel
from raptor_dynamics.plant import FixedStepPlant

CFG = load_config()


@pytest.fixture(scope='module')
def weightless():
    """Return the arm without gravity.

    a single joint's step is then that joint's actuator alone.
    """
    return RaptorModel.from_config(dataclasses.replace(CFG, gravity=(0.0, 0.0, 0.0)))


@pytest.fixture(scope='module')
def params():
    return load_hydraulics(CFG)


def joint1_command(value: float) -> np.ndarray:
    u = np.zeros(6)
    u[0] = value
    return u


def test_packaged_defaults_take_relief_and_speed_from_the_arm(params):
    assert params.relief_torque.tolist() == list(CFG.joints.effort)
    assert params.max_speed.tolist() == list(CFG.joints.velocity)
    assert params.relief_torque[4] == 135.0  # the public wrist torque
    assert 0.0 < params.dead_band.min() and params.dead_band.max() < 0.1
    assert params.damping.tolist() == pytest.approx(
        (params.relief_torque / params.max_speed).tolist()
    )


@pytest.mark.parametrize(
    'raw, message',
    [
        ({'dead_band': 0.6}, 'dead_band'),
        ({'max_speed': [1.0] * 5}, 'max_speed'),
        ({'relief_torque': -1.0}, 'relief_torque'),
        ({'spool_time_constant': 0.0}, 'spool_time_constant'),
        ({'servo_gain': float('nan')}, 'servo_gain'),
        ({'relief': 1.0}, 'unknown keys'),
        ({'spool_time_constant': [0.01]}, 'hydraulics'),
        ({'dead_band': 'small'}, 'could not convert'),
    ],
)
def test_bad_parameters_are_refused_with_their_name(raw, message):
    with pytest.raises(ValueError, match=message):
        hydraulics_from_mapping(raw, CFG)


def test_dead_band_zeroes_small_commands_and_keeps_full_opening():
    d = np.full(6, 0.05)
    u = np.array([0.04, -0.05, 0.0, 0.525, -1.0, 1.0])
    assert apply_dead_band(u, d).tolist() == pytest.approx([0.0, 0.0, 0.0, 0.5, -1.0, 1.0])


def test_spool_follows_a_step_with_its_time_constant(params):
    valves = ValveActuator(params, 1e-3)
    steps = int(round(params.spool_time_constant / 1e-3))
    for _ in range(steps):
        valves.update(np.ones(6), np.zeros(6))
    assert valves.spool == pytest.approx(np.full(6, 1.0 - math.exp(-1.0)), rel=1e-9)


def test_a_step_inside_the_dead_band_does_not_move_the_joint(weightless, params):
    plant = HydraulicPlant(weightless, params, end_stops=False)
    plant.reset(weightless.q_init)
    d = params.dead_band[0]
    relief = params.relief_torque[0]
    plant.advance(joint1_command(0.9 * d * relief), 1.0)  # 90 % of the dead band, as torque
    assert plant.q.tolist() == weightless.q_init.tolist()
    plant.advance(joint1_command(2.0 * d * relief), 1.0)  # twice the dead band: it moves
    assert plant.q[0] - weightless.q_init[0] > 0.01


def test_flow_limit_bounds_the_joint_speed_whatever_the_torque_command(weightless, params):
    v_max, relief = params.max_speed[0], params.relief_torque[0]
    b = CFG.joints.viscous_friction[0]
    peaks = []
    for tau in (relief, 5.0 * relief):  # full opening, and far beyond it (the valve saturates)
        plant = HydraulicPlant(weightless, params, end_stops=False)
        plant.reset(weightless.q_init)
        speeds = []
        for _ in range(200):
            plant.advance(joint1_command(tau), 0.01)
            speeds.append(plant.qd[0])
        peaks.append(max(speeds))
        assert max(speeds) <= v_max
        # Steady speed at full opening against the friction b: relief (1 - v / v_max) = b v.
        assert speeds[-1] == pytest.approx(v_max * relief / (relief + b * v_max), rel=1e-3)
    assert peaks[0] == pytest.approx(peaks[1], rel=1e-9)


def test_relief_pressure_bounds_the_torque_when_the_load_overpowers_the_valve(weightless, params):
    relief = params.relief_torque[0]
    load = joint1_command(-2.0 * relief)
    plant = HydraulicPlant(weightless, params, end_stops=False, disturbance=lambda t: load)
    plant.reset(weightless.q_init)
    actuator = []
    for _ in range(50):
        plant.advance(joint1_command(relief), 0.01)  # valve fully open against the load
        actuator.append(plant.applied_effort[0] - load[0])
    assert max(actuator) == pytest.approx(relief, rel=1e-12)
    assert actuator[-1] == pytest.approx(relief, rel=1e-12)
    assert plant.qd[0] < -0.1  # driven backwards although the valve pushes forwards
    assert plant.valves.relief_hits > 0


def test_actuator_damping_is_the_same_as_friction_in_the_model():
    extra = np.array([10.0, 20.0, 30.0, 40.0, 50.0, 60.0])
    stiffer = dataclasses.replace(
        CFG,
        joints=dataclasses.replace(
            CFG.joints, viscous_friction=tuple(np.array(CFG.joints.viscous_friction) + extra)
        ),
    )
    a = FixedStepPlant(RaptorModel.from_config(CFG))
    b = FixedStepPlant(RaptorModel.from_config(stiffer))
    a.set_actuator_damping(extra)
    for plant in (a, b):
        plant.reset(CFG.initial_configuration, qd=np.full(6, 0.3))
        plant.advance(np.full(6, 5.0), 0.5)
    assert a.q == pytest.approx(b.q, abs=1e-12)
    assert a.qd == pytest.approx(b.qd, abs=1e-12)


def test_position_servo_settles_within_its_gravity_and_dead_band_offset(params):
    model = RaptorModel.default()
    plant = HydraulicPlant(model, params)
    plant.reset(model.q_init)
    target = model.q_init + 0.1
    plant.advance_position(target, 3.0)
    assert np.abs(plant.qd).max() < 1e-3
    # At rest the valve holds gravity: relief (s) = G, s = kp e - d (1 - s):
    # |e| <= (G / relief + d) / kp.
    bound = (
        np.abs(model.gravity(plant.q)) / params.relief_torque + params.dead_band
    ) / params.servo_gain
    assert np.all(np.abs(plant.q - target) <= 1.05 * bound + 1e-6)
    assert (
        np.abs(plant.q - target).max() > 1e-4
    )  # a proportional servo under gravity keeps an offset


def test_position_servo_holds_the_arm_still_at_its_position(params):
    model = RaptorModel.default()
    plant = HydraulicPlant(model, params)
    plant.reset(model.q_init)
    plant.advance_position(model.q_init, 2.0)
    first = plant.q
    plant.advance_position(model.q_init, 2.0)
    assert np.abs(plant.q - first).max() < 1e-5  # settled: no creep, no limit cycle
