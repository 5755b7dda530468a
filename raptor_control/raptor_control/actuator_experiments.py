"""The actuator identification experiments, joint by joint at a few poses (pure core).

`ExperimentProgram` turns the measured joint angles q [rad] at time t [s] into raw valve
commands u in [-1, 1] per joint (the `valve_cmd` of sim_plant, the valve_command frame of the
RS-485 link), one segment after the other. At each pose (`ExperimentConfig.poses`):

- `move`: all joints to the pose (a quintic reference tracked by the topside position loop
  below), then held there for `settle_time`;
- `creep`: every valve centred for `creep_time` s: each joint creeps under its gravity load at the
  speed its leakage allows (raptor_dynamics.actuator_fit.fit_leakage);
then, for each tested joint (`joints`), the others' valves centred (locked):
- `flow`: the static flow map: constant commands of each magnitude in `flow_commands`, both
  directions, for up to `step_time` s or until the joint reaches the edge of its window; given
  the velocity limits, no magnitude beyond the joint's `OVERRUN` opening (the larger ones are
  run at it, once);
- `chirp`: a slow ramp at `chirp_speed` tracked by the position loop with a PRBS of
  `chirp_amplitude` (a fraction of the ramp's opening) on the command: the small-signal
  response, i.e. the oil spring (bulk modulus);
- `sweep`: constant-speed ramps up and down at each of `sweep_speeds` over +-`sweep_range`: the
  seal friction, from the chamber pressures;
- `validation`: a pseudo-random sequence of commands (held out of the fit, predicted by it), up
  to 0.6 of that opening;
- `return`: back to the window's centre before a segment that needs it.

The topside position loop (moves, returns, chirps, sweeps) is a low-gain proportional loop with
velocity feed-forward through the prior's valve model: u = dead-band inverse of
(qd_ref + `position_gain` (q_ref - q)) / max_speed. Every command of a moving joint is cut to 0
once the joint is past its segment's bounds in that direction: the window of the tested joint
(+-`window` around the pose, inside the joint limits by `limit_margin`) and the pose of the
others; a move's bounds are the box from where it starts to the pose; "past" counts the angle
run on at the measured speed for its stop time (STOP_TIME). `check_plan` holds every
pose and window to the joint limits and to `clearance` (the keep-out distance, m) before the run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Callable

import numpy as np
from scipy.signal import max_len_seq

from raptor_description.config import N_JOINTS as N
from raptor_dynamics.actuator_run import Segment
from raptor_dynamics.hydraulic_actuator import ActuatorGeometry, hydraulic_stiffness
from raptor_dynamics.hydraulic_params import HydraulicArmParams

#: [rad] allowed travel past a segment's bounds (the latency of a cut) in the plan's checks.
OVERSHOOT = 0.03
#: With velocity limits: no valve opens further than this fraction of the joint's limit over
#: the prior's no-load speed (a load that drives the joint, gravity going down, can nearly
#: double the speed of an opening).
OVERRUN = 0.5
#: [s] a joint's command is cut once its angle, run on at its measured speed for this long plus
#: its oil spring's time constant B / K_h (the travel after the valve closes), is past its bounds.
STOP_TIME = 0.025
#: Points checked along a joint-space move, its two ends included (`move_clear`).
MOVE_CHECK_POINTS = 9
#: Opening [fraction] below which the position loop's dead-band inverse is linear (a soft zone).
LOOP_SMOOTHING = 0.01
#: PRBS register length (2^9 - 1 chips) and chip length [loop periods].
PRBS_BITS, PRBS_CHIP = 9, 2


@dataclass(frozen=True)
class ExperimentConfig:
    """What to run (module doc). Angles rad, speeds rad/s, times s, commands fraction of full."""

    poses: tuple[tuple[float, ...], ...]
    joints: tuple[int, ...] = tuple(range(N))
    window: float = 0.3
    limit_margin: float = 0.1
    flow_commands: tuple[float, ...] = (0.045, 0.06, 0.08, 0.12, 0.2, 0.35, 0.6, 1.0)
    step_time: float = 1.2
    creep_time: float = 8.0
    settle_time: float = 0.5
    chirp_time: float = 2.0
    chirp_speed: float = 0.1
    chirp_amplitude: float = 0.6
    sweep_speeds: tuple[float, ...] = (0.1,)
    sweep_range: float = 0.12
    validation_time: float = 2.0
    position_gain: float = 2.0
    move_speed: float = 0.3
    period: float = 0.01
    seed: int = 1

    def problem(self) -> str | None:
        """Why these settings are unusable, or None."""
        if not self.poses or any(len(p) != N for p in self.poses):
            return f'poses: one or more poses of {N} joint angles'
        if not self.joints or any(not 0 <= j < N for j in self.joints):
            return f'joints: indices in 0..{N - 1}'
        if not all(0.0 < c <= 1.0 for c in self.flow_commands) or len(self.flow_commands) < 3:
            return 'flow_commands: at least three command magnitudes in (0, 1]'
        if not (
            self.sweep_range < self.window and self.chirp_speed * self.chirp_time < self.window
        ):
            return 'sweep_range and chirp_speed * chirp_time must stay within the window'
        positive = ('window', 'step_time', 'creep_time', 'settle_time', 'chirp_time',
                    'chirp_speed', 'sweep_range', 'validation_time', 'position_gain',
                    'move_speed', 'period')  # fmt: skip
        bad = [
            k for k in positive if not (math.isfinite(getattr(self, k)) and getattr(self, k) > 0)
        ]
        if bad or not all(s > 0 for s in self.sweep_speeds) or not 0 < self.chirp_amplitude < 1:
            return f'{bad or "sweep_speeds, chirp_amplitude"}: must be positive (amplitude < 1)'
        return None


@dataclass
class _Spec:
    """One segment to run: its label, its command law and its bounds."""

    segment: Segment
    law: Callable[[float, np.ndarray, np.ndarray], tuple[np.ndarray, bool]]
    bounds: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    first: Callable[[np.ndarray], None] = lambda q0: None


@dataclass
class Command:
    """What the program asks for now: valve commands, the segment that starts, the end."""

    u: np.ndarray
    started: Segment | None = None
    finished: bool = False


def _quintic(q0: np.ndarray, q1: np.ndarray, duration: float, t: float):
    s = min(max(t / duration, 0.0), 1.0)
    d = q1 - q0
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    return q0 + pos * d, vel * d


class ExperimentProgram:
    """The segments of `config` on an arm with the valves of `prior`, limits `lower`/`upper`.

    `prior`: the hydraulics the team believes (max_speed, dead_band for the position loop);
    `viscous` [N m s/rad]: the joints' viscous friction (the rigid model's), for the stop times.
    """

    def __init__(
        self,
        config: ExperimentConfig,
        prior: HydraulicArmParams,
        lower: np.ndarray,
        upper: np.ndarray,
        viscous: np.ndarray | None = None,
        velocity_limit: np.ndarray | None = None,
    ) -> None:
        reason = config.problem()
        if reason:
            raise ValueError(f'actuator experiments: {reason}')
        self.config = config
        self.max_speed = prior.values['max_speed'].copy()
        self.dead_band = prior.values['dead_band'].copy()
        self.full = np.ones(N)  # the largest valve opening commanded, per joint
        if velocity_limit is not None:
            limit = OVERRUN * np.asarray(velocity_limit, float) / self.max_speed
            self.full = np.minimum(self.full, limit)
        self.lower = np.asarray(lower, float) + config.limit_margin
        self.upper = np.asarray(upper, float) - config.limit_margin
        self.poses = [np.array(p, float) for p in config.poses]
        geometry = ActuatorGeometry(prior)
        d, vol = geometry.at(self.poses[0])
        stiffness = hydraulic_stiffness(prior.values['bulk_modulus'], d, vol)
        damping = prior.values['seal_viscous'] + (0.0 if viscous is None else np.asarray(viscous))
        self.stop_time = STOP_TIME + damping / stiffness
        self.specs = self._build()
        self._index = -1
        self._t0 = 0.0
        self._q0 = np.zeros(N)
        self.aborted = ''
        self.finished = False
        self._prev: tuple[float, np.ndarray] | None = None
        self._ahead = np.zeros(N)

    # -- plan ------------------------------------------------------------------------------------

    def centre(self, pose: int, j: int) -> float:
        """Centre [rad] of joint j's window at a pose (the pose, moved inside the limits)."""
        w = self.config.window
        return float(np.clip(self.poses[pose][j], self.lower[j] + w, self.upper[j] - w))

    def window(self, pose: int, j: int) -> tuple[float, float]:
        c, w = self.centre(pose, j), self.config.window
        return c - w, c + w

    def start_problem(
        self, q: np.ndarray, clearance: Callable[[np.ndarray], float], margin: float
    ) -> str | None:
        """Why the move from the arm's joints `q` [rad] to pose 0 may not run, or None.

        It may not when it passes within `margin` [m] of a keep-out volume (`clearance`).
        """
        if move_clear(np.asarray(q, float), self.poses[0], clearance, margin):
            return None
        return f'the move from the arm to pose 0 passes within {margin} m of a keep-out volume'

    def check_plan(self, clearance: Callable[[np.ndarray], float] | None, margin: float) -> None:
        """Raise ValueError when a pose or a window leaves the joint limits or the keep-out."""
        w = self.config.window
        if np.any(2 * w > self.upper - self.lower):
            raise ValueError(f'window: +-{w} rad does not fit the joint ranges inside the margin')
        for k, pose in enumerate(self.poses):
            if np.any(pose < self.lower) or np.any(pose > self.upper):
                raise ValueError(
                    f'pose {k}: outside the joint limits less {self.config.limit_margin} rad'
                )
            if clearance is None:
                continue
            # pose 0 alone: the move to it from the arm is checked at the start (start_problem)
            start = pose if k == 0 else self.poses[k - 1]
            if not move_clear(start, pose, clearance, margin):
                raise ValueError(
                    f'pose {k}: the move to it passes within {margin} m of a keep-out volume'
                )
            for j in self.config.joints:
                lo, hi = self.window(k, j)
                for x in np.linspace(lo - OVERSHOOT, hi + OVERSHOOT, 9):
                    q = pose.copy()
                    q[j] = x
                    if clearance(q) < margin:
                        raise ValueError(
                            f'pose {k}, joint {j + 1}: its window [{lo:.2f}, {hi:.2f}] rad passes '
                            f'within {margin} m of a keep-out volume (at {x:.2f} rad)'
                        )

    def _valve(self, speed: np.ndarray) -> np.ndarray:
        """Command for a speed [rad/s] by the prior: sgn(e) (d + (1 - d) |e|), e = speed / max.

        Linear (from 0 to the dead band's edge) within |e| < LOOP_SMOOTHING; |e| at most the
        joint's `full` opening (OVERRUN), as every segment's.
        """
        e = np.clip(speed / self.max_speed, -self.full, self.full)
        d, a = self.dead_band, np.abs(e)
        return np.sign(e) * (d * np.minimum(a / LOOP_SMOOTHING, 1.0) + (1.0 - d) * a)

    def _build(self) -> list[_Spec]:
        c = self.config
        specs: list[_Spec] = []
        rng = np.random.default_rng(c.seed)
        prbs = max_len_seq(PRBS_BITS, state=np.ones(PRBS_BITS, int))[0] * 2.0 - 1.0
        for k, pose in enumerate(self.poses):
            specs.append(self._move(k, pose))
            specs.append(self._hold(Segment('creep', -1, k), c.creep_time, pose))
            for j in c.joints:
                centre = self.centre(k, j)
                target = pose.copy()
                target[j] = centre
                specs.append(self._return(k, j, target, centre))
                steps = sorted({min(m, float(self.full[j])) for m in c.flow_commands})
                for i, mag in enumerate(steps):
                    for sign in (1.0, -1.0) if i % 2 == 0 else (-1.0, 1.0):
                        specs.append(self._flow(k, j, target, sign * mag))
                    specs.append(self._return(k, j, target, centre))
                span = c.chirp_speed * c.chirp_time
                specs.append(self._return(k, j, target, centre - span / 2))
                specs.append(
                    self._ramp(
                        Segment('chirp', j, k, speed=c.chirp_speed),
                        target,
                        centre - span / 2,
                        c.chirp_speed,
                        c.chirp_time,
                        prbs,
                    )
                )
                for v in c.sweep_speeds:
                    lo, hi = centre - c.sweep_range, centre + c.sweep_range
                    t = 2 * c.sweep_range / v
                    specs.append(self._return(k, j, target, lo))
                    specs.append(self._ramp(Segment('sweep', j, k, speed=v), target, lo, v, t))
                    specs.append(self._ramp(Segment('sweep', j, k, speed=-v), target, hi, -v, t))
                specs.append(self._return(k, j, target, centre))
                specs.append(self._validation(k, j, target, rng))
            specs.append(self._hold(Segment('hold', -1, k), c.settle_time, pose))
        return specs

    def _bounded_window(self, k: int, j: int, target: np.ndarray):
        lo, hi = target.copy(), target.copy()
        lo[j], hi[j] = self.window(k, j)
        return lambda q0: (np.minimum(lo, q0), np.maximum(hi, q0))

    def _move(self, k: int, pose: np.ndarray) -> _Spec:
        c = self.config
        state = {}

        def first(q0: np.ndarray) -> None:
            state['T'] = max(2.0, 1.875 * float(np.max(np.abs(pose - q0))) / c.move_speed)

        def law(t, q, q0):
            r, rd = _quintic(q0, pose, state['T'], t)
            return self._valve(rd + c.position_gain * (r - q)), t >= state['T'] + c.settle_time

        def bounds(q0):
            return np.minimum(q0, pose), np.maximum(q0, pose)

        return _Spec(Segment('move', -1, k), law, bounds, first)

    def _hold(self, seg: Segment, duration: float, pose: np.ndarray) -> _Spec:
        return _Spec(seg, lambda t, q, q0: (np.zeros(N), t >= duration),
                     lambda q0: (np.minimum(q0, pose), np.maximum(q0, pose)))  # fmt: skip

    def _return(self, k: int, j: int, target: np.ndarray, to: float) -> _Spec:
        c = self.config
        state = {}

        def first(q0):
            state['T'] = max(0.3, 1.875 * abs(to - q0[j]) / c.move_speed)

        def law(t, q, q0):
            u = np.zeros(N)
            if abs(to - q0[j]) < 0.01:
                return u, True
            r, rd = _quintic(q0[j], to, state['T'], t)
            u[j] = self._valve(np.full(N, rd + c.position_gain * (r - q[j])))[j]
            return u, t >= state['T'] + 0.3

        return _Spec(Segment('return', j, k), law, self._bounded_window(k, j, target), first)

    def _flow(self, k: int, j: int, target: np.ndarray, command: float) -> _Spec:
        lo, hi = self.window(k, j)

        def law(t, q, q0):
            u = np.zeros(N)
            u[j] = command
            ahead = self._ahead[j]  # the step ends where its cut would fall (command())
            edge = max(q[j], ahead) >= hi if command > 0 else min(q[j], ahead) <= lo
            return u, edge or t >= self.config.step_time

        return _Spec(
            Segment('flow', j, k, command=command), law, self._bounded_window(k, j, target)
        )

    def _ramp(self, seg: Segment, target, start: float, speed: float, duration: float,
              prbs: np.ndarray | None = None) -> _Spec:  # fmt: skip
        c = self.config
        j = seg.joint
        opening = abs(speed) / self.max_speed[j] * (1.0 - self.dead_band[j])

        def law(t, q, q0):
            u = np.zeros(N)
            r = start + speed * min(t, duration)
            u[j] = self._valve(np.full(N, speed + c.position_gain * (r - q[j])))[j]
            if prbs is not None:
                chip = int(t / (c.period * PRBS_CHIP) + 1e-9) % len(prbs)
                u[j] += c.chirp_amplitude * opening * prbs[chip]
            return np.clip(u, -1.0, 1.0), t >= duration

        return _Spec(seg, law, self._bounded_window(seg.pose, j, target))

    def _validation(self, k: int, j: int, target: np.ndarray, rng) -> _Spec:
        c = self.config
        times, commands, t = [], [], 0.0
        while t < c.validation_time:
            times.append(t)
            commands.append(
                0.0 if rng.random() < 0.2 else rng.choice([-1, 1]) * rng.uniform(0.1, 0.6)
            )
            t += rng.uniform(0.15, 0.4)
        times, commands = np.array(times), np.array(commands)

        def law(t, q, q0):
            u = np.zeros(N)
            u[j] = commands[np.searchsorted(times, t, side='right') - 1] * self.full[j]
            return u, t >= c.validation_time

        return _Spec(Segment('validation', j, k), law, self._bounded_window(k, j, target))

    # -- run -------------------------------------------------------------------------------------

    @property
    def segment(self) -> Segment | None:
        """The segment running now (None before the start and after the end)."""
        return self.specs[self._index].segment if 0 <= self._index < len(self.specs) else None

    @property
    def duration_estimate(self) -> float:
        """[s] about how long the program runs (the segments' longest times)."""
        c = self.config
        per_joint = (len(c.flow_commands) * (2 * c.step_time + 0.6) + c.chirp_time
                     + sum(4 * c.sweep_range / v for v in c.sweep_speeds)
                     + c.validation_time + 4.0)  # fmt: skip
        return len(self.poses) * (c.creep_time + 4.0 + len(c.joints) * per_joint)

    def abort(self, reason: str) -> None:
        """Stop for good: valves centred from now on."""
        self.aborted = self.aborted or reason
        self.finished = True

    def command(self, t: float, q: np.ndarray) -> Command:
        """Valve commands for the state q [rad] measured at t [s]."""
        q = np.asarray(q, float)
        if self.finished:
            return Command(np.zeros(N), finished=True)
        started = None
        ahead = q
        if self._prev is not None and t > self._prev[0]:
            ahead = q + (q - self._prev[1]) / (t - self._prev[0]) * self.stop_time
        self._prev, self._ahead = (t, q), ahead
        if self._index < 0:
            self._start(0, t, q)
            started = self.segment
        while True:
            spec = self.specs[self._index]
            u, done = spec.law(t - self._t0, q, self._q0)
            if not done:
                break
            if self._index + 1 >= len(self.specs):
                self.finished = True
                return Command(np.zeros(N), finished=True)
            self._start(self._index + 1, t, q)
            started = self.segment
        lo, hi = spec.bounds(self._q0)
        out = (np.maximum(q, ahead) >= hi) & (u > 0.0) | (np.minimum(q, ahead) <= lo) & (u < 0.0)
        return Command(np.clip(np.where(out, 0.0, u), -1.0, 1.0), started)

    def _start(self, index: int, t: float, q: np.ndarray) -> None:
        self._index, self._t0, self._q0 = index, t, q.copy()
        self.specs[index].first(self._q0)


@dataclass
class BatchRecord:
    """States and commands of a batch run (the arrays of actuator_run.ActuatorRun)."""

    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    qd: list = field(default_factory=list)
    pressures: list = field(default_factory=list)
    u: list = field(default_factory=list)
    segments: list = field(default_factory=list)


def run_batch(arm, program: ExperimentProgram, max_time: float = 3600.0):
    """Run the program on a HydraulicArm at its loop period (no graph): an ActuatorRun."""
    from raptor_dynamics.actuator_run import ActuatorRun

    rec = BatchRecord()
    period = program.config.period
    while arm.t < max_time:
        cmd = program.command(arm.t, arm.q)
        rec.t.append(arm.t)
        rec.q.append(arm.q)
        rec.qd.append(arm.qd)
        rec.pressures.append(arm.pressures)
        rec.u.append(cmd.u)
        if cmd.started is not None:
            rec.segments.append((cmd.started, len(rec.t) - 1))
        if cmd.finished:
            break
        arm.advance_valve(cmd.u, period)
    return ActuatorRun.from_lists(rec.t, rec.q, rec.qd, rec.pressures, rec.u, rec.segments)


def move_clear(
    start: np.ndarray, end: np.ndarray, clearance: Callable[[np.ndarray], float], margin: float
) -> bool:
    """Whether the straight joint-space move from `start` to `end` [rad] keeps `margin` [m].

    `clearance(q)` is the keep-out distance [m] at joints q; it is checked at
    MOVE_CHECK_POINTS points, both ends included.
    """
    return all(
        clearance(start + s * (end - start)) >= margin
        for s in np.linspace(0.0, 1.0, MOVE_CHECK_POINTS)
    )
