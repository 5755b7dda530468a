"""The actuator identification program (actuator_experiments.py) on the hydraulic arm, batch.

Every command is within [-1, 1], the tested joint stays in its window, the others barely move,
the segments come in the documented order, an abort centres the valves for good, and the plan is
refused when a pose or a window breaks the joint limits or the keep-out.
"""

import dataclasses

import numpy as np
import pytest

from raptor_control.actuator_experiments import (
    ExperimentConfig,
    ExperimentProgram,
    move_clear,
    OVERRUN,
    OVERSHOOT,
    run_batch,
)
from raptor_dynamics.hydraulic_arm import HydraulicArm
from raptor_dynamics.hydraulic_params import load_hydraulic_arm
from raptor_dynamics.model import RaptorModel

MODEL = RaptorModel.default()
PRIOR = load_hydraulic_arm(MODEL.cfg)
POSE = (0.0, 0.5, -0.9, 0.5, 0.0, 0.0)
SHORT = ExperimentConfig(
    poses=(POSE,), joints=(4,), flow_commands=(0.05, 0.2, 1.0), step_time=0.5, creep_time=1.5,
    chirp_time=1.0, sweep_range=0.05, validation_time=0.6,
)  # fmt: skip


def program(config=SHORT):
    return ExperimentProgram(config, PRIOR, MODEL.lower, MODEL.upper, MODEL.viscous_friction)


def test_the_program_stays_in_its_windows_and_runs_every_experiment():
    prog = program()
    arm = HydraulicArm(MODEL, PRIOR)
    arm.reset(MODEL.q_init)
    run = run_batch(arm, prog, max_time=120.0)
    assert prog.finished and not prog.aborted
    kinds = [seg.kind for seg, _ in run.segments]
    assert kinds[:2] == ['move', 'creep']
    for kind in ('flow', 'chirp', 'sweep', 'validation'):
        assert kind in kinds
    assert sum(k == 'flow' for k in kinds) == 6  # three magnitudes, both ways
    assert np.all(np.abs(run.u) <= 1.0)
    lo, hi = prog.window(0, 4)
    tested = np.array([i for seg, k0, k1 in run.ranges() if seg.joint == 4 for i in range(k0, k1)])
    assert np.all(run.q[tested, 4] >= lo - OVERSHOOT) and np.all(
        run.q[tested, 4] <= hi + OVERSHOOT
    )
    others = np.delete(run.q[tested], 4, axis=1)
    assert np.max(np.abs(others - np.delete(np.array(POSE), 4))) < 0.02
    flow = [seg.command for seg, _ in run.segments if seg.kind == 'flow']
    assert sorted(flow) == [-1.0, -0.2, -0.05, 0.05, 0.2, 1.0]


def test_an_abort_centres_the_valves_for_good():
    prog = program()
    q = np.array(MODEL.q_init)
    prog.command(0.0, q)
    assert np.any(prog.command(1.0, q).u != 0.0)  # the move to the pose
    prog.abort('deadman')
    for t in (1.01, 2.0, 100.0):
        cmd = prog.command(t, q)
        assert cmd.finished and np.all(cmd.u == 0.0)
    assert prog.aborted == 'deadman'


def test_the_plan_is_held_to_the_limits_and_the_keep_out():
    with pytest.raises(ValueError, match='pose 0: outside the joint limits'):
        program(ExperimentConfig(poses=((0.0, 1.9, 0.0, 0.0, 0.0, 0.0),))).check_plan(None, 0.05)
    # a keep-out volume 0.85 - q2 away: the shoulder's window at 0.5 +- 0.3 comes within 0.05 m
    clearance = lambda q: 0.85 - q[1]  # noqa: E731
    with pytest.raises(ValueError, match='joint 2: its window'):
        program(ExperimentConfig(poses=(POSE,), joints=(1,))).check_plan(clearance, 0.05)
    program(ExperimentConfig(poses=(POSE,), joints=(3,))).check_plan(lambda q: 1.0, 0.05)
    with pytest.raises(ValueError, match='flow_commands'):
        program(ExperimentConfig(poses=(POSE,), flow_commands=(0.5,)))


def test_the_moves_to_the_poses_and_from_the_arm_are_checked_along_their_way():
    """A keep-out volume halfway between two clear poses: both moves through it are refused."""
    near_middle = lambda q: abs(q[1] - 0.25)  # noqa: E731 - 0 m at q2 = 0.25 rad
    a, b = (0.0, 0.5, -0.9, 0.5, 0.0, 0.0), (0.0, 0.0, -0.9, 0.5, 0.0, 0.0)
    with pytest.raises(ValueError, match='pose 1: the move to it passes within 0.05 m'):
        program(ExperimentConfig(poses=(a, b), joints=(3,))).check_plan(near_middle, 0.05)
    prog = program(ExperimentConfig(poses=(a,), joints=(3,)))
    prog.check_plan(near_middle, 0.05)
    assert prog.start_problem(np.array(a), near_middle, 0.05) is None
    problem = prog.start_problem(np.array(b), near_middle, 0.05)
    assert problem == 'the move from the arm to pose 0 passes within 0.05 m of a keep-out volume'
    assert move_clear(np.array(a), np.array(a), near_middle, 0.05)
    assert not move_clear(np.array(b), np.array(a), near_middle, 0.05)


def test_the_default_program_clears_the_packaged_keep_out():
    """actuator_player's default poses and windows pass its own start check (sim.sh's defaults)."""
    from raptor_control.actuator_player_node import _DEFAULT
    from raptor_ik.keep_out import KeepOut, load_keep_out

    keep_out = KeepOut(MODEL, load_keep_out(None))
    assert keep_out.pairs
    program(_DEFAULT).check_plan(lambda q: float(keep_out.distances(q).min()), 0.05)


def test_no_valve_opens_beyond_what_the_velocity_limits_allow():
    """Gravity drives the shoulder down faster than its no-load speed: the flow map stops short."""
    config = dataclasses.replace(SHORT, joints=(1,), flow_commands=(0.05, 0.2, 0.6, 1.0))
    prog = ExperimentProgram(
        config, PRIOR, MODEL.lower, MODEL.upper, MODEL.viscous_friction, MODEL.velocity_limit
    )
    arm = HydraulicArm(MODEL, PRIOR)
    arm.reset(MODEL.q_init)
    run = run_batch(arm, prog, max_time=120.0)
    assert prog.finished
    full = OVERRUN * MODEL.velocity_limit[1] / PRIOR.values['max_speed'][1]
    flow = sorted({abs(seg.command) for seg, _ in run.segments if seg.kind == 'flow'})
    assert flow == [0.05, 0.2, pytest.approx(full)]
    assert np.all(np.abs(run.u[:, 1]) <= full + 1e-12)
    assert np.max(np.abs(run.qd[:, 1])) <= 1.05 * MODEL.velocity_limit[1]
