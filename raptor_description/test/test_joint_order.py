import numpy as np
import pytest

from raptor_description.joint_order import joint_state_vectors, joint_vector

NAMES = ('j1', 'j2', 'j3')


def test_reorders_and_ignores_other_joints():
    out = joint_vector(NAMES, ['jaw', 'j3', 'j1', 'j2'], [9.0, 3.0, 1.0, 2.0])
    np.testing.assert_array_equal(out, [1.0, 2.0, 3.0])


@pytest.mark.parametrize(
    'names, values, match',
    [
        (['j1', 'j2'], [1.0, 2.0], 'missing.*j3'),
        (['j1', 'j2', 'j3'], [1.0, 2.0], '3 names but 2 values'),
        (['j1', 'j1', 'j2', 'j3'], [1.0, 1.0, 2.0, 3.0], 'twice'),
        (['j1', 'j2', 'j3'], [1.0, float('nan'), 3.0], 'NaN or Inf'),
        (['j1', 'j2', 'j3'], [1.0, float('inf'), 3.0], 'NaN or Inf'),
    ],
)
def test_refuses_with_the_reason(names, values, match):
    with pytest.raises(ValueError, match=f'position: .*{match}'):
        joint_vector(NAMES, names, values, 'position')


def test_non_finite_values_pass_when_asked():
    out = joint_vector(NAMES, ['j1', 'j2', 'j3'], [1.0, float('nan'), 3.0], finite=False)
    assert np.isnan(out[1])


def test_too_many_or_too_long_names_are_refused_before_any_is_read():
    """Attack 9: caps before any per-element work (message_caps)."""
    import pytest

    from raptor_description.joint_order import joint_vector
    from raptor_description.message_caps import MAX_JOINT_NAMES, MAX_NAME_LENGTH

    arm = [f'raptor_joint{i}' for i in range(1, 7)]
    with pytest.raises(ValueError, match=f'more than {MAX_JOINT_NAMES}'):
        joint_vector(arm, ['x'] * 1_000_000, [0.0] * 1_000_000, 'position')
    with pytest.raises(ValueError, match=f'more than {MAX_NAME_LENGTH}'):
        joint_vector(arm, [*arm, 'y' * 8_000_000], [0.0] * 7, 'position')
    with pytest.raises(ValueError, match='values, more than'):
        joint_vector(arm, arm, [0.0] * 10_000, 'position')


def test_a_joint_state_gives_positions_and_velocities_or_none():
    from types import SimpleNamespace

    names = ['b', 'a', 'jaw']
    both = SimpleNamespace(name=names, position=[2.0, 1.0, 0.1], velocity=[0.2, 0.1, 0.0])
    q, qd = joint_state_vectors(['a', 'b'], both)
    assert q.tolist() == [1.0, 2.0] and qd.tolist() == [0.1, 0.2]
    q, qd = joint_state_vectors(
        ['a', 'b'], SimpleNamespace(name=names, position=[2.0, 1.0, 0.1], velocity=[])
    )
    assert q.tolist() == [1.0, 2.0] and qd is None
    with pytest.raises(ValueError, match='velocity: 3 names but 2 values'):
        joint_state_vectors(
            ['a', 'b'], SimpleNamespace(name=names, position=[0.0] * 3, velocity=[0.0] * 2)
        )
