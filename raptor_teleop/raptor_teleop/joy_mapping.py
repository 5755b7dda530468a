"""Joy (axes, buttons) -> twist mapping, its exact inverse, and the deadman gate (pure core).

Semantics follow teleop_twist_joy plus the thesis' rotation button:
- Enabled while `enable_button` is held, or always when `require_enable_button` is
  false; `enable_turbo_button` held also enables and selects the `_turbo` scales.
- Normal: linear[i] = scale_linear[i] * dz(axes[axis_linear[i]]);
  angular[i] = scale_angular[i] * dz(axes[axis_angular[i]]) for mapped angular axes.
- `rotation_button` held: the `axis_linear` axes drive angular[i] with the angular
  scales and linear is zero (thesis 7.5); dedicated angular axes are ignored then.
- dz is the smooth dead zone (7.15) with threshold `deadzone`. Axis or button -1 = unused.
- The jaw: `jaw_open_button` held gives gripper_cmd +1, `jaw_close_button` -1 (both or neither: 0),
  only while enabled (`JawGate`: one 0 on release, then silence).
- `stow_buttons` (two) pressed together while enabled ask pose_mover for stow, once per press
  (`StowCombo`).
- Joint mode (`JogMode`): `mode_button` toggles between Cartesian rate mode and joint mode; in
  joint mode `joint_select_button` (by default the rotation button, which has no use there)
  cycles the selected joint and `axis_jog` drives it at `scale_jog` * dz(axis) rad/s (`JogGate`:
  while enabled, one 0 on release or stale input).
Twist order: linear x, y, z [m/s], angular x, y, z (roll, pitch, yaw) [rad/s].
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Sequence

import numpy as np

from raptor_teleop.deadzone import inverse_smooth_deadzone, smooth_deadzone

Triple = tuple[float, float, float]
IndexTriple = tuple[int, int, int]


@dataclass(frozen=True)
class JoyMapping:
    """Axis/button indices and scales. Defaults: Logitech F310 in XInput mode (Linux xpad).

    xpad axes: 0 left stick X, 1 left stick Y, 2 LT, 3 right stick X, 4 right stick Y,
    5 RT, 6 d-pad X, 7 d-pad Y; buttons: 0 A, 1 B, 2 X, 3 Y, 4 LB, 5 RB, 6 Back,
    7 Start, 8 Logitech, 9 left stick press, 10 right stick press. With joy_reader's
    (and ROS joy's) sign convention, stick up and stick left read +1.
    Defaults: left stick up/left -> +x/+y, right stick up -> +z, LB = deadman,
    RB = rotation (same sticks -> roll/pitch/yaw), A = turbo, B = open the jaw, X = close it.
    """

    axis_linear: IndexTriple = (1, 0, 4)
    axis_angular: IndexTriple = (-1, -1, -1)
    scale_linear: Triple = (0.2, 0.2, 0.2)
    scale_linear_turbo: Triple = (0.4, 0.4, 0.4)
    scale_angular: Triple = (0.3, 0.3, 0.3)
    scale_angular_turbo: Triple = (0.6, 0.6, 0.6)
    require_enable_button: bool = True
    enable_button: int = 4
    enable_turbo_button: int = 0
    rotation_button: int = 5
    deadzone: float = 0.1
    jaw_open_button: int = 1
    jaw_close_button: int = 2
    stow_buttons: tuple[int, int] = (6, 7)
    mode_button: int = 3
    joint_select_button: int = 5
    axis_jog: int = 1
    scale_jog: float = 0.5

    def problem(self) -> str | None:
        """Why this mapping is unusable (duplicate indices, bad scales), or None."""
        if not 0.0 <= self.deadzone < 1.0:
            return f'deadzone must be in [0, 1), got {self.deadzone}'
        for name in ('scale_linear', 'scale_linear_turbo', 'scale_angular', 'scale_angular_turbo'):
            if not all(math.isfinite(v) for v in getattr(self, name)):
                return f'{name} must be finite'
        axes = [a for a in (*self.axis_linear, *self.axis_angular) if a >= 0]
        if len(axes) != len(set(axes)):
            return (
                'an axis is mapped twice: axis_linear '
                f'{self.axis_linear}, axis_angular {self.axis_angular}'
            )
        if any(a < -1 for a in (*self.axis_linear, *self.axis_angular)):
            return 'axis indices must be >= -1 (-1 = unused)'
        buttons = [
            b
            for b in (
                self.enable_button,
                self.enable_turbo_button,
                self.rotation_button,
                self.jaw_open_button,
                self.jaw_close_button,
                *self.stow_buttons,
                self.mode_button,
            )
            if b >= 0
        ]
        if len(buttons) != len(set(buttons)):
            return (
                'enable_button, enable_turbo_button, rotation_button, jaw_open_button, '
                'jaw_close_button, stow_buttons and mode_button must differ'
            )
        if self.joint_select_button >= 0 and self.joint_select_button in set(buttons) - {
            self.rotation_button
        }:
            return 'joint_select_button may share only the rotation_button (unused in joint mode)'
        if not math.isfinite(self.scale_jog) or self.axis_jog < -1:
            return (
                'scale_jog must be finite and axis_jog >= '
                f'-1, got {self.scale_jog}, {self.axis_jog}'
            )
        if len(self.stow_buttons) != 2 or (min(self.stow_buttons) < 0 <= max(self.stow_buttons)):
            return f'stow_buttons: two buttons, or -1 -1 for none; got {list(self.stow_buttons)}'
        if self.require_enable_button and self.enable_button < 0 and self.enable_turbo_button < 0:
            return 'require_enable_button needs enable_button or enable_turbo_button'
        return None

    def axes_needed(self) -> int:
        """Length an axes array must have for this mapping."""
        return max((*self.axis_linear, *self.axis_angular, self.axis_jog)) + 1

    def buttons_needed(self) -> int:
        """Length a buttons array must have for this mapping."""
        used = [
            self.enable_turbo_button,
            self.rotation_button,
            self.jaw_open_button,
            self.jaw_close_button,
            *self.stow_buttons,
            self.mode_button,
            self.joint_select_button,
        ]
        if self.require_enable_button:
            used.append(self.enable_button)
        return max(used) + 1


def _pressed(buttons: Sequence[int], index: int) -> bool:
    return 0 <= index < len(buttons) and bool(buttons[index])


def joy_problem(m: JoyMapping, axes: Sequence[float], buttons: Sequence[int]) -> str | None:
    """Why a Joy message cannot be mapped (too short, non-finite), or None."""
    if len(axes) < m.axes_needed():
        return f'joy has {len(axes)} axes, the mapping needs {m.axes_needed()}'
    if len(buttons) < m.buttons_needed():
        return f'joy has {len(buttons)} buttons, the mapping needs {m.buttons_needed()}'
    if not all(math.isfinite(a) for a in axes):
        return 'joy axes hold NaN or infinity'
    return None


def is_enabled(m: JoyMapping, buttons: Sequence[int]) -> bool:
    """Deadman state: motion allowed."""
    return (
        not m.require_enable_button
        or _pressed(buttons, m.enable_button)
        or _pressed(buttons, m.enable_turbo_button)
    )


def map_joy(m: JoyMapping, axes: Sequence[float], buttons: Sequence[int]) -> np.ndarray:
    """Twist [6] for a valid Joy (check with joy_problem first); ignores the deadman."""
    turbo = _pressed(buttons, m.enable_turbo_button)
    lin_scale = np.asarray(m.scale_linear_turbo if turbo else m.scale_linear)
    ang_scale = np.asarray(m.scale_angular_turbo if turbo else m.scale_angular)

    def read(indices: IndexTriple) -> np.ndarray:
        raw = np.array([axes[i] if i >= 0 else 0.0 for i in indices])
        return smooth_deadzone(np.clip(raw, -1.0, 1.0), m.deadzone)

    twist = np.zeros(6)
    if _pressed(buttons, m.rotation_button):
        twist[3:] = ang_scale * read(m.axis_linear)
    else:
        twist[:3] = lin_scale * read(m.axis_linear)
        twist[3:] = ang_scale * read(m.axis_angular)
    return twist


@dataclass(frozen=True)
class JoyCommand:
    """A Joy message that maps to a twist: axes [-1..1], buttons 0/1, what it could not carry."""

    axes: tuple[float, ...]
    buttons: tuple[int, ...]
    dropped: float = 0.0  # largest twist component (m/s or rad/s) left out
    clipped: float = 0.0  # largest excess over the reachable stick range (normalized)


def invert_twist(m: JoyMapping, twist: Sequence[float], enabled: bool = True) -> JoyCommand:
    """Return the Joy that map_joy turns into `twist` (normal scales, deadman held when enabled).

    Exact for every twist the mapping can express. With no dedicated angular axes a
    twist with both linear and angular parts is not expressible: the part with the
    larger normalized size is kept (rotation button held for angular), the other
    is reported in `dropped`. Stick demands beyond full deflection are clipped.
    Raises ValueError for a deadman mapping without an enable_button (turbo only).
    """
    if m.require_enable_button and m.enable_button < 0:
        raise ValueError('invert_twist needs enable_button >= 0 when require_enable_button is set')
    tw = np.asarray(twist, dtype=float)
    axes = [0.0] * m.axes_needed()
    buttons = [0] * m.buttons_needed()
    if not enabled:
        return JoyCommand(tuple(axes), tuple(buttons))
    if m.require_enable_button:
        buttons[m.enable_button] = 1
    lin_scale, ang_scale = np.asarray(m.scale_linear), np.asarray(m.scale_angular)
    lin_need, ang_need = _normalized(tw[:3], lin_scale), _normalized(tw[3:], ang_scale)
    dropped = 0.0
    targets: list[tuple[IndexTriple, np.ndarray]]
    if all(a >= 0 for a in m.axis_angular) or not np.any(tw[3:]):
        targets = [(m.axis_linear, lin_need), (m.axis_angular, ang_need)]
    elif m.rotation_button >= 0 and (np.abs(ang_need).max() > np.abs(lin_need).max()):
        buttons[m.rotation_button] = 1
        targets = [(m.axis_linear, ang_need)]
        dropped = float(np.abs(tw[:3]).max())
    else:
        targets = [(m.axis_linear, lin_need), (m.axis_angular, ang_need)]
        lost = [abs(tw[3 + i]) for i, a in enumerate(m.axis_angular) if a < 0]
        dropped = float(max(lost, default=0.0))
    reach = float(smooth_deadzone(1.0, m.deadzone))
    clipped = 0.0
    for indices, need in targets:
        used = [i for i, a in enumerate(indices) if a >= 0 and need[i] != 0.0]
        if not used:
            continue
        clipped = max(clipped, float(np.max(np.abs(need[used]))) - reach)
        values = inverse_smooth_deadzone(np.clip(need[used], -reach, reach), m.deadzone)
        for i, v in zip(used, values):
            axes[indices[i]] = float(v)
    return JoyCommand(tuple(axes), tuple(buttons), dropped, max(clipped, 0.0))


def _normalized(values: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Return values / scale, 0 where the value is 0 (a zero scale carries no nonzero value)."""
    out = np.zeros(3)
    for i, (v, s) in enumerate(zip(values, scale)):
        if v != 0.0:
            out[i] = v / s if s != 0.0 else math.copysign(math.inf, v)
    return out


@dataclass
class DeadmanGate:
    """Which Joy messages become twists: teleop_twist_joy's deadman plus a staleness timeout.

    Times `now` [s] are passed in. While enabled every valid Joy gives its twist;
    on release (or when no valid Joy arrived for `timeout` s) exactly one zero
    twist is sent, then nothing until the next enabled Joy.
    """

    mapping: JoyMapping = field(default_factory=JoyMapping)
    timeout: float = 0.5
    active: bool = False
    last_joy: float | None = None
    stale: bool = False

    def on_joy(
        self, now: float, axes: Sequence[float], buttons: Sequence[int]
    ) -> np.ndarray | None:
        """Twist to publish for a valid Joy received at `now`, or None (silence)."""
        self.last_joy = now
        self.stale = False
        if is_enabled(self.mapping, buttons):
            self.active = True
            return map_joy(self.mapping, axes, buttons)
        if self.active:
            self.active = False
            return np.zeros(6)
        return None

    def on_tick(self, now: float) -> np.ndarray | None:
        """Return a zero twist when the Joy input went stale while active, else None."""
        if self.active and self.last_joy is not None and now - self.last_joy > self.timeout:
            self.active = False
            self.stale = True
            return np.zeros(6)
        return None


def jaw_command(m: JoyMapping, buttons: Sequence[int]) -> float:
    """Return the gripper_cmd of the jaw buttons (ignores the deadman).

    +1 open, -1 close, 0 neither or both.
    """
    return float(_pressed(buttons, m.jaw_open_button)) - float(
        _pressed(buttons, m.jaw_close_button)
    )


def with_jaw(m: JoyMapping, joy: JoyCommand, command: float) -> JoyCommand:
    """`joy` with the jaw button of `command` (+1 open, -1 close, 0 none) held."""
    if command == 0.0:
        return joy
    button = m.jaw_open_button if command > 0 else m.jaw_close_button
    if button < 0:
        raise ValueError(f'the mapping has no jaw {"open" if command > 0 else "close"} button')
    buttons = list(joy.buttons)
    buttons[button] = 1
    return JoyCommand(joy.axes, tuple(buttons), joy.dropped, joy.clipped)


@dataclass
class JawGate:
    """Which Joy messages become gripper_cmd: the jaw buttons, only while the deadman is held.

    While enabled and a jaw button is held every valid Joy gives its command (+1 or -1); when the
    buttons or the deadman are released, or no valid Joy arrived for `timeout` s, exactly one 0,
    then nothing until a jaw button is held again.
    """

    mapping: JoyMapping = field(default_factory=JoyMapping)
    timeout: float = 0.5
    active: bool = False
    last_joy: float | None = None

    def on_joy(self, now: float, buttons: Sequence[int]) -> float | None:
        """gripper_cmd to publish for a valid Joy received at `now`, or None (silence)."""
        self.last_joy = now
        command = jaw_command(self.mapping, buttons) if is_enabled(self.mapping, buttons) else 0.0
        if command != 0.0:
            self.active = True
            return command
        if self.active:
            self.active = False
            return 0.0
        return None

    def on_tick(self, now: float) -> float | None:
        """0 when the Joy input went stale while the jaw moved, else None."""
        if self.active and self.last_joy is not None and now - self.last_joy > self.timeout:
            self.active = False
            return 0.0
        return None


@dataclass
class StowCombo:
    """The stow request: both `stow_buttons` pressed while enabled, once per press (an edge)."""

    mapping: JoyMapping = field(default_factory=JoyMapping)
    held: bool = False

    def on_joy(self, buttons: Sequence[int]) -> bool:
        """Whether this valid Joy asks for stow."""
        m = self.mapping
        combo = (
            min(m.stow_buttons) >= 0
            and is_enabled(m, buttons)
            and all(_pressed(buttons, b) for b in m.stow_buttons)
        )
        request = combo and not self.held
        self.held = combo
        return request


@dataclass
class JogMode:
    """Cartesian or joint mode and the selected joint (index into `joint_names`), from buttons."""

    mapping: JoyMapping = field(default_factory=JoyMapping)
    joint_names: tuple[str, ...] = tuple(f'raptor_joint{i}' for i in range(1, 7))
    joint_mode: bool = False
    joint: int = 0
    _held: tuple[bool, bool] = (False, False)

    @property
    def mode(self) -> str:
        """'joint' or 'cartesian'."""
        return 'joint' if self.joint_mode else 'cartesian'

    @property
    def joint_name(self) -> str:
        """The selected joint."""
        return self.joint_names[self.joint]

    def on_buttons(self, buttons: Sequence[int]) -> bool:
        """Apply the mode and select presses (rising edges) of a valid Joy.

        Return whether the mode changed.
        """
        m = self.mapping
        pressed = (_pressed(buttons, m.mode_button), _pressed(buttons, m.joint_select_button))
        toggled = pressed[0] and not self._held[0]
        if toggled:
            self.joint_mode = not self.joint_mode
        elif self.joint_mode and pressed[1] and not self._held[1]:
            self.joint = (self.joint + 1) % len(self.joint_names)
        self._held = pressed
        return toggled

    def rate(self, axes: Sequence[float]) -> float:
        """Return the selected joint's rate [rad/s] for a valid Joy (ignores the deadman)."""
        m = self.mapping
        if m.axis_jog < 0:
            return 0.0
        return float(
            m.scale_jog * smooth_deadzone(float(np.clip(axes[m.axis_jog], -1.0, 1.0)), m.deadzone)
        )


@dataclass
class JogGate:
    """Which Joy messages become joint_jog.

    Every valid enabled one in joint mode; exactly one 0 on release, on leaving joint mode or when
    no valid Joy arrived for `timeout` s; then silence.
    """

    timeout: float = 0.5
    active: bool = False
    last_joy: float | None = None

    def on_joy(self, now: float, enabled: bool, rate: float) -> float | None:
        """Return the rate to publish for a valid Joy in joint mode at `now`, or None."""
        self.last_joy = now
        if enabled:
            self.active = True
            return rate
        return self.stop()

    def stop(self) -> float | None:
        """0 when jogging (then silence), else None."""
        if self.active:
            self.active = False
            return 0.0
        return None

    def on_tick(self, now: float) -> float | None:
        """0 when the Joy input went stale while jogging, else None."""
        if self.active and self.last_joy is not None and now - self.last_joy > self.timeout:
            return self.stop()
        return None
