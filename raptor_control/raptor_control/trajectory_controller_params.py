"""trajectory_controller's parameters (declarations only, no rclpy).

The loop rate, the arbiter's and the jaw goal's settings, the trajectory checks;
`trajectory_controller_node` declares them on the node, `raptor_excitation` checks a profile at
their defaults, `param_docs` documents them.
"""

from __future__ import annotations

from raptor_control.arbiter import ArbiterConfig
from raptor_control.jaw_goal import JawGoalConfig
from raptor_description.config import load_config
from raptor_description.ros.params import loop_rate_spec, ParamSpec, setting_specs
from raptor_ik.keep_out import KEEP_OUT_FILE_SPEC

N = len(load_config().joints.names)

SPECS = (
    loop_rate_spec('rate', 'The loop rate [Hz]: joint_states and setpoints.'),
    *setting_specs(
        ArbiterConfig,
        (
            'teleop_timeout',
            'pose_timeout',
            'hold_period',
            'stop_deceleration',
            'handover_acceleration',
        ),
    ),
    ParamSpec(
        'acceleration_limit',
        20.0,
        'A trajectory whose points or path are faster to accelerate is refused [rad/s^2].',
        min=0.1,
        max=100.0,
    ),
    ParamSpec(
        'allow_partial_joints_goal',
        False,
        "JTC's: goals may name some joints only (the others hold).",
    ),
    ParamSpec(
        'path_tolerance',
        [0.0] * N,
        "JTC's constraints.<joint>.trajectory: position error allowed along the path [rad]; "
        '0 = not checked.',
        min=0.0,
        max=6.3,
    ),
    ParamSpec(
        'goal_tolerance',
        [0.0] * N,
        "JTC's constraints.<joint>.goal: position error allowed at the goal [rad]; 0 = not "
        'checked.',
        min=0.0,
        max=6.3,
    ),
    ParamSpec(
        'stopped_velocity_tolerance',
        0.01,
        "JTC's: speed error allowed at the goal [rad/s] (when joint_states carry velocities).",
        min=0.0,
        max=10.0,
    ),
    ParamSpec(
        'goal_time',
        0.0,
        "JTC's constraints.goal_time: the goal tolerance must hold this long after the end "
        '[s]; 0 = waited for indefinitely.',
        min=0.0,
        max=600.0,
    ),
    KEEP_OUT_FILE_SPEC,
    ParamSpec(
        'safety_margin',
        0.05,
        'A trajectory whose path comes closer to a keep-out volume (or a link to another) '
        'is refused [m].',
        min=0.0,
        max=1.0,
    ),
    *setting_specs(JawGoalConfig, ('tolerance',), prefix='jaw_'),
    *setting_specs(JawGoalConfig, ('allow_stalling',)),
)
