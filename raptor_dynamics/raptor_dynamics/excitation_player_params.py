"""excitation_player's parameters (declarations only, no rclpy).

`excitation_player_node` declares them on the node; `raptor_excitation` checks a profile at their
defaults; `param_docs` documents them.
"""

from __future__ import annotations

from raptor_description.ros.params import ParamSpec
from raptor_dynamics.excitation import default_excitation_path, load_trajectory


def _trajectory_problem(value: str) -> str | None:
    try:
        load_trajectory(value or default_excitation_path())
    except (OSError, ValueError) as exc:
        return f'trajectory_file: {exc}'
    return None


SPECS = [
    ParamSpec(
        'trajectory_file',
        '',
        "Excitation YAML (raptor_excitation); '' = the packaged config/excitation.yaml.",
        check=_trajectory_problem,
        read_only=True,
    ),
    ParamSpec('periods', 3, 'Periods to play.', min=1, max=1000, read_only=True),
    ParamSpec(
        'start_delay',
        1.0,
        'Wait this long [s] after the first joint state.',
        min=0.0,
        max=3600.0,
        read_only=True,
    ),
    ParamSpec(
        'approach_time',
        4.0,
        'Quintic move to the start of the trajectory [s].',
        min=0.5,
        max=60.0,
        read_only=True,
    ),
    ParamSpec(
        'publish_period',
        0.1,
        'The timer that waits for the start and the end [s].',
        min=0.01,
        max=1.0,
        read_only=True,
    ),
    ParamSpec(
        'point_period',
        0.01,
        'Spacing of the points [s] (the loop period).',
        min=0.001,
        max=0.1,
        read_only=True,
    ),
    ParamSpec(
        'server_timeout',
        30.0,
        'No follow_joint_trajectory action server or hold (or no answer to the goal) this long '
        'after the first joint state: the run fails [s].',
        min=1.0,
        max=600.0,
        read_only=True,
    ),
]
