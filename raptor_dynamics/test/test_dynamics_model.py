"""RaptorModel against the independent Euler-Lagrange model; energy; input validation."""

import dataclasses

from euler_lagrange_reference import EulerLagrangeModel
import numpy as np
import pytest

from raptor_dynamics.model import RaptorModel
from raptor_dynamics.plant import FixedStepPlant


@pytest.fixture(scope='module')
def model():
    return RaptorModel.default()


@pytest.fixture(scope='module')
def reference(model):
    return EulerLagrangeModel(model.cfg)


def samples(model, n=50, seed=7):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(model.lower, model.upper), rng.uniform(-2.0, 2.0, 6)) for _ in range(n)]


def frictionless(model):
    joints = dataclasses.replace(model.cfg.joints, viscous_friction=(0.0,) * 6)
    return RaptorModel.from_config(dataclasses.replace(model.cfg, joints=joints))


def test_thesis_reference_values(model):
    np.testing.assert_allclose(
        np.diag(model.mass_matrix(model.q_init)),
        [58.22, 42.33, 5.607, 0.4444, 0.1628, 0.00524],
        rtol=2e-3,
    )
    np.testing.assert_allclose(
        model.gravity(model.q_init), [0, 456.75, 120.50, 17.82, 0, 0], atol=0.01
    )


def test_pinocchio_agrees_with_euler_lagrange(model, reference):
    for q, qd in samples(model):
        np.testing.assert_allclose(
            model.mass_matrix(q), reference.mass_matrix(q), rtol=0, atol=1e-8
        )
        c_qd = model.coriolis_matrix(q, qd) @ qd
        np.testing.assert_allclose(c_qd, reference.coriolis_matrix(q, qd) @ qd, rtol=0, atol=1e-8)
        np.testing.assert_allclose(model.gravity(q), reference.gravity(q), rtol=0, atol=1e-8)
        # G really is the gradient of the potential energy of the same tree.
        np.testing.assert_allclose(
            model.potential_energy(q), reference.potential_energy(q), atol=1e-9
        )


def test_mass_matrix_is_symmetric_positive_definite(model):
    for q, _ in samples(model):
        d = model.mass_matrix(q)
        np.testing.assert_array_equal(d, d.T)
        assert np.linalg.eigvalsh(d).min() > 1e-3


def test_d_dot_minus_two_c_is_skew_symmetric(model, reference):
    for q, qd in samples(model):
        d_dot = np.einsum('kij,k->ij', reference.mass_matrix_derivatives(q), qd)
        for c in (model.coriolis_matrix(q, qd), reference.coriolis_matrix(q, qd)):
            n = d_dot - 2.0 * c
            np.testing.assert_allclose(n, -n.T, rtol=0, atol=1e-8)


def test_forward_and_inverse_dynamics_are_consistent(model):
    rng = np.random.default_rng(3)
    for q, qd in samples(model, 10):
        tau = rng.uniform(-100, 100, 6)
        qdd = model.forward_dynamics(q, qd, tau)
        np.testing.assert_allclose(model.inverse_dynamics(q, qd, qdd), tau, atol=1e-9)
        lhs = (
            model.mass_matrix(q) @ qdd
            + model.coriolis_matrix(q, qd) @ qd
            + model.friction(qd)
            + model.gravity(q)
        )
        np.testing.assert_allclose(lhs, tau, atol=1e-8)


def energy_trace(model, plant, seconds):
    energies, kinetic = [model.energy(plant.q, plant.qd)], [0.0]
    for _ in range(int(round(seconds / plant.dt))):
        plant.step(np.zeros(6))
        energies.append(model.energy(plant.q, plant.qd))
        kinetic.append(model.kinetic_energy(plant.q, plant.qd))
    return np.array(energies), np.array(kinetic)


def test_energy_is_conserved_without_friction(model):
    free = frictionless(model)
    plant = FixedStepPlant(free, dt=1e-3, end_stops=False)
    plant.reset([0.3, -1.2, 0.4, -0.3, -1.2, 0.5])
    energy, kinetic = energy_trace(free, plant, 10.0)
    # 0.1 % of the energy exchanged (max kinetic energy, ~54 J here; E itself depends on the
    # datum).
    assert kinetic.max() > 20.0
    assert np.abs(energy - energy[0]).max() < 1e-3 * kinetic.max()


@pytest.mark.parametrize('underwater', [False, True])
def test_energy_never_increases_with_friction(model, underwater):
    cfg = dataclasses.replace(
        model.cfg, water=dataclasses.replace(model.cfg.water, enabled=underwater)
    )
    m = RaptorModel.from_config(cfg)
    plant = FixedStepPlant(m, dt=1e-3)
    plant.reset(m.q_init, qd=np.array([0.5, -0.5, 1.0, -1.0, 2.0, 3.0]))
    energy, kinetic = energy_trace(m, plant, 3.0)
    assert kinetic.max() > 1.0
    assert np.diff(energy).max() <= 1e-9 * np.abs(energy).max()
    assert energy[-1] < energy[0] - 100.0


def test_underwater_net_weight_matches_public_figure(model):
    wet = RaptorModel.from_config(
        dataclasses.replace(model.cfg, water=dataclasses.replace(model.cfg.water, enabled=True))
    )
    g = np.linalg.norm(model.cfg.gravity)
    net_force = model.cfg.total_mass * np.array(model.cfg.gravity) + np.sum(
        wet.hydro.buoyancy_world, axis=0
    )
    assert net_force[2] / -g == pytest.approx(44.0, rel=0.10)
    # Buoyancy at the centre of mass: the restoring torque is that of an arm of net link masses.
    links = tuple(
        dataclasses.replace(link, mass=m) for link, m in zip(model.cfg.links, wet.hydro.net_mass)
    )
    light = EulerLagrangeModel(dataclasses.replace(model.cfg, links=links))
    for q, _ in samples(model, 10):
        np.testing.assert_allclose(wet.gravity(q), light.gravity(q), atol=1e-8)
        np.testing.assert_allclose(wet.potential_energy(q), light.potential_energy(q), atol=1e-8)
        np.testing.assert_allclose(wet.mass_matrix(q), model.mass_matrix(q), atol=1e-12)


def test_underwater_drag_on_azimuth_rotation_matches_hand_calculation(model):
    cfg = dataclasses.replace(model.cfg, water=dataclasses.replace(model.cfg.water, enabled=True))
    wet = RaptorModel.from_config(cfg)
    q = model.q_init  # straight and horizontal: every link's centre moves tangentially
    omega = 0.8
    qd = np.array([omega, 0, 0, 0, 0, 0])
    zero = np.zeros(6)
    tau_drag = (
        model.inverse_dynamics(q, qd, zero)
        - wet.inverse_dynamics(q, qd, zero)
        - model.gravity(q)
        + wet.gravity(q)
    )
    frames = EulerLagrangeModel(cfg).frames(q)
    radius = [
        np.hypot(*(frames[i + 1] @ [*link.com, 1.0])[:2].real) for i, link in enumerate(cfg.links)
    ]
    k = [
        0.5 * cfg.water.density * cd * cfg.box_cross_section[0] * link.length
        for cd, link in zip(cfg.water.drag_coefficient, cfg.links)
    ]
    expected = -sum(ki * (omega * r) ** 2 * r for ki, r in zip(k, radius))
    assert tau_drag[0] == pytest.approx(expected, rel=1e-9)
    # Quadratic in speed and dissipative.
    tau2 = (
        model.inverse_dynamics(q, 2 * qd, zero)
        - wet.inverse_dynamics(q, 2 * qd, zero)
        - model.gravity(q)
        + wet.gravity(q)
    )
    assert tau2[0] == pytest.approx(4 * tau_drag[0], rel=1e-9)
    assert tau_drag @ qd < 0


@pytest.mark.parametrize(
    'method,args,bad',
    [
        ('fk', 1, 'q'),
        ('jacobian', 1, 'q'),
        ('mass_matrix', 1, 'q'),
        ('gravity', 1, 'q'),
        ('coriolis_matrix', 2, 'qd'),
        ('friction', 1, 'qd'),
        ('forward_dynamics', 3, 'tau'),
        ('inverse_dynamics', 3, 'qdd'),
        ('kinetic_energy', 2, 'qd'),
        ('potential_energy', 1, 'q'),
    ],
)
def test_bad_input_raises_value_error_naming_the_argument(model, method, args, bad):
    good = [np.zeros(6)] * args
    fn = getattr(model, method)
    fn(*good)
    for value in (np.zeros(5), np.zeros((6, 1)), [0, 0, 0, np.nan, 0, 0], [np.inf] * 6):
        call = list(good)
        call[-1] = value
        with pytest.raises(ValueError, match=rf'^{bad}:'):
            fn(*call)


def test_underwater_forward_and_inverse_dynamics_are_consistent(model):
    wet = RaptorModel.from_config(
        dataclasses.replace(model.cfg, water=dataclasses.replace(model.cfg.water, enabled=True))
    )
    rng = np.random.default_rng(5)
    for q, qd in samples(model, 10):
        tau = rng.uniform(-100, 100, 6)
        qdd = wet.forward_dynamics(q, qd, tau)
        np.testing.assert_allclose(wet.inverse_dynamics(q, qd, qdd), tau, atol=1e-9)
        lhs = (
            wet.mass_matrix(q) @ qdd
            + wet.coriolis_matrix(q, qd) @ qd
            + wet.friction(qd)
            + wet.gravity(q)
        )
        drag = wet.water_torque(q, qd) - (model.gravity(q) - wet.gravity(q))
        np.testing.assert_allclose(lhs, tau + drag, atol=1e-8)
        assert drag @ qd < 0  # drag only dissipates
