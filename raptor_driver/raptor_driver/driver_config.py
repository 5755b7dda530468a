"""The topside driver's settings (`DriverConfig`) and their check at a line rate (pure).

DriverConfig's settings (`settings.setting`) are rs485_driver's parameters of the same names
(`ros.params.setting_specs`): default, unit, range and description are written here once, and
`check_timing` refuses what the node refuses. The limits default to the arm's (raptor.yaml).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from raptor_description.config import load_config, N_JOINTS
from raptor_description.joint_trajectory import Limits, Rules
from raptor_description.settings import check_settings, setting
from raptor_driver.codec import FrameCodec
from raptor_driver.transport import wire_time

#: The packaged arm (raptor.yaml): the limits DriverConfig defaults to.
_ARM = load_config()
#: Frame spec fields of the jaw: its rate command (-1 close .. +1 open) and its opening [m].
JAW_RATE, JAW_OPENING = 'jaw_rate', 'jaw_opening'


@dataclass(frozen=True)
class DriverConfig:
    """Timing [s], effort limits [N m], plausible position range [rad] (defaults: raptor.yaml).

    command_mode 'effort' | 'position' (joint_position_command frames), setpoints refused outside
    setpoint_lower/upper [rad] or with a speed beyond velocity_limit [rad/s] (one point, joints
    `joint_names` picked by name: `setpoint_rules`); a gripper_cmd older
    than gripper_timeout [s] sends 0; telemetry with a jaw opening outside jaw_lower/upper [m] is
    implausible.
    """

    cycle_period: float = 0.01
    response_timeout: float = setting(
        0.008, 'Wait for the telemetry answer after a request [s].', min=1e-4, max=0.5
    )
    turnaround: float = setting(
        0.0005, 'Quiet line after an exchange before the next request [s].', min=0.0, max=0.1
    )
    link_timeout: float = setting(
        0.1, 'No valid answer for this long = link lost, disarm [s].', min=0.005, max=0.5
    )
    command_timeout: float = setting(
        0.1, 'An effort_cmd older than this is not sent (hold) [s].', min=0.001, max=0.5
    )
    effort_limit: tuple[float, ...] = tuple(_ARM.joints.effort)
    position_lower: tuple[float, ...] = tuple(_ARM.joints.position_lower)
    position_upper: tuple[float, ...] = tuple(_ARM.joints.position_upper)
    command_mode: str = setting(
        'effort',
        'effort: effort_cmd -> joint_command frames; position: joint_setpoint -> '
        'joint_position_command frames (the arm servos its joints; stale setpoint = '
        'the position measured then), refused beyond the joint limits.',
        choices=('effort', 'position'),
    )
    setpoint_lower: tuple[float, ...] = tuple(_ARM.joints.position_lower)
    setpoint_upper: tuple[float, ...] = tuple(_ARM.joints.position_upper)
    velocity_limit: tuple[float, ...] = tuple(_ARM.joints.velocity)
    gripper_timeout: float = setting(
        0.2,
        'No valid gripper_cmd for this long -> jaw rate 0 sent (stop) [s].',
        min=0.001,
        max=0.5,
    )
    jaw_lower: float = _ARM.jaw.position_lower
    jaw_upper: float = _ARM.jaw.position_upper
    joint_names: tuple[str, ...] = tuple(_ARM.joints.names)


def setpoint_rules(cfg: DriverConfig) -> Rules:
    """How position mode accepts a joint_setpoint (raptor_description.joint_trajectory).

    One point, the arm's joints picked by name (others, e.g. the jaw, ignored), a moving end
    allowed (a rate stream), positions and velocities within the setpoint limits; no bound on the
    accelerations, which the position command does not carry.
    """
    limits = Limits(
        np.array(cfg.setpoint_lower, float),
        np.array(cfg.setpoint_upper, float),
        np.array(cfg.velocity_limit, float),
        math.inf,
    )
    return Rules(
        cfg.joint_names, limits, unknown_joints='ignore', allow_moving_end=True, one_point=True
    )


def check_timing(cfg: DriverConfig, codec: FrameCodec, baud: int) -> str | None:
    """Reason the config cannot work at `baud` (None if it can).

    A setting out of its range, or timing the line cannot carry.
    """
    spec = codec.spec
    try:
        check_settings(cfg)
    except ValueError as exc:
        return str(exc)
    command = 'joint_position_command' if cfg.command_mode == 'position' else 'joint_command'
    if command not in spec.messages:
        return (
            f'the frame spec has no {command} message (needed by command_mode {cfg.command_mode})'
        )
    for message, name in ((command, JAW_RATE), ('joint_telemetry', JAW_OPENING)):
        if name not in {f.name for f in spec.messages[message].fields}:
            return f"the frame spec's {message} has no {name} field (the jaw)"
    exchange = wire_time(spec.frame_len(command) + spec.frame_len('joint_telemetry'), baud)
    if cfg.response_timeout < exchange:
        return (
            f'response_timeout {cfg.response_timeout * 1e3:.2f} ms is shorter than one command + '
            f'telemetry exchange on the wire ({exchange * 1e3:.2f} ms at {baud} baud)'
        )
    if cfg.cycle_period < exchange + cfg.turnaround:
        return (
            f'cycle period {cfg.cycle_period * 1e3:.2f} ms is shorter than the exchange '
            f'({exchange * 1e3:.2f} ms at {baud} baud) plus turnaround'
        )
    if cfg.link_timeout <= cfg.cycle_period:
        return 'link_timeout must be longer than one cycle'
    if len(cfg.effort_limit) != N_JOINTS or not all(
        math.isfinite(x) and x > 0 for x in cfg.effort_limit
    ):
        return 'effort_limit needs 6 finite values > 0'
    return _fits_frame(cfg, spec)


def _fits_frame(cfg: DriverConfig, spec) -> str | None:
    """Reason a value the driver may send would not fit its frame field (None if all fit)."""
    bounds = (
        ('joint_command', 'effort', cfg.effort_limit, 'effort_limit'),
        ('joint_position_command', 'position', cfg.setpoint_lower, 'the joint limits'),
        ('joint_position_command', 'position', cfg.setpoint_upper, 'the joint limits'),
        ('joint_position_command', 'velocity', cfg.velocity_limit, 'the velocity limits'),
    )
    for message, name, values, what in bounds:
        if message not in spec.messages:
            continue
        f = spec.messages[message].field(name)
        top = min(-f.raw_min, f.raw_max) * f.scale
        if any(abs(v) > top for v in values):
            return (
                f"{what} {list(values)} beyond the frame spec's {message}.{name} range +-{top:g}"
            )
    return None
