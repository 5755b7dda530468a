"""The joystick mapping as flat teleop_twist_joy-style parameters (pure; shared by two nodes).

`joy_to_twist` and `joy_script` (output 'joy') declare the same names, so one
params file keeps the mapping and its inverse consistent.
"""

from __future__ import annotations

from typing import Any, Mapping

from raptor_teleop.joy_mapping import JoyMapping

LINEAR_KEYS = ('x', 'y', 'z')
ANGULAR_KEYS = ('roll', 'pitch', 'yaw')

_DEFAULT = JoyMapping()


def _specs() -> list[tuple[str, Any, str, float | None, float | None]]:
    out: list[tuple[str, Any, str, float | None, float | None]] = []
    for i, k in enumerate(LINEAR_KEYS):
        out.append(
            (
                f'axis_linear.{k}',
                _DEFAULT.axis_linear[i],
                f'Joy axis for linear {k} (-1 = unused); with rotation_button held it drives '
                f'angular {ANGULAR_KEYS[i]}.',
                -1,
                63,
            )
        )
    for i, k in enumerate(ANGULAR_KEYS):
        out.append(
            (
                f'axis_angular.{k}',
                _DEFAULT.axis_angular[i],
                f'Dedicated Joy axis for angular {k} (-1 = '
                'unused: rotation via rotation_button only).',
                -1,
                63,
            )
        )
    for group, keys, unit in (
        ('scale_linear', LINEAR_KEYS, 'm/s'),
        ('scale_angular', ANGULAR_KEYS, 'rad/s'),
    ):
        for suffix, what in (('', 'normal'), ('_turbo', 'turbo')):
            values = getattr(_DEFAULT, group + suffix)
            for i, k in enumerate(keys):
                out.append(
                    (
                        f'{group}{suffix}.{k}',
                        float(values[i]),
                        f'{what} scale for {k} [{unit} at full '
                        'deflection]; negative flips the axis.',
                        -10.0,
                        10.0,
                    )
                )
    out += [
        (
            'require_enable_button',
            _DEFAULT.require_enable_button,
            'Motion only while enable_button (deadman) or enable_turbo_button is held.',
            None,
            None,
        ),
        ('enable_button', _DEFAULT.enable_button, 'Deadman button (default 4 = LB).', -1, 63),
        (
            'enable_turbo_button',
            _DEFAULT.enable_turbo_button,
            'Turbo button: enables and selects the _turbo scales (default 0 = A; -1 = none).',
            -1,
            63,
        ),
        (
            'rotation_button',
            _DEFAULT.rotation_button,
            'While held, the axis_linear axes drive roll/pitch/yaw (default 5 = RB; -1 = none).',
            -1,
            63,
        ),
        (
            'jaw_open_button',
            _DEFAULT.jaw_open_button,
            'Held with the deadman: gripper_cmd +1, the jaw opens (default 1 = B; -1 = none).',
            -1,
            63,
        ),
        (
            'jaw_close_button',
            _DEFAULT.jaw_close_button,
            'Held with the deadman: gripper_cmd -1, the jaw closes (default 2 = X; -1 = none).',
            -1,
            63,
        ),
        (
            'stow_buttons',
            list(_DEFAULT.stow_buttons),
            'Two buttons pressed together with the deadman: pose_mover moves the arm to stow '
            '(default 6 7 = Back + Start; -1 -1 = none, which a pad with fewer than 8 buttons '
            'needs).',
            -1,
            63,
        ),
        (
            'mode_button',
            _DEFAULT.mode_button,
            'Toggles Cartesian rate mode and joint mode (default 3 = Y; -1 = Cartesian only).',
            -1,
            63,
        ),
        (
            'joint_select_button',
            _DEFAULT.joint_select_button,
            'Joint mode: selects the next joint (default 5 = RB, the rotation button; -1 = none).',
            -1,
            63,
        ),
        (
            'axis_jog',
            _DEFAULT.axis_jog,
            'Joint mode: the axis that drives the selected joint (default 1, left stick up/down).',
            -1,
            63,
        ),
        (
            'scale_jog',
            _DEFAULT.scale_jog,
            'Joint mode: the joint rate at full deflection [rad/s] (dls_ik '
            'limits it to the joint velocity limits).',
            -10.0,
            10.0,
        ),
        (
            'deadzone',
            _DEFAULT.deadzone,
            'Smooth dead zone threshold on normalized axes (thesis 7.15: 10 of 100 = 0.1).',
            0.0,
            0.95,
        ),
    ]
    return out


#: (name, default, description, min, max) of every mapping parameter (ParamSpec's field order).
MAPPING_PARAMS = tuple(_specs())


def mapping_from_values(values: Mapping[str, Any]) -> JoyMapping:
    """Build the JoyMapping from parameter values keyed by the names in MAPPING_PARAMS."""

    def triple(group: str, keys: tuple[str, str, str], cast: type) -> tuple:
        return tuple(cast(values[f'{group}.{k}']) for k in keys)

    return JoyMapping(
        axis_linear=triple('axis_linear', LINEAR_KEYS, int),
        axis_angular=triple('axis_angular', ANGULAR_KEYS, int),
        scale_linear=triple('scale_linear', LINEAR_KEYS, float),
        scale_linear_turbo=triple('scale_linear_turbo', LINEAR_KEYS, float),
        scale_angular=triple('scale_angular', ANGULAR_KEYS, float),
        scale_angular_turbo=triple('scale_angular_turbo', ANGULAR_KEYS, float),
        require_enable_button=bool(values['require_enable_button']),
        enable_button=int(values['enable_button']),
        enable_turbo_button=int(values['enable_turbo_button']),
        rotation_button=int(values['rotation_button']),
        deadzone=float(values['deadzone']),
        jaw_open_button=int(values['jaw_open_button']),
        jaw_close_button=int(values['jaw_close_button']),
        stow_buttons=tuple(int(b) for b in values['stow_buttons']),
        mode_button=int(values['mode_button']),
        joint_select_button=int(values['joint_select_button']),
        axis_jog=int(values['axis_jog']),
        scale_jog=float(values['scale_jog']),
    )


def mapping_problem(values: Mapping[str, Any]) -> str | None:
    """Cross-check for Params: why these values make no usable mapping, or None."""
    return mapping_from_values(values).problem()
