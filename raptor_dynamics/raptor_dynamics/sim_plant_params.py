"""sim_plant's parameters (declarations only, no rclpy).

`sim_plant_node` declares them on the node, `param_docs` documents them.
"""

from __future__ import annotations

from typing import Any, Mapping

from raptor_description.config import load_config
from raptor_description.ros.params import loop_rate_spec, ParamSpec
from raptor_dynamics.arm_param_specs import arm_specs, INITIAL_CONFIGURATION, MODEL_FILE, PAYLOAD
from raptor_dynamics.plant_factory import actuator_file_problem

CFG = load_config()


def cross_check(v: Mapping[str, Any]) -> str | None:
    dt = v['integration_dt']
    ratio = v['control_period'] / dt
    if abs(ratio - round(ratio)) > 1e-6:
        return f'control_period {v["control_period"]} is not a multiple of integration_dt {dt}'
    if v['publish_rate'] * dt > 1.0 + 1e-9:
        return f'publish_rate {v["publish_rate"]} Hz is above the integration rate {1.0 / dt} Hz'
    return actuator_file_problem(v['actuator'], v['hydraulics_file'])


SPECS = [
    loop_rate_spec('publish_rate', 'joint_states rate in realtime mode [Hz].'),
    *arm_specs(('integration_dt',)),
    ParamSpec(
        'clock_mode',
        'realtime',
        'Wall-clock or lock-step simulation.',
        choices=('realtime', 'lockstep'),
        read_only=True,
    ),
    ParamSpec(
        'control_period',
        0.01,
        'Lock-step: plant time advanced per effort_cmd [s].',
        min=1e-5,
        max=1.0,
        read_only=True,
    ),
    ParamSpec(
        'watchdog_timeout',
        0.1,
        'No valid effort_cmd for this long -> stale_action [s].',
        min=1e-3,
        max=0.5,
    ),
    ParamSpec(
        'gripper_timeout',
        0.2,
        'No valid gripper_cmd for this long -> the jaw stops [s].',
        min=1e-3,
        max=0.5,
    ),
    INITIAL_CONFIGURATION,
    *arm_specs(('actuator_gain',)),
    ParamSpec(
        'disturbance_amplitude',
        0.0,
        'Disturbance amplitude on every joint [N m] (thesis: 0.1; at most 100, below the '
        "wrist's 135 N m stall torque).",
        min=-100.0,
        max=100.0,
    ),
    ParamSpec(
        'disturbance_frequency', 1.0, 'Disturbance angular frequency [rad/s].', min=0.0, max=1e4
    ),
    *arm_specs(('end_stops',)),
    ParamSpec(
        'stale_action',
        'brake',
        'Realtime, no valid effort_cmd (none yet, or none for watchdog_timeout): brake = the arm '
        'held (the hydraulic arm closes its valves, a hydraulic lock; the others put brakes on), '
        'so that it neither falls while the controller starts nor when its commands stall; '
        'zero_effort = zero torque demand, the arm moves under gravity (the torque-plant view).',
        choices=('brake', 'zero_effort'),
    ),
    ParamSpec(
        'lockstep_wait_for_subscribers',
        0,
        'Lock-step: the t = 0 state is held back until '
        'joint_states has this many matched subscriptions (e.g. controller + recorder), so that '
        'none of them misses the start of the run; 0: no wait.',
        min=0,
        max=100,
        read_only=True,
    ),
    ParamSpec(
        'lockstep_max_speed',
        0.0,
        'Lock-step: sim time runs at most this many times faster than wall time (the plant '
        'waits before it publishes the next state), for listeners slower than the pair; '
        '0: as fast as the pair answers.',
        min=0.0,
        max=1000.0,
        read_only=True,
    ),
    ParamSpec(
        'underwater',
        False,
        'Buoyancy and quadratic drag (raptor.yaml water section).',
        read_only=True,
    ),
    *arm_specs(('actuator', 'hydraulics_file')),
    PAYLOAD,
    ParamSpec(
        'pressures_every',
        1,
        'actuator hydraulic: publish hydraulic_pressures with every N-th joint_states (each '
        'message costs CPU in the plant and in every subscriber, the recorder among them).',
        min=1,
        max=100000,
        read_only=True,
    ),
    MODEL_FILE,
]
