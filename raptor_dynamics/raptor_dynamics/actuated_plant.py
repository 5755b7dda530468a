"""The plant behind a node's `actuator` parameter (sim_plant, arm_emulator), pure.

`PlantConfig` holds how the arm is built (its settings are the nodes' parameters of the same
names, `arm_param_specs`); `build_plant` makes the arm of a PlantConfig with its payload
(plant_factory.make_plant), refusing what the nodes refuse; the node then drives it
the same way whatever the actuator: `hold` when commands are stale (valves closed on the hydraulic
arm, brakes on the others), `measured_effort` for joint_states, `hydraulic_status` for
/diagnostics. `payload_problem` refuses a payload beyond the arm's rated maximum lift.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
from typing import Callable

import numpy as np

from raptor_description.config import ArmConfig
from raptor_description.settings import check_settings, setting
from raptor_dynamics.hydraulic_arm import HydraulicArm
from raptor_dynamics.hydraulics import HydraulicPlant
from raptor_dynamics.model import RaptorModel
from raptor_dynamics.plant_factory import ACTUATORS, make_plant, Plant

#: [kg] Kraft's rated maximum lift of the Raptor (91 kg at full reach).
RATED_MAX_LIFT = 227.0
MPA = 1e-6  # [MPa per Pa]


def payload_problem(value: float) -> str | None:
    """Why a `payload` [kg] is refused, or None."""
    if not 0.0 <= value <= RATED_MAX_LIFT:
        return (
            f"payload: {value:g} kg is outside 0 .. {RATED_MAX_LIFT:g} kg (the arm's rated "
            'maximum lift)'
        )
    return None


@dataclass(frozen=True)
class PlantConfig:
    """How the simulated arm is built: actuator, step, its parameter file, gain, stops.

    ValueError naming the first setting outside its range.
    """

    actuator: str = setting(
        'ideal',
        'hydraulic = the hydraulic arm: effort_cmd (times actuator_gain) is the torque demand to '
        "the arm's torque servo, which drives the valves; joint_states effort is the torque of "
        'the measured chamber pressures, published on hydraulic_pressures; linear_valve = the '
        'static valve law of hydraulics.py, valve command = actuator_gain * effort_cmd / relief '
        'torque; ideal = effort_cmd (times actuator_gain) is the joint torque (a torque source).',
        choices=ACTUATORS,
    )
    integration_dt: float = setting(0.001, 'Plant integration step [s].', min=1e-5, max=0.01)
    hydraulics_file: str = setting(
        '',
        "The valves and actuators of actuator hydraulic or linear_valve; '' = the packaged file "
        '(raptor_dynamics config/hydraulics.yaml, config/linear_valve.yaml).',
    )
    actuator_gain: float = setting(
        1.0,
        'Applied torque = gain * effort_cmd + disturbance (an actuator that gives more or less '
        'than commanded, within +-50 %; thesis: 0.8).',
        min=0.5,
        max=1.5,
    )
    end_stops: bool = setting(True, 'Inelastic mechanical stops at the joint limits.')

    def __post_init__(self) -> None:
        check_settings(self)


def build_plant(
    config: PlantConfig,
    cfg: ArmConfig,
    overlay=None,
    payload: float = 0.0,
    disturbance: Callable[[float], np.ndarray] | None = None,
) -> Plant:
    """Return the arm of `cfg` (overlay, payload [kg] at the tool) as `config` builds it."""
    reason = payload_problem(payload)
    if reason:
        raise ValueError(reason)
    return make_plant(
        config.actuator,
        RaptorModel.from_config(cfg, overlay, payload=payload),
        config.integration_dt,
        config.end_stops,
        disturbance,
        config.hydraulics_file or None,
        config.actuator_gain,
    )


def plant_model(plant: Plant) -> RaptorModel:
    """Return the rigid-body model of the arm behind the plant."""
    return plant.plant.model if isinstance(plant, HydraulicPlant) else plant.model


def hold(plant: Plant, duration: float) -> None:
    """Hold the arm for `duration` [s]: valves closed on the hydraulic arm, brakes on otherwise."""
    if isinstance(plant, HydraulicArm):
        plant.advance_locked(duration)
    else:
        steps = int(round(duration / plant.dt))
        plant.reset(plant.q, None, t=plant.t + steps * plant.dt)  # linear valves: spools centred


def measured_effort(plant: Plant) -> np.ndarray:
    """Return the joint torque a user reads [N m]: the chamber pressures' on the hydraulic arm."""
    return plant.actuator_torque if isinstance(plant, HydraulicArm) else plant.applied_effort


def hydraulic_status(plant: Plant) -> dict[str, str]:
    """Return /diagnostics values of the actuator: the hydraulic arm's counts, the valves' hits."""
    if isinstance(plant, HydraulicPlant):
        return {'relief_hits': str(plant.valves.relief_hits)}
    if not isinstance(plant, HydraulicArm):
        return {}
    st = plant.stats
    return {
        'supply_pressure_mpa': f'{plant.supply_pressure * MPA:.3f}',
        'peak_pressures_mpa': json.dumps(np.round(st.peak_pressure * MPA, 3).tolist()),
        'relief_openings': json.dumps([int(k) for k in st.relief_openings]),
        'pump_saturated_s': f'{st.pump_saturated_time:.3f}',
    }
