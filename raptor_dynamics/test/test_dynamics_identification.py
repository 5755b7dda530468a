"""Identification cores: overlay, Coulomb friction, regressors, base parameters, consistency,
excitation, and identification of a hidden arm from a batch run (no ROS); raptor_identify on
MCAP files written by two other libraries, and its errors."""
import numpy as np
import pytest
import yaml

from raptor_control.scenarios import make_law, run_sampled
from raptor_control.trajectory import Q_FINAL, MinimumJerkMove
from raptor_description.config import ConfigError, default_config_path
from raptor_dynamics import identify_cli
from raptor_dynamics.excitation import (FourierTrajectory, _Basis, check_limits, default_excitation_path,
                                        load_trajectory, optimise_excitation, regressor_condition)
from raptor_dynamics.identification import (N_LINK, IdentificationError, Regressors, base_parameters, identify,
                                            is_physically_consistent, log_cholesky_to_params, params_to_log_cholesky,
                                            perturbed_overlay, standard_parameters, torque_shares)
from raptor_dynamics.model import RaptorModel
from raptor_dynamics.overlay import (load_model, load_overlay, overlay_of_model, parse_overlay, resolve_model_file,
                                     write_overlay)
from raptor_dynamics.plant import FixedStepPlant
from raptor_dynamics.reference import simulate_reference

DT = 0.01


@pytest.fixture(scope='module')
def nominal():
    return RaptorModel.default()


@pytest.fixture(scope='module')
def excitation():
    return load_trajectory(default_excitation_path())


def _run(truth: RaptorModel, controller_model: RaptorModel, desired, t_end: float):
    plant = FixedStepPlant(truth, 1e-3)
    plant.reset(truth.q_init)
    return run_sampled(make_law('discrete', controller_model, DT), plant, desired, t_end, DT)


@pytest.fixture(scope='module')
def hidden_run(nominal, excitation):
    """The packaged excitation, 3 periods, tracked by DiscreteSMC (nominal model) on a hidden arm."""
    truth = RaptorModel.from_config(nominal.cfg, perturbed_overlay(nominal, seed=11))
    return truth, _run(truth, nominal, excitation, 3 * excitation.period)


# ---- overlay ----

def test_overlay_round_trip_reproduces_the_model(nominal, tmp_path):
    truth = RaptorModel.from_config(nominal.cfg, perturbed_overlay(nominal, seed=3))
    path = write_overlay(overlay_of_model(truth), tmp_path / 'arm.yaml', 'a test arm')
    assert path.read_text().startswith('# a test arm\n')
    again = RaptorModel.from_config(nominal.cfg, path)
    np.testing.assert_allclose(standard_parameters(again), standard_parameters(truth), rtol=1e-12, atol=1e-15)
    q, qd, qdd = np.full(6, 0.3), np.full(6, -0.2), np.full(6, 0.5)
    np.testing.assert_allclose(again.inverse_dynamics(q, qd, qdd), truth.inverse_dynamics(q, qd, qdd), rtol=1e-12)
    assert not np.allclose(truth.inverse_dynamics(q, qd, qdd), nominal.inverse_dynamics(q, qd, qdd))


def test_empty_or_partial_overlay_keeps_the_rest(nominal):
    same = RaptorModel.from_config(nominal.cfg, {})
    np.testing.assert_array_equal(standard_parameters(same), standard_parameters(nominal))
    part = RaptorModel.from_config(nominal.cfg, {'joints': {'raptor_joint2': {'coulomb': 7.0}}})
    assert part.coulomb_friction.tolist() == [0, 7.0, 0, 0, 0, 0]
    np.testing.assert_array_equal(part.viscous_friction, nominal.viscous_friction)


@pytest.mark.parametrize('raw, key', [
    ({'links': {'raptor_link9': {'mass': 1, 'com': [0, 0, 0], 'inertia': [1, 0, 0, 1, 0, 1]}}}, 'raptor_link9'),
    ({'links': {'raptor_link1': {'mass': -1, 'com': [0, 0, 0], 'inertia': [1, 0, 0, 1, 0, 1]}}}, 'mass'),
    ({'links': {'raptor_link1': {'mass': 1, 'com': [0, 0, 0], 'inertia': [1, 0, 0, -1, 0, 1]}}}, 'positive definite'),
    ({'links': {'raptor_link1': {'mass': 1, 'com': [0, 0, 0], 'inertia': [1, 0, 0, 1, 0, 3]}}}, 'triangle'),
    ({'links': {'raptor_link1': {'mass': 1, 'com': [0, 0]}}}, 'exactly the keys'),
    ({'joints': {'raptor_joint1': {'viscous': -2.0}}}, 'viscous: must be >= 0'),
    ({'joints': {'raptor_joint1': {'damping': 2.0}}}, 'viscous and/or coulomb'),
    ({'masses': {}}, 'unknown keys'),
])
def test_bad_overlays_are_refused_naming_the_key(nominal, raw, key):
    with pytest.raises(ConfigError, match=key):
        parse_overlay(raw, nominal.cfg)


def test_model_file_is_an_overlay_or_a_whole_arm(nominal, tmp_path):
    assert resolve_model_file('') == (nominal.cfg, None)
    overlay = tmp_path / 'o.yaml'
    write_overlay(perturbed_overlay(nominal, seed=1), overlay)
    cfg, ov = resolve_model_file(overlay)
    assert cfg == nominal.cfg and ov is not None
    whole = tmp_path / 'arm.yaml'
    raw = yaml.safe_load(default_config_path().read_text())
    raw['joints']['viscous_friction'] = [10.0] * 6
    whole.write_text(yaml.safe_dump(raw))
    assert load_model(whole).viscous_friction.tolist() == [10.0] * 6
    with pytest.raises(ConfigError, match='no such file'):
        resolve_model_file(tmp_path / 'missing.yaml')
    with pytest.raises(ConfigError, match=str(overlay.name)):
        overlay.write_text('links: {raptor_link1: {mass: 0, com: [0, 0, 0], inertia: [1, 0, 0, 1, 0, 1]}}\n')
        load_overlay(overlay)


# ---- Coulomb friction in the model and the plant ----

def test_coulomb_friction_plant_is_stable_and_follows_radau(nominal):
    model = RaptorModel.from_config(nominal.cfg, perturbed_overlay(nominal, seed=2))
    gains = np.array([2000, 3000, 1000, 200, 50, 50.0])

    def ctrl(t, q, qd):
        return model.gravity(q) + gains * (model.q_init + 0.5 * np.sin(0.8 * t * np.arange(1, 7)) - q)

    plant = FixedStepPlant(model, 1e-3, end_stops=False)
    plant.reset(model.q_init)
    for k in range(3000):
        plant.step(ctrl(k * 1e-3, plant.q, plant.qd))
    ref = simulate_reference(model, ctrl, model.q_init, np.zeros(6), 3.0, t_eval=np.array([3.0]))
    assert np.max(np.abs(plant.q - ref.q[-1])) < 2e-3
    # At rest under a torque below the Coulomb level the arm (gravity compensated) creeps only.
    plant.reset(model.q_init)
    for _ in range(2000):
        plant.step(model.gravity(plant.q) + 0.5 * model.coulomb_friction)
    assert np.all(np.isfinite(plant.q)) and np.max(np.abs(plant.qd)) < 0.01


# ---- regressors, base parameters, consistency ----

def test_regressors_reproduce_the_model(nominal):
    model = RaptorModel.from_config(nominal.cfg, perturbed_overlay(nominal, seed=4))
    reg, pi = Regressors(model), standard_parameters(model)
    rng = np.random.default_rng(0)
    for _ in range(10):
        q, qd, qdd = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
        np.testing.assert_allclose(reg.torque(q, qd, qdd) @ pi, model.inverse_dynamics(q, qd, qdd), atol=1e-9)
        np.testing.assert_allclose(reg.momentum(q, qd) @ pi[:60], model.mass_matrix(q) @ qd, atol=1e-10)
        # G - dT/dq: dT/dq by central differences of the kinetic energy.
        dtdq = np.array([(model.kinetic_energy(q + 1e-6 * e, qd) - model.kinetic_energy(q - 1e-6 * e, qd)) / 2e-6
                         for e in np.eye(6)])
        np.testing.assert_allclose(reg.potential_force(q, qd) @ pi[:60], model.gravity(q) - dtdq, atol=1e-6)


def test_base_parameters_are_a_reparameterisation(nominal):
    base = base_parameters(nominal)
    assert base.count == 48  # 36 rigid-body combinations + 6 viscous + 6 Coulomb
    reg = Regressors(nominal)
    pi = standard_parameters(RaptorModel.from_config(nominal.cfg, perturbed_overlay(nominal, seed=5)))
    rng = np.random.default_rng(1)
    for _ in range(10):
        y = reg.torque(rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 6), rng.uniform(-2, 2, 6))
        np.testing.assert_allclose(y[:, base.independent] @ (base.E @ pi), y @ pi, atol=1e-8)
    names = base.names()
    assert 'mcx2 + 0.663 m3 + 0.663 m4 + 0.663 m5 + 0.663 m6' in names and 'fc6' in names


def test_log_cholesky_round_trip_and_consistency(nominal):
    pi = standard_parameters(nominal)
    for i in range(6):
        p = pi[N_LINK * i:N_LINK * (i + 1)]
        np.testing.assert_allclose(log_cholesky_to_params(params_to_log_cholesky(p)), p, rtol=1e-9, atol=1e-12)
    assert is_physically_consistent(pi)
    bad = pi.copy()
    bad[0] = -1.0
    assert not is_physically_consistent(bad)
    rng = np.random.default_rng(2)
    for _ in range(20):  # any log-Cholesky vector is a physical body
        assert is_physically_consistent(np.concatenate(
            [*(log_cholesky_to_params(rng.normal(size=10)) for _ in range(6)), np.ones(12)]))


# ---- excitation ----

def test_fourier_trajectory_starts_and_ends_at_rest_and_is_periodic(nominal, excitation):
    for t in (0.0, excitation.period, 2 * excitation.period):
        q, qd, qdd = excitation(t)
        np.testing.assert_allclose(q, nominal.q_init, atol=1e-9)
        np.testing.assert_allclose(qd, 0.0, atol=1e-9)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-9)
    t = np.linspace(0, excitation.period, 2001)
    q, qd, qdd = excitation(t)
    np.testing.assert_allclose(np.gradient(q, t, axis=0)[1:-1], qd[1:-1], atol=2e-4)
    np.testing.assert_allclose(np.gradient(qd, t, axis=0)[1:-1], qdd[1:-1], atol=2e-3)
    again = FourierTrajectory.from_mapping(excitation.to_mapping())
    np.testing.assert_array_equal(again(1.234)[0], excitation(1.234)[0])


def test_packaged_excitation_is_within_the_limits_and_well_conditioned(nominal, excitation):
    assert check_limits(nominal, excitation) == []
    assert regressor_condition(nominal, excitation) < 15.0
    # every joint really moves
    q = excitation(np.linspace(0, excitation.period, 400))[0]
    assert np.all(q.max(axis=0) - q.min(axis=0) > 0.3)


def test_optimiser_lowers_the_condition_number_inside_the_limits(nominal):
    res = optimise_excitation(nominal, period=10.0, harmonics=3, samples=30, grid=60, max_iterations=8, seed=4)
    assert res.condition < 0.7 * res.initial_condition
    assert check_limits(nominal, res.trajectory) == []


def test_basis_is_linear_in_the_coefficients(nominal):
    b = _Basis(8.0, 4, np.linspace(0, 8, 50))
    x = np.random.default_rng(0).normal(size=(6, b.size)) * 0.05
    traj = b.coefficients(x, nominal.q_init)
    q, qd, qdd = traj(b.t)
    np.testing.assert_allclose(q, nominal.q_init + b.q @ x.T, atol=1e-12)
    np.testing.assert_allclose(qd, b.qd @ x.T, atol=1e-12)
    np.testing.assert_allclose(qdd, b.qdd @ x.T, atol=1e-12)


# ---- identification of a hidden arm (batch) ----

def test_hidden_arm_is_identified_from_a_batch_run(nominal, hidden_run):
    truth, run = hidden_run
    res = identify(nominal, run.t, run.q, run.qd, run.tau_cmd[:-1], validation=0.25)
    assert res.fit.condition < 30.0
    assert is_physically_consistent(res.pi)
    beta_true = res.fit.base.E @ standard_parameters(truth)
    rows = Regressors(nominal).interval_rows(run.q, run.qd, run.t)
    shares = torque_shares(rows, run.tau_cmd[:-1], res.fit.base, beta_true)
    err = np.abs(res.fit.beta - beta_true) / np.abs(np.where(beta_true == 0.0, 1.0, beta_true))
    carried = shares >= 0.01
    assert carried.sum() >= 20
    assert np.max(err[carried]) < 0.02, [(n, e) for n, e, c in zip(res.fit.base.names(), err, carried) if c]
    # the others change no joint's torque by more than 0.5 %
    delta = torque_shares(rows, run.tau_cmd[:-1], res.fit.base, res.fit.beta - beta_true)
    assert np.max(delta[~carried]) < 0.005
    assert np.max(res.validation['relative_rms']) < 0.03
    assert res.validation['overall_relative_rms'] < 0.1 * res.validation['nominal_overall_relative_rms']


def test_identified_model_tracks_better_than_the_nominal(nominal, hidden_run):
    truth, run = hidden_run
    res = identify(nominal, run.t, run.q, run.qd, run.tau_cmd[:-1], validation=0.25)
    identified = RaptorModel.from_config(nominal.cfg, res.overlay)
    desired = MinimumJerkMove(truth.q_init, Q_FINAL, 6.0)
    rms = {}
    for name, model in (('nominal', nominal), ('identified', identified)):
        r = _run(truth, model, desired, 7.0)
        rms[name] = float(np.sqrt(np.mean((r.q - r.q_des) ** 2)))
    assert rms['identified'] < 0.5 * rms['nominal'], rms


# ---- raptor_identify on MCAP files ----

def _write_rosbags(path, run, velocities=True, efforts=True, states=None):
    """A rosbag2 MCAP written by the rosbags library (its own CDR and message definitions)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    js_t, arr_t = ts.types['sensor_msgs/msg/JointState'], ts.types['std_msgs/msg/Float64MultiArray']
    hdr_t, time_t = ts.types['std_msgs/msg/Header'], ts.types['builtin_interfaces/msg/Time']
    lay_t = ts.types['std_msgs/msg/MultiArrayLayout']
    names = [f'raptor_joint{i + 1}' for i in range(6)]
    t0 = 1_700_000_000_000_000_000
    n = len(run.t) if states is None else states
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cs = w.add_connection('/raptor/joint_states', js_t.__msgtype__, typestore=ts)
        ce = w.add_connection('/raptor/effort_cmd', arr_t.__msgtype__, typestore=ts) if efforts else None
        for k in range(n):
            ns = int(round(run.t[k] * 1e9))
            msg = js_t(header=hdr_t(stamp=time_t(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=''), name=names,
                       position=np.array(run.q[k]), velocity=np.array(run.qd[k]) if velocities else np.zeros(0),
                       effort=np.zeros(0))
            w.write(cs, t0 + ns, ts.serialize_cdr(msg, js_t.__msgtype__))
            if ce is not None:
                cmd = arr_t(layout=lay_t(dim=[], data_offset=0), data=np.array(run.tau_cmd[k]))
                w.write(ce, t0 + ns + 1_000_000, ts.serialize_cdr(cmd, arr_t.__msgtype__))
    return next(path.glob('*.mcap'))


def test_raptor_identify_reads_a_rosbags_mcap_and_writes_a_loadable_overlay(nominal, hidden_run, tmp_path, capsys):
    truth, run = hidden_run
    mcap = _write_rosbags(tmp_path / 'bag', run)
    out = tmp_path / 'identified.yaml'
    assert identify_cli.main([str(mcap), '--out', str(out)]) == 0
    text = capsys.readouterr().out
    assert 'validation torque RMS error' in text and 'scaled condition number' in text
    assert out.with_suffix('.png').stat().st_size > 10_000
    model = RaptorModel.from_config(nominal.cfg, out)
    raw = yaml.safe_load(out.read_text())
    assert set(raw) == {'links', 'joints', 'base_parameters', 'identification'}
    assert set(raw['links']['raptor_link2']) == {'mass', 'com', 'inertia'}
    assert all('std' in b for b in raw['base_parameters'])
    np.testing.assert_allclose(model.coulomb_friction, truth.coulomb_friction, rtol=0.02)
    np.testing.assert_allclose(model.viscous_friction, truth.viscous_friction, rtol=0.02)


def test_raptor_identify_position_only_run(nominal, hidden_run, tmp_path, capsys):
    _, run = hidden_run
    mcap = _write_rosbags(tmp_path / 'bag', run, velocities=False)
    out = tmp_path / 'identified.yaml'
    assert identify_cli.main([str(mcap), '--out', str(out), '--no-plot']) == 0
    text = capsys.readouterr().out
    assert 'zero-phase filtering' in text
    raw = yaml.safe_load(out.read_text())
    assert max(raw['identification']['validation_relative_rms']) < 0.05


def test_raptor_identify_errors(nominal, hidden_run, tmp_path, capsys):
    truth, run = hidden_run
    out = tmp_path / 'x.yaml'
    no_efforts = _write_rosbags(tmp_path / 'a', run, efforts=False)
    assert identify_cli.main([str(no_efforts), '--out', str(out)]) == 2
    assert 'no efforts recorded' in capsys.readouterr().err
    short = _write_rosbags(tmp_path / 'b', run, states=20)
    assert identify_cli.main([str(short), '--out', str(out)]) == 2
    assert 'too short a run' in capsys.readouterr().err
    # holding still: gravity only, nothing tells inertia from friction
    hold = _run(truth, nominal, lambda t: (truth.q_init, np.zeros(6), np.zeros(6)), 5.0)
    still = _write_rosbags(tmp_path / 'c', hold)
    assert identify_cli.main([str(still), '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert 'not enough excitation' in err and 'condition number' in err
    assert not out.exists()
    with pytest.raises(IdentificationError, match='no such file'):
        identify_cli.read_run(tmp_path / 'none.mcap', nominal.joint_names)
