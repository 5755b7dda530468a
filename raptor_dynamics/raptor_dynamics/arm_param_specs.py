"""Node parameters of the simulated arm that sim_plant and arm_emulator share (ParamSpec).

The plant's settings are `PlantConfig`'s (`arm_specs`); the start pose, the model file and the
payload are declared here once.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from raptor_description.config import load_config
from raptor_description.ros.params import ParamSpec, setting_specs
from raptor_dynamics.actuated_plant import payload_problem, PlantConfig, RATED_MAX_LIFT
from raptor_dynamics.overlay import model_file_problem

_CFG = load_config()


def within_limits(q: Any) -> str | None:
    """Why a start pose [rad] is refused: joints outside raptor.yaml's limits, or None."""
    lo, hi = _CFG.joints.position_lower, _CFG.joints.position_upper
    bad = [i for i, v in enumerate(q) if not lo[i] <= v <= hi[i]]
    return f'initial_configuration: joints {bad} outside the joint limits' if bad else None


def arm_specs(
    names: tuple[str, ...], actuator: str = 'ideal', actuator_description: str = ''
) -> tuple[ParamSpec, ...]:
    """Return PlantConfig's settings `names` as read-only parameters.

    `actuator`: the node's default actuator; `actuator_description`: what the actuator means
    to this node ('' = PlantConfig's).
    """
    specs = setting_specs(PlantConfig(actuator=actuator), names, read_only=names)
    return tuple(
        replace(s, description=actuator_description)
        if s.name == 'actuator' and actuator_description
        else s
        for s in specs
    )


INITIAL_CONFIGURATION = ParamSpec(
    'initial_configuration',
    list(_CFG.initial_configuration),
    'Initial joint angles [rad], within the joint limits.',
    check=within_limits,
    read_only=True,
)
MODEL_FILE = ParamSpec(
    'model_file',
    '',
    "The simulated ('true') arm: an identified overlay (raptor_identify) applied to "
    "raptor.yaml, or a whole arm YAML; '' = raptor.yaml.",
    check=model_file_problem,
    read_only=True,
)
PAYLOAD = ParamSpec(
    'payload',
    0.0,
    f'A point mass at the tool [kg], 0 .. {RATED_MAX_LIFT:g} (the rated maximum lift).',
    check=payload_problem,
    read_only=True,
)
