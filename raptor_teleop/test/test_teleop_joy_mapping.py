"""Joy -> twist mapping, its inverse and the deadman gate (pure core)."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from raptor_teleop.deadzone import smooth_deadzone
from raptor_teleop.joy_mapping import (
    DeadmanGate,
    invert_twist,
    is_enabled,
    jaw_command,
    JawGate,
    JogGate,
    JogMode,
    joy_problem,
    JoyMapping,
    map_joy,
    StowCombo,
    with_jaw,
)
from raptor_teleop.joystick_sim import gripper_commands, load_profile, parse_profile

M = JoyMapping()
AXES = [0.0] * 8
BUTTONS = [0] * 11


def joy(axes: dict[int, float] | None = None, pressed: tuple[int, ...] = ()) -> tuple[list, list]:
    a, b = list(AXES), list(BUTTONS)
    for i, v in (axes or {}).items():
        a[i] = v
    for i in pressed:
        b[i] = 1
    return a, b


def test_default_mapping_is_valid_and_sized_for_a_gamepad() -> None:
    assert M.problem() is None
    assert M.axes_needed() == 5 and M.buttons_needed() == 8


def test_sticks_drive_translation_with_dead_zone_and_scales() -> None:
    a, b = joy({1: 0.8, 0: -0.5, 4: 0.05}, pressed=(M.enable_button,))
    tw = map_joy(M, a, b)
    s = M.scale_linear[0]
    np.testing.assert_allclose(
        tw[:3], [s * smooth_deadzone(0.8, 0.1), -s * smooth_deadzone(0.5, 0.1), 0.0]
    )
    np.testing.assert_array_equal(tw[3:], 0.0)


def test_rotation_button_switches_the_same_sticks_to_rotation() -> None:
    a, b = joy({1: 0.8, 0: -0.5, 4: 1.0}, pressed=(M.enable_button, M.rotation_button))
    tw = map_joy(M, a, b)
    np.testing.assert_array_equal(tw[:3], 0.0)
    np.testing.assert_allclose(tw[3:], M.scale_angular[0] * smooth_deadzone([0.8, -0.5, 1.0], 0.1))


def test_turbo_scales_and_turbo_enables() -> None:
    a, b = joy({1: 1.0}, pressed=(M.enable_turbo_button,))
    assert is_enabled(M, b)
    assert map_joy(M, a, b)[0] == pytest.approx(
        M.scale_linear_turbo[0] * smooth_deadzone(1.0, 0.1)
    )
    assert M.scale_linear_turbo[0] > M.scale_linear[0]


def test_deadman_required_by_default() -> None:
    assert not is_enabled(M, joy()[1])
    assert is_enabled(JoyMapping(require_enable_button=False), joy()[1])


def test_too_short_or_bad_joy_rejected_with_reason() -> None:
    assert 'axes' in joy_problem(M, [0.0] * 4, BUTTONS)
    assert 'needs 5' in joy_problem(M, [0.0] * 4, BUTTONS)
    assert 'buttons' in joy_problem(M, AXES, [0] * 5)
    assert 'NaN' in joy_problem(M, [float('nan')] + AXES[1:], BUTTONS)
    assert joy_problem(M, AXES, BUTTONS) is None


@pytest.mark.parametrize(
    'kwargs, words',
    [
        ({'axis_linear': (1, 1, 4)}, 'twice'),
        ({'axis_angular': (1, -1, -1)}, 'twice'),
        ({'rotation_button': 4}, 'differ'),
        ({'deadzone': 1.0}, 'deadzone'),
        ({'scale_linear': (float('nan'), 0.1, 0.1)}, 'finite'),
        (
            {'require_enable_button': True, 'enable_button': -1, 'enable_turbo_button': -1},
            'enable',
        ),
    ],
)
def test_bad_mappings_named(kwargs: dict, words: str) -> None:
    assert words in JoyMapping(**kwargs).problem()


twist_part = st.floats(
    min_value=-0.199, max_value=0.199, allow_nan=False
)  # within full deflection


@settings(max_examples=150)
@given(v=st.lists(twist_part, min_size=3, max_size=3), rotate=st.booleans())
def test_inverse_is_exact_for_expressible_twists(v: list[float], rotate: bool) -> None:
    tw = np.zeros(6)
    tw[3:] = 1.5 * np.asarray(v) if rotate else 0.0
    tw[:3] = 0.0 if rotate else np.asarray(v)
    cmd = invert_twist(M, tw)
    assert cmd.dropped == 0.0 and cmd.clipped == 0.0
    assert joy_problem(M, cmd.axes, cmd.buttons) is None and is_enabled(M, cmd.buttons)
    np.testing.assert_allclose(map_joy(M, cmd.axes, cmd.buttons), tw, atol=1e-13)


def test_inverse_with_dedicated_angular_axes_carries_both() -> None:
    m = JoyMapping(axis_angular=(6, 7, 3))
    tw = np.array([0.05, -0.02, 0.0, 0.1, 0.0, -0.2])
    cmd = invert_twist(m, tw)
    assert cmd.dropped == 0.0
    np.testing.assert_allclose(map_joy(m, cmd.axes, cmd.buttons), tw, atol=1e-13)


def test_inverse_reports_what_it_cannot_carry() -> None:
    tw = np.array([0.05, 0.0, 0.0, 0.0, 0.001, 0.0])
    cmd = invert_twist(M, tw)  # linear dominates: angular dropped
    assert cmd.dropped == pytest.approx(0.001)
    np.testing.assert_allclose(
        map_joy(M, cmd.axes, cmd.buttons), [0.05, 0, 0, 0, 0, 0], atol=1e-13
    )
    cmd = invert_twist(M, [5 * M.scale_linear[0], 0, 0, 0, 0, 0])  # 5x the stick's reach
    assert cmd.clipped == pytest.approx(5.0 - smooth_deadzone(1.0, 0.1))
    assert cmd.axes[1] == pytest.approx(1.0)
    with pytest.raises(ValueError, match='enable_button'):
        invert_twist(JoyMapping(enable_button=-1), [0.05, 0, 0, 0, 0, 0])
    released = invert_twist(M, [0.05, 0, 0, 0, 0, 0], enabled=False)
    assert not is_enabled(M, released.buttons) and not any(released.axes)


def test_gate_one_zero_on_release_then_silence() -> None:
    g = DeadmanGate(M, timeout=0.5)
    assert g.on_joy(0.0, *joy({1: 0.5})) is None  # never enabled: silent
    tw = g.on_joy(0.1, *joy({1: 0.5}, pressed=(4,)))
    assert tw[0] > 0
    np.testing.assert_array_equal(g.on_joy(0.2, *joy({1: 0.5})), np.zeros(6))
    assert g.on_joy(0.3, *joy({1: 0.5})) is None
    assert g.on_tick(5.0) is None


def test_gate_stale_joy_gives_one_zero() -> None:
    g = DeadmanGate(M, timeout=0.5)
    g.on_joy(0.0, *joy({1: 0.5}, pressed=(4,)))
    assert g.on_tick(0.4) is None
    np.testing.assert_array_equal(g.on_tick(0.6), np.zeros(6))
    assert g.stale
    assert g.on_tick(0.7) is None
    assert g.on_joy(0.8, *joy({1: 0.5}, pressed=(4,)))[0] > 0 and not g.stale


def test_params_file_mapping_equals_the_code_defaults() -> None:
    import yaml

    from raptor_description.paths import share_file
    from raptor_teleop.teleop_params import MAPPING_PARAMS

    raw = yaml.safe_load(share_file('raptor_teleop', 'config', 'teleop.yaml').read_text())
    flat: dict = {}
    for key, value in raw['/**']['ros__parameters'].items():
        if isinstance(value, dict):
            flat.update({f'{key}.{k}': v for k, v in value.items()})
        else:
            flat[key] = value
    assert flat == {name: default for name, default, *_ in MAPPING_PARAMS}


def test_jaw_buttons_map_to_open_close_and_need_distinct_buttons() -> None:
    assert jaw_command(M, joy(pressed=(M.jaw_open_button,))[1]) == 1.0
    assert jaw_command(M, joy(pressed=(M.jaw_close_button,))[1]) == -1.0
    assert jaw_command(M, joy(pressed=(M.jaw_open_button, M.jaw_close_button))[1]) == 0.0
    assert 'must differ' in JoyMapping(jaw_open_button=M.enable_button).problem()
    assert 'must differ' in JoyMapping(jaw_close_button=M.jaw_open_button).problem()
    assert JoyMapping(jaw_close_button=9).buttons_needed() == 10


def test_jaw_gate_moves_only_with_the_deadman_and_stops_once() -> None:
    g = JawGate(M, timeout=0.5)
    opening = joy(pressed=(M.enable_button, M.jaw_open_button))[1]
    assert g.on_joy(0.0, joy(pressed=(M.jaw_open_button,))[1]) is None  # no deadman: silence
    assert g.on_joy(0.1, opening) == 1.0 and g.on_joy(0.2, opening) == 1.0
    assert g.on_joy(0.3, joy(pressed=(M.jaw_open_button,))[1]) == 0.0  # deadman released
    assert g.on_joy(0.4, joy(pressed=(M.jaw_open_button,))[1]) is None
    assert g.on_joy(0.5, joy(pressed=(M.enable_button, M.jaw_close_button))[1]) == -1.0
    assert (
        g.on_tick(0.9) is None and g.on_tick(1.01) == 0.0 and g.on_tick(1.5) is None
    )  # stale: one stop


def test_with_jaw_holds_the_button_of_the_command() -> None:
    base = invert_twist(M, [0.1, 0, 0, 0, 0, 0])
    assert with_jaw(M, base, 0.0) == base
    opened = with_jaw(M, base, 1.0)
    assert opened.axes == base.axes and opened.buttons[M.jaw_open_button] == 1
    assert jaw_command(M, with_jaw(M, base, -1.0).buttons) == -1.0
    with pytest.raises(ValueError, match='no jaw open button'):
        with_jaw(JoyMapping(jaw_open_button=-1), base, 1.0)


def test_the_thesis_profile_opens_and_closes_the_jaw_once() -> None:
    profile = load_profile('thesis')
    g = gripper_commands(profile, 0.02)
    assert len(g) == int(round(profile.duration / 0.02)) + 1
    changes = [float(v) for i, v in enumerate(g) if i == 0 or v != g[i - 1]]
    assert changes == [0.0, 1.0, -1.0, 0.0]
    assert g[int(7.4 / 0.02)] == 0.0 and g[int(7.6 / 0.02)] == 1.0 and g[int(9.0 / 0.02)] == -1.0


def test_gripper_segments_are_checked() -> None:
    body = {'duration': 5.0, 'segments': [{'start': 0.0, 'end': 1.0, 'linear': [0.1, 0, 0]}]}
    with pytest.raises(ValueError, match=r'gripper\[0\]\.action: expected one of'):
        parse_profile('p', {**body, 'gripper': [{'start': 1, 'end': 2, 'action': 'squeeze'}]}, {})
    with pytest.raises(ValueError, match='overlap'):
        parse_profile(
            'p',
            {
                **body,
                'gripper': [
                    {'start': 1, 'end': 2, 'action': 'open'},
                    {'start': 1.5, 'end': 3, 'action': 'close'},
                ],
            },
            {},
        )
    with pytest.raises(ValueError, match='need 0 <= start < end <= duration'):
        parse_profile('p', {**body, 'gripper': [{'start': 4, 'end': 6, 'action': 'open'}]}, {})
    assert parse_profile('p', body, {}).gripper == ()


def test_stow_combo_asks_once_per_press_and_only_with_the_deadman() -> None:
    combo = StowCombo(M)
    both = (M.enable_button, *M.stow_buttons)
    assert not combo.on_joy(joy(pressed=M.stow_buttons)[1])  # no deadman
    assert combo.on_joy(joy(pressed=both)[1]) and not combo.on_joy(
        joy(pressed=both)[1]
    )  # once per press
    assert not combo.on_joy(
        joy(pressed=(M.enable_button, M.stow_buttons[0]))[1]
    )  # one of the two: released
    assert combo.on_joy(joy(pressed=both)[1])
    assert not StowCombo(JoyMapping(stow_buttons=(-1, -1))).on_joy(joy(pressed=both)[1])
    assert 'stow_buttons: two buttons' in JoyMapping(stow_buttons=(6, -1)).problem()
    assert 'must differ' in JoyMapping(stow_buttons=(6, 4)).problem()


def test_jog_mode_toggles_on_the_mode_button_and_cycles_the_joint_in_joint_mode() -> None:
    mode = JogMode(M)
    assert mode.mode == 'cartesian'
    assert (
        not mode.on_buttons(joy(pressed=(M.joint_select_button,))[1]) and mode.joint == 0
    )  # Cartesian: RB rotates
    assert mode.on_buttons(joy(pressed=(M.mode_button,))[1]) and mode.mode == 'joint'
    assert (
        not mode.on_buttons(joy(pressed=(M.mode_button,))[1]) and mode.mode == 'joint'
    )  # held: once
    select = joy(pressed=(M.joint_select_button,))[1]
    joints = []
    for buttons in (select, select, joy()[1], select):  # press, hold, release, press
        mode.on_buttons(buttons)
        joints.append(mode.joint)
    assert joints == [1, 1, 1, 2]
    assert mode.joint_name == 'raptor_joint3'
    assert mode.rate(joy({M.axis_jog: 1.0})[0]) == pytest.approx(
        M.scale_jog * smooth_deadzone(1.0, 0.1)
    )
    assert mode.rate(joy({M.axis_jog: 0.05})[0]) == 0.0  # dead zone
    mode.on_buttons(joy()[1])
    assert mode.on_buttons(joy(pressed=(M.mode_button,))[1]) and mode.mode == 'cartesian'
    assert (
        'may share only the rotation_button'
        in JoyMapping(joint_select_button=M.enable_button).problem()
    )
    assert 'must differ' in JoyMapping(mode_button=M.jaw_open_button).problem()


def test_jog_gate_sends_rates_while_enabled_and_one_zero_after() -> None:
    g = JogGate(timeout=0.5)
    assert g.on_joy(0.0, False, 0.3) is None
    assert g.on_joy(0.1, True, 0.3) == 0.3 and g.on_joy(0.2, True, -0.1) == -0.1
    assert g.on_joy(0.3, False, 0.3) == 0.0 and g.on_joy(0.4, False, 0.3) is None
    g.on_joy(0.5, True, 0.2)
    assert g.on_tick(0.9) is None and g.on_tick(1.1) == 0.0 and g.on_tick(1.2) is None
    g.on_joy(2.0, True, 0.2)
    assert g.stop() == 0.0 and g.stop() is None
