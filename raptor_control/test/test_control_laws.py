"""ThesisSMC and DiscreteSMC on the thesis' qinit -> qfinal move.

K = 0.8, 0.1 sin t disturbance.
"""

import numpy as np
import pytest

from raptor_control.discrete_smc import design_gains, DiscreteGains, DiscreteSMC, sampled_inertia
from raptor_control.experiments.scenarios import hold, metrics, run_continuous, run_sampled
from raptor_control.experiments.trajectory import MinimumJerkMove, Q_FINAL
from raptor_control.law_factory import make_law
from raptor_control.thesis_smc import ThesisGains, ThesisSMC
from raptor_description.config import load_config
from raptor_dynamics.disturbance import thesis_disturbance
from raptor_dynamics.identification import perturbed_overlay
from raptor_dynamics.model import RaptorModel, scaled_mass_config
from raptor_dynamics.plant import FixedStepPlant

K = 0.8
MOVE = 10.0
T_END = 12.0
TRUTH = RaptorModel.default()
DESIRED = MinimumJerkMove(TRUTH.q_init, Q_FINAL, MOVE)


def plant() -> FixedStepPlant:
    p = FixedStepPlant(TRUTH, 1e-3, actuator_gain=K, disturbance=thesis_disturbance)
    p.reset(TRUTH.q_init)
    return p


def discrete_run(rate: float, mass_factor: float):
    model = RaptorModel.from_config(scaled_mass_config(load_config(), mass_factor))
    return run_sampled(
        make_law('discrete', model, 1.0 / rate), plant(), DESIRED, T_END, 1.0 / rate
    )


@pytest.fixture(scope='module')
def thesis_continuous():
    run = run_continuous(
        ThesisSMC(RaptorModel.default()),
        TRUTH,
        DESIRED,
        T_END,
        actuator_gain=K,
        disturbance=thesis_disturbance,
    )
    return metrics(run)


@pytest.fixture(scope='module')
def thesis_sampled_1khz():
    return run_sampled(ThesisSMC(RaptorModel.default()), plant(), DESIRED, 0.2, 1e-3)


def test_thesis_law_tracks_in_continuous_time(thesis_continuous):
    rms = np.array(thesis_continuous['rms_error_rad'])
    print('ThesisSMC continuous RMS [rad]:', rms)
    assert np.all(rms < 2e-3)
    assert thesis_continuous['duration_s'] == pytest.approx(T_END)


def test_thesis_law_sampled_at_1khz_diverges(thesis_sampled_1khz):
    run = thesis_sampled_1khz
    err = np.max(np.abs(run.q - run.q_des), axis=1)
    torque = np.max(np.abs(run.tau_cmd), axis=1)
    early = run.t <= 0.05
    print(
        f'ThesisSMC at 1 kHz: error {err[early].max():.3g} rad, torque {torque[early].max():.3g} '
        f'N m within 50 ms, stopped at t = {run.t[-1]:.3f} s'
    )
    assert err[0] < 1e-9 and err[early].max() > 0.1
    assert torque[early].max() > 1e4
    assert (
        err[-1] > 1.0
    )  # not a transient: still radians off at 0.2 s, pinned against the end stops


@pytest.mark.parametrize('mass_factor', [0.8, 1.2])
def test_discrete_law_500hz_robust_and_smooth(mass_factor, thesis_continuous, thesis_sampled_1khz):
    m = metrics(discrete_run(500.0, mass_factor))
    rms, tv = np.array(m['rms_error_rad']), np.array(m['torque_tv_per_s_Nm_s'])
    print(f'DiscreteSMC 500 Hz, mass x{mass_factor}: RMS {rms}, TV {tv} N m/s')
    assert np.all(rms < 2e-3)
    # No chattering: never rougher than the thesis law in continuous time, whose torque is
    # as smooth as the move itself (see README: a 100x lower TV than that is not physical).
    assert np.all(tv <= 1.05 * np.array(thesis_continuous['torque_tv_per_s_Nm_s']) + 0.05)
    # ... and orders of magnitude below the thesis law run at a real loop rate.
    tv_sampled = metrics(thesis_sampled_1khz)['torque_tv_per_s_Nm_s']
    assert np.all(100.0 * tv < np.array(tv_sampled))
    assert sum(m['saturated_samples']) == 0


@pytest.mark.parametrize('mass_factor', [0.8, 1.2])
def test_discrete_law_200hz_stable(mass_factor):
    run = discrete_run(200.0, mass_factor)
    m = metrics(run)
    print(
        f'DiscreteSMC 200 Hz, mass x{mass_factor}: RMS '
        f'{m["rms_error_rad"]}, max {m["max_error_rad"]}'
    )
    assert run.t[-1] == pytest.approx(T_END - 1 / 200.0)
    assert max(m['max_error_rad']) < 1e-2
    assert np.max(np.abs(run.q[-1] - run.q_des[-1])) < 1e-4  # settled after the move


def test_discrete_law_saturates_and_reports():
    limit = np.array([50.0, 200.0, 50.0, 10.0, 5.0, 5.0])
    law = DiscreteSMC(RaptorModel.default(), 0.002, effort_limit=limit)
    q = TRUTH.q_init
    tau = law.update(q, np.zeros(6), q, np.zeros(6), np.zeros(6))
    assert np.all(np.abs(tau) <= limit)
    assert law.last.saturated.tolist() == [False, True, True, True, False, False]
    assert law.last.tau_unsat[1] == pytest.approx(TRUTH.gravity(q)[1], rel=1e-9)
    before = law.integral.copy()
    law.update(q - 0.01, np.zeros(6), q, np.zeros(6), np.zeros(6))
    assert law.integral[1] == before[1] and law.integral[0] != before[0]  # anti-windup


def test_discrete_law_holds_pose_and_integral_removes_the_k_error():
    run = run_sampled(
        make_law('discrete', RaptorModel.default(), 0.002), plant(), hold(TRUTH.q_init), 3.0, 0.002
    )
    err = np.max(np.abs(run.q - TRUTH.q_init), axis=1)
    assert err.max() < 1e-3  # sag while the integral builds up the missing 20 % of gravity
    assert err[-1] < 2e-5


def test_design_rule_and_its_check():
    for dt in (0.001, 0.002, 0.005):
        g = design_gains(dt)
        omega = g.lam_z + g.k / g.phi
        assert np.allclose(omega * dt, 0.3) and np.allclose(g.lam, omega / 5)
        assert np.allclose(g.k / g.phi, g.lam_z)
        assert g.check(dt) is None
    fast = design_gains(0.001)
    assert 'exceeds' in fast.check(0.005)
    with pytest.raises(ValueError, match='gains'):
        DiscreteSMC(RaptorModel.default(), 0.005, fast)
    with pytest.raises(ValueError, match='phi'):
        DiscreteGains(lam=1.0, lam_z=1.0, k=1.0, phi=0.0, integral_limit=1.0)


def test_loop_delay_cap_keeps_a_delayed_loop_stable():
    """A torque applied 20 ms after its sample (hops and scheduling of a loaded live graph).

    The 500 Hz design without the cap (omega_z tau_d = 3) diverges; with loop_delay = 20 ms
    (omega_z = 25/s, as sim.sh sets it) it tracks the first 3 s of the move; its error here is
    mostly the uncompensated K = 0.8, which the slower integral removes later.
    """
    delay, t_end = 0.02, 3.0
    assert design_gains(0.002, loop_delay=delay).lam_z + 5.0 / design_gains(
        0.002, loop_delay=delay
    ).phi == pytest.approx(0.5 / delay)
    uncapped = run_sampled(
        make_law('discrete', TRUTH, 0.002),
        plant(),
        DESIRED,
        t_end,
        0.002,
        diverged=1.0,
        loop_delay=delay,
    )
    capped = run_sampled(
        make_law('discrete', TRUTH, 0.002, loop_delay=delay),
        plant(),
        DESIRED,
        t_end,
        0.002,
        diverged=1.0,
        loop_delay=delay,
    )
    err_uncapped = np.max(np.abs(uncapped.q - uncapped.q_des))
    err_capped = np.max(np.abs(capped.q - capped.q_des))
    print(
        f'20 ms loop delay: max error {err_uncapped:.3g} rad uncapped (to t = '
        f'{uncapped.t[-1]:.2f} s), {err_capped:.3g} rad capped'
    )
    assert err_uncapped > 0.1
    assert capped.t[-1] == pytest.approx(t_end - 0.002) and err_capped < 0.03
    with pytest.raises(ValueError, match='loop_delay'):
        design_gains(0.002, loop_delay=-1.0)


def test_sampled_inertia_limits():
    d = TRUTH.mass_matrix(TRUTH.q_init)
    b = TRUTH.viscous_friction
    assert np.allclose(sampled_inertia(d, np.zeros(6), 0.002), d)
    ds = sampled_inertia(d, b, 0.002)
    assert ds[5, 5] == pytest.approx(b[5] * 0.002, rel=1e-6)  # wrist: friction-dominated, B dt
    assert ds[1, 1] == pytest.approx(d[1, 1] + b[1] * 0.001, rel=1e-4)  # shoulder: D + B dt / 2
    assert np.allclose(ds - np.diag(np.diag(ds)), d - np.diag(np.diag(d)))


def test_thesis_law_matches_hand_computation():
    model = RaptorModel.default()
    law = ThesisSMC(model)
    q, qd = TRUTH.q_init + 0.01, np.full(6, 0.02)
    q_des, qd_des, qdd_des = TRUTH.q_init, np.full(6, 0.01), np.full(6, -0.1)
    tau = law.update(q, qd, q_des, qd_des, qdd_des)
    alpha = -10 * (q - q_des) + qd_des
    z = qd - alpha
    alpha_dot = -10 * (qd - qd_des) + qdd_des
    phi = -50 * qd - model.gravity(q) - model.mass_matrix(q) @ alpha_dot
    sigma = (
        np.sqrt(6) / 0.75 * (10 + np.linalg.norm(phi - model.coriolis_matrix(q, qd) @ alpha) + 1)
    )
    assert np.allclose(tau, -2 * z - sigma * 2 * 1.1 * np.tanh(z / 0.1), rtol=1e-12)
    assert law.last.sigma == pytest.approx(sigma) and np.allclose(law.last.z, z)
    with pytest.raises(ValueError, match='h0'):
        ThesisGains(H=1.0)
    with pytest.raises(ValueError, match='qd_des'):
        law.update(q, qd, q_des, [np.nan] * 6, qdd_des)


@pytest.mark.parametrize('joint, step', [(0, 1.5), (2, -1.0), (5, 2.5)])
def test_discrete_law_approaches_a_far_setpoint_within_the_velocity_limit(joint, step):
    """A setpoint step (or a resync) far from the arm.

    The joint runs there at no more than its velocity limit (10 % margin for the reaching
    transient), and arrives.
    """
    target = TRUTH.q_init.copy()
    target[joint] += step
    p = FixedStepPlant(TRUTH, 1e-3)
    p.reset(TRUTH.q_init)
    run = run_sampled(
        make_law('discrete', TRUTH, 0.01, loop_delay=0.02), p, hold(target), 5.0, 0.01
    )
    limit = TRUTH.velocity_limit
    assert np.max(np.abs(run.qd[:, joint])) <= 1.1 * limit[joint]
    assert np.max(np.abs(run.qd[:, joint])) >= 0.9 * limit[joint]  # it does use the speed it has
    assert abs(run.q[-1, joint] - target[joint]) < 0.01


@pytest.mark.parametrize('loop_delay', [0.0, 0.02])
def test_discrete_law_tracks_an_arm_whose_model_is_off(loop_delay):
    """The thesis move (6 s) at 100 Hz on an arm the nominal model gets wrong.

    perturbed_overlay, seed 7: masses and viscous friction +-30 %, Coulomb friction the model
    lacks. The elbow needs an integral offset in alpha beyond its velocity limit while moving at
    a third of it; clipped with the speed, the elbow stalled (0.52 rad behind at 3 s).
    loop_delay 0.02 s: the gains and the delay of sim.sh and hil.sh.
    """
    truth = RaptorModel.from_config(load_config(), perturbed_overlay(TRUTH, 7))
    move = MinimumJerkMove(TRUTH.q_init, Q_FINAL, 6.0)
    p = FixedStepPlant(truth, 1e-3)
    p.reset(truth.q_init)
    law = make_law('discrete', TRUTH, 0.01, loop_delay=loop_delay)
    run = run_sampled(law, p, move, 3.0, 0.01, loop_delay=loop_delay)
    err = np.abs(run.q - run.q_des)
    rms = np.sqrt(np.mean(err**2, axis=0))
    travel, asked = run.q[-1] - run.q[0], run.q_des[-1] - run.q_des[0]
    print(f'loop_delay {loop_delay}: RMS {rms}, max {err.max(axis=0)}, at 3 s {err[-1]} rad')
    assert run.t[-1] == pytest.approx(2.99)
    assert abs(travel[2] - asked[2]) < 0.05 * abs(asked[2])  # the elbow moves (0.53 rad by 3 s)
    assert np.all(rms < 0.05)
    assert np.all(err.max(axis=0) < 0.1)
    assert np.all(err[-1] < 0.03)
    assert not run.saturated.any()


def test_discrete_law_clips_the_speed_not_the_integral_offset():
    """The velocity limit bounds qd_des - 2 lam e; alpha keeps the integral's -lam^2 I."""
    law = DiscreteSMC(RaptorModel.default(), 0.01)
    lam, limit = law.gains.lam[0], law.velocity_limit
    q, qd, zero = TRUTH.q_init, np.full(6, 0.1), np.zeros(6)
    law.integral = np.full(6, 0.04)  # offset lam^2 I = 1.44 rad/s: beyond the limits of joints 1-3
    law.update(q, qd, q, zero, zero)
    assert np.allclose(law.last.z, qd + lam**2 * 0.04)  # e = 0: I unchanged
    far = q + 1.0  # asks for 2 lam = 12 rad/s: clipped, the integral frozen, its offset kept
    law.update(far, qd, q, zero, zero)
    assert np.allclose(law.last.z, qd + limit + lam**2 * 0.04)
    assert np.allclose(law.integral, 0.04)


def test_the_law_refuses_what_smc_controller_refuses():
    """LawConfig and ObserverConfig own the node's law and observer settings, one range."""
    from raptor_control.law_factory import LawConfig
    from raptor_control.observers import ObserverConfig
    from raptor_control.smc_controller_node import SPECS
    from raptor_description.settings import settings_of

    specs = {s.name: s for s in SPECS}
    for config in (LawConfig, ObserverConfig):
        for name, setting in settings_of(config).items():
            spec = specs[name]
            assert (spec.default, spec.min, spec.max, spec.choices, spec.description) == (
                getattr(config(), name),
                setting.min,
                setting.max,
                setting.choices,
                setting.description,
            )
    with pytest.raises(ValueError, match='observer_kappa'):
        ObserverConfig(observer_kappa=0.0)
    for bad in (
        {'integral_limit': 20.0},
        {'k_switch': 0.0},
        {'reaching_per_period': 0.9},
        {'loop_delay': -0.01},
    ):
        ((name, value),) = bad.items()
        assert specs[name].validate(value)
        with pytest.raises(ValueError, match=name):
            make_law('discrete', TRUTH, 0.01, **bad)
    assert specs['control_period'].validate(0.1)
    with pytest.raises(ValueError, match='control_period'):
        make_law('discrete', TRUTH, 0.1)
    with pytest.raises(ValueError, match='law'):
        make_law('sliding', TRUTH, 0.01)
