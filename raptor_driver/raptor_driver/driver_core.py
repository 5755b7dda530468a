"""Topside driver logic (pure core): arming, effort and jaw commands, link supervision, polling.

Time `now` [s, monotonic] is passed in. The node feeds it bytes and effort
commands and writes the frames it returns; nothing here touches a port or ROS.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field, replace
from enum import Enum
import math
from typing import Sequence

from raptor_description.command_limits import check_gripper, effort_refusal
from raptor_description.command_watchdog import CommandWatchdog
from raptor_description.config import N_JOINTS
from raptor_description.joint_trajectory import check_trajectory, Rejected
from raptor_driver.codec import FrameCodec, StreamDecoder
from raptor_driver.driver_config import DriverConfig, JAW_OPENING, JAW_RATE, setpoint_rules
from raptor_driver.schedule import PollSchedule

#: Telemetry implying more than this many times a joint's velocity limit is implausible.
VELOCITY_PLAUSIBILITY = 2.0
#: Armed, fewer than this fraction of the polls of the last ANSWER_WINDOW s answered validly,
#: for ANSWER_WINDOW s on end: disarm ('link degraded').
MIN_VALID_FRACTION = 0.8
ANSWER_WINDOW = 0.5  # [s]


class LinkState(Enum):
    """Link supervision state."""

    WAITING = 'waiting for telemetry'
    CONNECTED = 'connected'
    LOST = 'link lost'


#: The arm's answers: joint_telemetry, or valve_telemetry (with pressures) to a valve_command.
TELEMETRY = ('joint_telemetry', 'valve_telemetry')


#: Why check_gripper refused a gripper_cmd, in words.
GRIPPER_REFUSALS = {'non_finite': 'not finite', 'out_of_range': 'out of range'}


@dataclass(frozen=True)
class _Zero:
    """A zero time_from_start (sec, nanosec)."""

    sec: int = 0
    nanosec: int = 0


@dataclass(frozen=True)
class _Point:
    """A JointTrajectoryPoint look-alike of one setpoint (positions, velocities)."""

    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    accelerations: tuple[float, ...] = ()
    effort: tuple[float, ...] = ()
    time_from_start: _Zero = field(default_factory=lambda: _Zero())


@dataclass(frozen=True)
class Telemetry:
    """A valid telemetry answer.

    Time [s], positions [rad], status flag names, sequence, jaw opening [m].
    """

    t: float
    position: tuple[float, ...]
    flags: frozenset[str]
    seq: int
    jaw: float = 0.0
    pressures: tuple[float, ...] | None = None  # [Pa] 12, joint x chamber (valve_telemetry)


@dataclass
class DriverCounters:
    """Rejections and traffic of the driver (decoder and schedule keep their own)."""

    commands_sent: int = 0
    heartbeats_sent: int = 0
    efforts_refused: int = 0
    position_commands_sent: int = 0
    hold_commands_sent: int = 0
    valve_commands_sent: int = 0
    valves_refused: int = 0
    setpoints_refused: int = 0
    gripper_refused: int = 0
    telemetry_rejected: int = 0
    telemetry_too_fast: int = 0
    link_losses: int = 0
    degraded_disarms: int = 0
    last_refusal: str = ''


@dataclass
class DriverCore:
    """The topside master: decides every frame it sends and which telemetry is valid."""

    codec: FrameCodec
    config: DriverConfig
    t0: float = 0.0
    counters: DriverCounters = field(default_factory=DriverCounters)

    def __post_init__(self) -> None:
        self.decoder = StreamDecoder(self.codec)
        self.schedule = PollSchedule(
            self.config.cycle_period, self.config.response_timeout, self.config.turnaround, self.t0
        )
        self.link = LinkState.WAITING
        self.armed = False
        self._effort: tuple[float, ...] | None = None
        self._effort_t = -math.inf
        self._setpoint: tuple[float, ...] | None = None
        self._setpoint_qd: tuple[float, ...] = (0.0,) * N_JOINTS
        self._setpoint_t = -math.inf
        self._hold: tuple[float, ...] | None = None  # position sent while the setpoint is stale
        self._valve: tuple[float, ...] | None = None
        self._valve_t = -math.inf
        self._rules = setpoint_rules(self.config)
        self._gripper = CommandWatchdog(self.config.gripper_timeout, size=1)
        self.jaw_rate_sent = 0.0
        self._last_valid = -math.inf
        self._recent: deque[float] = deque()
        self._polls: deque[float] = deque()  # when each request of the answer window was sent
        self._answered: deque[float] = deque()  # the request times of the valid answers
        self._armed_at = math.inf
        self._last_polled = -math.inf  # request time of the last valid telemetry
        self._step = self.codec.spec.messages['joint_telemetry'].field('position').scale
        self.degraded = ''  # why the link was found degraded, while it is
        self._degraded_since = math.inf  # [s] when the answers fell below MIN_VALID_FRACTION
        self._addr = self.codec.spec.addresses
        self.last_telemetry: Telemetry | None = None
        self._events: list[str] = []

    # ---- inputs -------------------------------------------------------------
    def set_effort(self, effort: Sequence[float], now: float) -> str | None:
        """Store a new effort command [N m].

        Returns the reason if refused (then nothing is stored).
        """
        reason = self._effort_problem(effort) or self._valve_active(now)
        if reason:
            return self.refuse_effort(reason)
        self._effort = tuple(float(e) for e in effort)
        self._effort_t = now
        return None

    def set_valve(self, valve: Sequence[float], now: float) -> str | None:
        """Store six raw valve commands in [-1, 1], or return why not (nothing stored).

        Refused: beyond +-1, NaN, wrong length, no valve_command in the frame spec, or while
        effort or position commands are fresh.
        """
        reason = None
        if 'valve_command' not in self.codec.spec.messages:
            reason = 'the frame spec has no valve_command message'
        elif len(valve) != N_JOINTS or not all(math.isfinite(v) for v in valve):
            reason = f'expected {N_JOINTS} finite valve commands'
        elif any(abs(v) > 1.0 for v in valve):
            reason = f'valve command beyond +-1: {list(valve)}'
        elif self._fresh(self._effort_t, now) or self._fresh(self._setpoint_t, now):
            reason = 'effort or position commands drive the arm'
        if reason:
            return self.refuse_valve(reason)
        self._valve, self._valve_t = tuple(float(v) for v in valve), now
        return None

    def refuse_valve(self, reason: str) -> str:
        """Count a refused valve command (e.g. one the node refused unread); return the reason."""
        self.counters.valves_refused += 1
        self.counters.last_refusal = reason
        return reason

    def _valve_active(self, now: float) -> str | None:
        fresh = self._valve is not None and self._fresh(self._valve_t, now)
        return 'valve_cmd drives the arm' if fresh else None

    def _fresh(self, t: float, now: float) -> bool:
        return now - t <= self.config.command_timeout

    def refuse_effort(self, reason: str) -> str:
        """Count a refused effort command (e.g. one the node refused unread); return the reason."""
        self.counters.efforts_refused += 1
        self.counters.last_refusal = reason
        return reason

    def _effort_problem(self, effort: Sequence[float]) -> str | None:
        refusal = effort_refusal(effort, self.config.effort_limit)
        return refusal[1] if refusal else None

    def accept_setpoint(self, names: Sequence[str], points: Sequence, now: float) -> str | None:
        """Store a joint_setpoint's point for position mode; return the reason if refused.

        `names` and `points` as in trajectory_msgs/JointTrajectory (JointTrajectoryPoint or a
        look-alike), checked by `setpoint_rules`; velocities are the feed-forward (none = 0).
        When refused, nothing is stored and the refusal is counted.
        """
        try:
            accepted = check_trajectory(self._rules, names, points)
        except Rejected as exc:
            return self.refuse_setpoint(exc.reason)
        active = self._valve_active(now)
        if active:
            return self.refuse_setpoint(active)
        self._setpoint = tuple(float(p) for p in accepted.q[0])
        self._setpoint_qd = (
            (0.0,) * N_JOINTS if accepted.qd is None else tuple(float(v) for v in accepted.qd[0])
        )
        self._setpoint_t = now
        return None

    def set_setpoint(
        self, position: Sequence[float], now: float, velocity: Sequence[float] | None = None
    ) -> str | None:
        """Take one point in joint order (`accept_setpoint`): positions [rad], speeds [rad/s]."""
        point = _Point(tuple(position), () if velocity is None else tuple(velocity))
        return self.accept_setpoint(self.config.joint_names, [point], now)

    def refuse_setpoint(self, reason: str) -> str:
        """Count a refused setpoint (e.g. a message the node could not read); return the reason."""
        self.counters.setpoints_refused += 1
        self.counters.last_refusal = reason
        return reason

    def set_gripper(self, value: float, now: float) -> str | None:
        """Store a new jaw rate command (gripper_cmd: -1 close .. +1 open).

        Return the reason if refused (non-finite or outside [-1, 1]: counted, nothing stored).
        """
        u, reason = check_gripper(value)
        if u is None:
            reason = f'gripper_cmd {value} is {GRIPPER_REFUSALS[reason]} (expected -1 .. +1)'
            self.counters.gripper_refused += 1
            self.counters.last_refusal = reason
            return reason
        self._gripper.accept((u,), now)
        return None

    def jaw_rate(self, now: float) -> float:
        """Return the jaw rate to send at `now`: the last gripper_cmd if armed and fresh, or 0."""
        return float(self._gripper.command(now)[0]) if self.armed else 0.0

    def set_effort_limit(self, limit: Sequence[float]) -> None:
        """Set new effort limits [N m] (a stored command outside them is dropped)."""
        self.config = replace(self.config, effort_limit=tuple(limit))
        if self._effort is not None and self._effort_problem(self._effort):
            self._effort = None

    def request_arm(self, arm: bool, now: float) -> tuple[bool, str]:
        """Arm (only with valid telemetry) or disarm; returns (success, message)."""
        if not arm:
            was = self.armed
            self.armed = False
            return True, 'disarmed' if was else 'already disarmed'
        self.update(now)
        if self.link is not LinkState.CONNECTED:
            return False, f'refused: {self.link.value}'
        if self.degraded and now - self._degraded_since >= ANSWER_WINDOW:
            return False, f'refused: link degraded, {self.degraded}'
        self.armed = True
        self._armed_at = now
        self._effort = None  # only a command received after arming moves the arm
        self._setpoint, self._hold, self._valve = None, None, None
        self._gripper = CommandWatchdog(self.config.gripper_timeout, size=1)
        return True, 'armed'

    # ---- polling ------------------------------------------------------------
    def poll(self, now: float) -> bytes | None:
        """Return the frame to send now, or None if it is not time to send."""
        if not self.schedule.due(now):
            return None
        seq = self.schedule.begin(now)
        self._polls.append(now)
        if self.armed and self._valve is not None and self._fresh(self._valve_t, now):
            self.counters.valve_commands_sent += 1
            self.jaw_rate_sent = self.jaw_rate(now)
            return self.codec.encode(
                'valve_command',
                {'valve': self._valve, JAW_RATE: self.jaw_rate_sent},
                seq,
                self._addr['arm'],
            )
        if self.armed and self.config.command_mode == 'position':
            return self._position_frame(now, seq)
        if (
            self.armed
            and self._effort is not None
            and now - self._effort_t <= self.config.command_timeout
        ):
            self.counters.commands_sent += 1
            self.jaw_rate_sent = self.jaw_rate(now)
            return self.codec.encode(
                'joint_command',
                {'effort': self._effort, JAW_RATE: self.jaw_rate_sent},
                seq,
                self._addr['arm'],
            )
        self.counters.heartbeats_sent += 1
        self.jaw_rate_sent = 0.0
        state = 'armed' if self.armed else 'disarmed'
        return self.codec.encode('heartbeat', {'arm_state': state}, seq, self._addr['arm'])

    def _position_frame(self, now: float, seq: int) -> bytes:
        """Return the frame of the fresh setpoint, else of the position measured as it went stale.

        The measured position also serves when there was no setpoint since arming.
        """
        if self._setpoint is not None and now - self._setpoint_t <= self.config.command_timeout:
            self._hold = None
            self.counters.position_commands_sent += 1
            position, velocity = self._setpoint, self._setpoint_qd
        else:
            if self._hold is None:
                self._hold = self.last_telemetry.position  # armed implies valid telemetry
            self.counters.hold_commands_sent += 1
            position, velocity = self._hold, (0.0,) * N_JOINTS
        self.jaw_rate_sent = self.jaw_rate(now)
        return self.codec.encode(
            'joint_position_command',
            {'position': position, 'velocity': velocity, JAW_RATE: self.jaw_rate_sent},
            seq,
            self._addr['arm'],
        )

    def receive(self, data: bytes, now: float) -> list[Telemetry]:
        """Decode bytes; returns the telemetry that answers the outstanding request."""
        return self._accept(self.decoder.feed(data), now)

    def _accept(self, frames: list, now: float) -> list[Telemetry]:
        out = []
        for f in frames:
            if f.message not in TELEMETRY or f.address != self._addr['arm']:
                self.counters.telemetry_rejected += 1
                continue
            if not self.schedule.response(now, f.seq):
                continue
            position, jaw = self.codec.value(f, 'position'), self.codec.value(f, JAW_OPENING)
            if not self._plausible(position, jaw):
                self.counters.telemetry_rejected += 1
                continue
            polled = self.schedule.sent_at
            if self._too_fast(position, polled):
                self.counters.telemetry_rejected += 1
                self.counters.telemetry_too_fast += 1
                continue
            self._last_polled = polled
            self._answered.append(polled)
            pressures = self.codec.value(f, 'pressure') if f.message == 'valve_telemetry' else None
            tel = Telemetry(now, position, self.codec.value(f, 'status'), f.seq, jaw, pressures)
            self._last_valid = now
            self._recent.append(now)
            if self.link is not LinkState.CONNECTED:
                self._events.append('link recovered' if self.link is LinkState.LOST else 'link up')
            self.link = LinkState.CONNECTED
            self.last_telemetry = tel
            out.append(tel)
        return out

    def _plausible(self, position: Sequence[float], jaw: float) -> bool:
        """Return whether positions [rad] and the jaw opening [m] lie in their plausible ranges."""
        cfg = self.config
        return all(
            lo <= p <= hi for p, lo, hi in zip(position, cfg.position_lower, cfg.position_upper)
        ) and (cfg.jaw_lower <= jaw <= cfg.jaw_upper)

    def _too_fast(self, position: Sequence[float], polled: float) -> bool:
        """Return whether the motion since the last valid telemetry is implausibly fast.

        Faster than VELOCITY_PLAUSIBILITY times a joint's velocity limit, with two encoder
        steps of slack. Times are the requests' send times (the arm samples on a request);
        after a link loss or before the first answer there is nothing to compare with.
        """
        last = self.last_telemetry
        if last is None or self.link is not LinkState.CONNECTED:
            return False
        dt = polled - self._last_polled
        return any(
            abs(p - q) > VELOCITY_PLAUSIBILITY * v * dt + 2.0 * self._step
            for p, q, v in zip(position, last.position, self.config.velocity_limit)
        )

    def _answer_problem(self, now: float) -> str:
        """Why the requests of the last ANSWER_WINDOW s were answered too rarely, or ''.

        Judged over the requests whose answer is due by now (sent before now -
        response_timeout), once a whole window of them has been sent.
        """
        end = now - self.config.response_timeout
        start = end - ANSWER_WINDOW
        for q in (self._polls, self._answered):
            while q and q[0] < start:
                q.popleft()
        if not self._polls or self._polls[0] > start + self.config.cycle_period:
            return ''  # not a whole window yet (just connected, or polling stalled)
        polls = sum(1 for t in self._polls if t <= end)
        valid = sum(1 for t in self._answered if t <= end)
        if polls and valid < MIN_VALID_FRACTION * polls:
            return (
                f'{valid} of {polls} requests answered validly in {ANSWER_WINDOW:g} s '
                f'(below {MIN_VALID_FRACTION:.0%})'
            )
        return ''

    def update(self, now: float) -> list[str]:
        """Advance timers; return events since the last call ('link up', 'link lost', ...).

        The events: 'link up', 'link lost', 'link recovered', 'link degraded' (armed, fewer
        than MIN_VALID_FRACTION of the requests of the last ANSWER_WINDOW s answered validly,
        for ANSWER_WINDOW s on end: disarmed).
        """
        if self.schedule.check(now):
            self._accept(self.decoder.drop_partial(), now)
        events, self._events = self._events, []
        if self.link is LinkState.CONNECTED and now - self._last_valid > self.config.link_timeout:
            self.link = LinkState.LOST
            self.armed = False
            self.counters.link_losses += 1
            events.append('link lost')
        self.degraded = self._answer_problem(now)
        if not self.degraded:
            self._degraded_since = math.inf
        elif self._degraded_since == math.inf:
            self._degraded_since = now
        lasting = now - max(self._degraded_since, self._armed_at) >= ANSWER_WINDOW
        if self.armed and self.degraded and lasting:
            self.armed = False
            self.counters.degraded_disarms += 1
            self.counters.last_refusal = f'link degraded: {self.degraded}'
            events.append('link degraded')
        return events

    def next_wake(self) -> float:
        """When update()/poll() next has something to do (a poll, a timeout, a link loss)."""
        wake = self.schedule.next_event()
        if self.link is LinkState.CONNECTED:
            wake = min(wake, self._last_valid + self.config.link_timeout + 1e-4)
        return wake

    # ---- status -------------------------------------------------------------
    def frame_rate(self, now: float, window: float = 1.0) -> float:
        """Return valid telemetry frames per second over the last `window` s."""
        while self._recent and self._recent[0] < now - window:
            self._recent.popleft()
        return len(self._recent) / window

    def since_valid(self, now: float) -> float:
        """Seconds since the last valid telemetry (inf if none yet)."""
        return now - self._last_valid

    def status(self, now: float) -> dict[str, object]:
        """Counters and state for /diagnostics."""
        d, s, c = self.decoder.stats, self.schedule.stats, self.counters
        return {
            'link': self.link.value,
            'armed': self.armed,
            'frame_rate_hz': round(self.frame_rate(now), 1),
            'crc_errors': d.crc_errors,
            'header_errors': d.header_errors,
            'resyncs': d.resyncs,
            'bytes_discarded': d.bytes_discarded,
            'frames_decoded': d.frames,
            'polls': s.polls,
            'responses': s.responses,
            'timeouts': s.timeouts,
            'stray_responses': s.stray,
            'late_responses': s.late,
            'skipped_cycles': s.skipped_cycles,
            'round_trip_ms': round(s.last_round_trip * 1e3, 3),
            'commands_sent': c.commands_sent,
            'heartbeats_sent': c.heartbeats_sent,
            'efforts_refused': c.efforts_refused,
            'command_mode': self.config.command_mode,
            'position_commands_sent': c.position_commands_sent,
            'hold_commands_sent': c.hold_commands_sent,
            'setpoints_refused': c.setpoints_refused,
            'gripper_refused': c.gripper_refused,
            'jaw_rate_sent': self.jaw_rate_sent,
            'jaw_opening_mm': round(self.last_telemetry.jaw * 1e3, 2)
            if self.last_telemetry
            else '',
            'telemetry_rejected': c.telemetry_rejected,
            'telemetry_too_fast': c.telemetry_too_fast,
            'link_losses': c.link_losses,
            'degraded_disarms': c.degraded_disarms,
            'link_degraded': self.degraded,
            'since_valid_ms': round(min(self.since_valid(now), 1e9) * 1e3, 1),
            'last_refusal': c.last_refusal,
        }
