"""The committed URDF is what the YAML generates, and Pinocchio reads it as the DH table says."""

import numpy as np
import pinocchio as pin
import pytest

from raptor_description.config import load_config
from raptor_description.dh import dh_fk, dh_frames
from raptor_description.urdf_gen import jaw_link, load_urdf_text, TOOL_FRAME, urdf_from_config


@pytest.fixture(scope='module')
def cfg():
    return load_config()


@pytest.fixture(scope='module')
def model():
    return pin.buildModelFromXML(load_urdf_text())


def test_committed_urdf_matches_yaml(cfg):
    assert load_urdf_text() == urdf_from_config(cfg), (
        'urdf/raptor.urdf drifted from config/raptor.yaml: run raptor_urdf_generate'
    )


def with_jaw(q, opening=0.0):
    """Return the committed URDF's configuration: the six arm joints, then the jaw opening [m]."""
    return np.append(np.asarray(q, dtype=float), opening)


def test_joint_and_frame_names(model):
    assert list(model.names)[1:] == [f'raptor_joint{i}' for i in range(1, 7)] + ['raptor_jaw']
    assert model.existFrame('raptor_base') and model.existFrame(TOOL_FRAME)


def test_jaw_is_a_prismatic_joint_along_the_tool_x_axis_within_its_limits(cfg, model):
    jaw = model.getJointId(cfg.jaw.name)
    assert model.parents[jaw] == 6
    np.testing.assert_allclose(
        [model.lowerPositionLimit[6], model.upperPositionLimit[6]],
        [cfg.jaw.position_lower, cfg.jaw.position_upper],
    )
    assert model.velocityLimit[6] == pytest.approx(cfg.jaw.velocity)
    data = model.createData()
    q = np.array([0.3, -0.4, 0.8, 0.2, -1.0, 0.5])
    pin.framesForwardKinematics(model, data, with_jaw(q, 0.0))
    closed = data.oMf[model.getFrameId(jaw_link(cfg))].translation.copy()
    pin.framesForwardKinematics(model, data, with_jaw(q, 0.15))
    opened = data.oMf[model.getFrameId(jaw_link(cfg))].translation
    tool = dh_fk(cfg, q)
    np.testing.assert_allclose(closed, tool[:3, 3], atol=1e-12)
    np.testing.assert_allclose(opened - closed, 0.15 * tool[:3, 0], atol=1e-12)


def test_the_dynamics_urdf_has_the_six_arm_joints_only(cfg):
    arm = pin.buildModelFromXML(urdf_from_config(cfg, jaw=False))
    assert list(arm.names)[1:] == list(cfg.joints.names)


def test_fk_equals_dh_at_random_configurations(cfg, model):
    data = model.createData()
    tool = model.getFrameId(TOOL_FRAME)
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 6)
        pin.framesForwardKinematics(model, data, with_jaw(q))
        np.testing.assert_allclose(data.oMf[tool].homogeneous, dh_fk(cfg, q), rtol=0, atol=1e-12)


def test_flange_at_qinit(cfg, model):
    data = model.createData()
    pin.framesForwardKinematics(model, data, with_jaw(cfg.initial_configuration))
    np.testing.assert_allclose(
        data.oMf[model.getFrameId(TOOL_FRAME)].translation, [1.818, 0.0, 0.0], atol=1e-12
    )


def test_inertials_reproduce_reference_values(cfg):
    """Thesis ch. 3: diag D(qinit) and G(qinit) from the thesis model (the arm without its jaw)."""
    model = pin.buildModelFromXML(urdf_from_config(cfg, jaw=False))
    data = model.createData()
    q0 = np.array(cfg.initial_configuration)
    d = pin.crba(model, data, q0)
    np.testing.assert_allclose(
        np.diag(d), [58.22, 42.33, 5.607, 0.4444, 0.1628, 0.00524], rtol=2e-3
    )
    g = pin.computeGeneralizedGravity(model, data, q0)
    np.testing.assert_allclose(g, [0, 456.75, 120.50, 17.82, 0, 0], atol=0.01)
    assert sum(model.inertias[i].mass for i in range(1, 7)) == pytest.approx(cfg.total_mass)
    np.testing.assert_allclose(model.lowerPositionLimit, cfg.joints.position_lower)
    np.testing.assert_allclose(model.effortLimit, cfg.joints.effort)


def test_every_moving_link_draws_as_its_box_in_its_colour(cfg):
    """Read with the standard library's XML parser, not with the generator or Pinocchio."""
    import xml.etree.ElementTree as ET

    robot = ET.fromstring(load_urdf_text())
    moving = [
        j.find('child').get('link') for j in robot.findall('joint') if j.get('type') == 'revolute'
    ]
    assert moving == [link.name for link in cfg.links]
    links = {link.get('name'): link for link in robot.findall('link')}
    section = sorted(cfg.box_cross_section)
    for link_cfg in cfg.links:
        link = links[link_cfg.name]
        for tag in ('visual', 'collision'):
            elements = link.findall(tag)
            assert len(elements) == 1, f'{link_cfg.name}: {len(elements)} <{tag}> elements'
            size = sorted(float(v) for v in elements[0].find('geometry/box').get('size').split())
            assert size == pytest.approx(sorted([*section, link_cfg.length])), (
                link_cfg.name,
                tag,
                size,
            )
            origin = [float(v) for v in elements[0].find('origin').get('xyz').split()]
            inertial = [float(v) for v in link.find('inertial/origin').get('xyz').split()]
            assert origin == pytest.approx(inertial), (
                f'{link_cfg.name}: the box is not centred on the centre of mass'
            )
        rgba = [float(v) for v in link.find('visual/material/color').get('rgba').split()]
        assert rgba == pytest.approx(list(link_cfg.colour)) and len(rgba) == 4


def test_pinocchio_builds_the_collision_boxes_and_they_follow_the_arm(cfg, model):
    geom = pin.buildGeomFromUrdfString(model, load_urdf_text(), pin.GeometryType.COLLISION)
    assert [g.parentJoint for g in geom.geometryObjects] == [1, 2, 3, 4, 5, 6, 7]
    data, gdata = model.createData(), pin.GeometryData(geom)
    q = np.array([0.3, -0.4, 0.8, 0.2, -1.0, 0.5])
    pin.updateGeometryPlacements(model, data, geom, gdata, with_jaw(q))
    # The box centre of link i is its centre of mass: compare with the DH chain.
    for i, link in enumerate(cfg.links):
        com_world = dh_frames(cfg, q)[i] @ np.array([*link.com, 1.0])
        np.testing.assert_allclose(gdata.oMg[i].translation, com_world[:3], atol=1e-12)
