import numpy as np
import pytest

from raptor_control.controller_core import ControllerCore, GAP_PERIODS, RESYNC_STATES
from raptor_control.discrete_smc import DiscreteSMC
from raptor_control.observers import FilteredDifference
from raptor_control.setpoint import Point, SetpointTracker
from raptor_dynamics.model import RaptorModel

DT = 0.01
NAMES = tuple(f'raptor_joint{i}' for i in range(1, 7))


@pytest.fixture
def model() -> RaptorModel:
    return RaptorModel.default()


def make_core(model: RaptorModel, revise: float = 2.0) -> ControllerCore:
    setpoints = SetpointTracker(
        NAMES, model.lower, model.upper, model.velocity_limit, 100.0, timeout=0.5
    )
    return ControllerCore(
        DiscreteSMC(model, DT), FilteredDifference(0.5, 0.2), setpoints, DT, revise
    )


def setpoint(core: ControllerCore, q, qd, qdd, now: float) -> None:
    assert (
        core.setpoints.accept(NAMES, [Point(list(q), list(qd), list(qdd), DT)], 0.0, now) is None
    )


def test_duplicate_and_out_of_order_stamps_get_no_command(model):
    core = make_core(model)
    q = model.q_init
    assert core.on_state(10_000_000, q, np.zeros(6), 0.0) is not None
    core.answered(10_000_000)
    assert core.on_state(10_000_000, q, np.zeros(6), 0.0) is None
    assert core.on_state(20_000_000, q, np.zeros(6), 0.0) is not None
    assert core.on_state(15_000_000, q, np.zeros(6), 0.0) is None
    assert core.counts == {'duplicate_states': 1, 'out_of_order_states': 1, 'stamp_resyncs': 0}


@pytest.mark.parametrize('odd', ['one stamp from the future', 'the clock steps back'])
def test_one_future_stamp_or_a_clock_step_back_costs_a_few_commands_not_the_arm(model, odd):
    """Attack 7: one joint_states stamped in 2038 stopped the controller for good."""
    core = make_core(model)
    q = model.q_init
    ns = 1_000_000_000_000  # [ns] t = 1000 s
    for k in range(5):
        assert core.on_state(ns + k * 10_000_000, q, np.zeros(6), 0.0) is not None
    if odd == 'one stamp from the future':
        assert core.on_state(2_147_000_000 * 10**9, q, np.zeros(6), 0.0) is not None
        back = ns + 5 * 10_000_000  # the arm's clock goes on as before
    else:
        back = ns - 3600 * 10**9  # the wall clock stepped back an hour
    answered = [core.on_state(back + k * 10_000_000, q, None, 0.0) for k in range(10)]
    assert [a is not None for a in answered] == [False] * (RESYNC_STATES - 1) + [True] * (
        11 - RESYNC_STATES
    )
    assert core.counts['out_of_order_states'] == RESYNC_STATES
    assert core.counts['stamp_resyncs'] == 1 and core.behind == 0
    assert core.resync[1] == back + (RESYNC_STATES - 1) * 10_000_000
    assert all(np.all(np.isfinite(a)) for a in answered[RESYNC_STATES - 1 :])


def test_a_stamp_not_yet_answered_is_computed_again(model):
    core = make_core(model)
    first = core.on_state(10_000_000, model.q_init, np.zeros(6), 0.0)
    again = core.on_state(10_000_000, model.q_init, np.zeros(6), 0.0)
    assert again is not None and np.allclose(first, again)


def test_observer_estimates_and_reseeds_after_a_gap(model):
    core = make_core(model)
    q0 = model.q_init
    core.on_state(0, q0, None, 0.0)
    q1 = q0 + 0.001
    core.on_state(int(DT * 1e9), q1, None, 0.0)
    assert np.all(core.observer.v > 0.0)
    core.on_state(int((1 + GAP_PERIODS + 1) * DT * 1e9), q1 + 0.001, None, 0.0)
    assert np.allclose(core.observer.v, 0.0)


def test_a_new_acceleration_revises_the_last_command_from_the_law_state_before_it(model):
    core, fresh = make_core(model), make_core(model)
    q = model.q_init
    setpoint(core, q, np.zeros(6), np.zeros(6), 0.0)
    setpoint(fresh, q, np.zeros(6), np.zeros(6), 0.0)
    for k in range(3):  # an integral builds up on both
        state = (k * 10_000_000, q + 0.002 * k, np.zeros(6), 0.0)
        core.on_state(*state)
        fresh.on_state(*state)
    qdd = np.array([5.0, 0, 0, 0, 0, 0])
    setpoint(core, q, np.zeros(6), qdd, 0.01)
    revised = core.on_setpoint(0.01)
    # The same as a controller that had that setpoint before its last sample:
    fresh.law.integral = fresh.law._before_last[0]
    expected = fresh.law.update(q + 0.004, np.zeros(6), q, np.zeros(6), qdd, period=DT)
    assert revised is not None
    np.testing.assert_allclose(revised, expected)
    np.testing.assert_allclose(core.law.integral, fresh.law.integral)


def test_small_changes_and_revise_zero_wait_for_the_next_sample(model):
    q = model.q_init
    for revise, qdd0 in ((2.0, 1.9), (0.0, 50.0)):
        core = make_core(model, revise)
        setpoint(core, q, np.zeros(6), np.zeros(6), 0.0)
        core.on_state(0, q, np.zeros(6), 0.0)
        setpoint(core, q, np.zeros(6), np.full(6, qdd0), 0.001)
        assert core.on_setpoint(0.001) is None


def test_no_revision_before_the_first_state(model):
    core = make_core(model)
    setpoint(core, model.q_init, np.zeros(6), np.full(6, 10.0), 0.0)
    assert core.on_setpoint(0.0) is None


def test_a_gap_in_the_states_rejoins_the_setpoint_from_the_measured_position(model):
    """Issue 29, 4b: the controller was stopped 2 s; the setpoint went on, the braked arm not.

    The first command after the gap is for the arm's own position, not the setpoint 0.1 rad on.
    """
    core = make_core(model)
    q = model.q_init
    setpoint(core, q, np.zeros(6), np.zeros(6), 0.0)
    for k in range(3):
        core.on_state(k * 10_000_000, q, np.zeros(6), k * DT)
    ahead = q + 0.1
    setpoint(core, ahead, np.zeros(6), np.zeros(6), 2.0)
    core.on_state(2_000_000_000, q, np.zeros(6), 2.0)  # 2 s gap
    assert core.setpoints.rejoining and core.setpoints.rejoins == 1
    assert np.allclose(core.law.last.e, 0.0)  # desired = the measured position
    core.on_state(2_010_000_000, q, np.zeros(6), 2.01)
    assert np.allclose(np.abs(core.law.last.e), core.setpoints.rejoin_speed * DT)  # one period
