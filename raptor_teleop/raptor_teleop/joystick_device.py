"""Linux joystick API reader (/dev/input/jsN), no rclpy: events, state, reconnects.

Kernel struct js_event (linux/joystick.h): u32 time [ms], s16 value, u8 type,
u8 number; type JS_EVENT_BUTTON 0x01, JS_EVENT_AXIS 0x02, ORed with
JS_EVENT_INIT 0x80 for the synthetic events that report the state at open.
Reads are non-blocking; a vanished device (ENODEV, EIO, EOF) raises DeviceGone.
Times `now` [s] are passed in by the caller.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import errno
import os
import struct
from typing import Callable

JS_EVENT_BUTTON = 0x01
JS_EVENT_AXIS = 0x02
JS_EVENT_INIT = 0x80
JS_EVENT = struct.Struct('=IhBB')
AXIS_FULL_SCALE = 32767
_GONE_ERRNOS = (errno.ENODEV, errno.EIO, errno.ENXIO, errno.EBADF)


@dataclass(frozen=True)
class JsEvent:
    """One kernel joystick event."""

    time_ms: int
    value: int
    type: int
    number: int

    def pack(self) -> bytes:
        """Return the 8 bytes the kernel would write."""
        return JS_EVENT.pack(self.time_ms & 0xFFFFFFFF, self.value, self.type, self.number)


def parse_events(buf: bytes) -> tuple[list[JsEvent], bytes]:
    """Whole events in `buf` and the incomplete remainder."""
    n = len(buf) // JS_EVENT.size
    events = [JsEvent(*JS_EVENT.unpack_from(buf, i * JS_EVENT.size)) for i in range(n)]
    return events, buf[n * JS_EVENT.size :]


def normalize_axis(value: int, invert: bool) -> float:
    """Raw s16 axis -> -1..1 (value / 32767, clipped).

    `invert` flips the sign (ROS joy convention).
    """
    x = max(-1.0, min(1.0, value / AXIS_FULL_SCALE))
    return -x if invert else x


@dataclass
class JoystickState:
    """Current raw axes and buttons; arrays grow to the highest event number seen."""

    axes: list[int] = field(default_factory=list)
    buttons: list[int] = field(default_factory=list)

    def apply(self, ev: JsEvent) -> bool:
        """Apply one event; True when the state changed (or grew)."""
        kind = ev.type & ~JS_EVENT_INIT
        if kind == JS_EVENT_AXIS:
            target, value = self.axes, int(ev.value)
        elif kind == JS_EVENT_BUTTON:
            target, value = self.buttons, 1 if ev.value else 0
        else:
            return False
        grew = ev.number >= len(target)
        if grew:
            target.extend([0] * (ev.number + 1 - len(target)))
        changed = grew or target[ev.number] != value
        target[ev.number] = value
        return changed

    def held(self) -> bool:
        """Any button pressed or any axis off centre (XInput triggers rest off centre)."""
        return any(self.buttons) or any(self.axes)

    def released(self) -> JoystickState:
        """Return the same sizes, everything centred and released."""
        return JoystickState([0] * len(self.axes), [0] * len(self.buttons))


class DeviceGone(Exception):
    """The device was unplugged or its writer went away."""


class JoystickDevice:
    """A joystick device file opened read-only and non-blocking."""

    def __init__(self, path: str) -> None:
        self.path = path
        self._fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        self._rest = b''

    def read_events(self) -> list[JsEvent]:
        """Every event available now (possibly none); DeviceGone when the device vanished."""
        chunks = []
        while True:
            try:
                data = os.read(self._fd, 64 * JS_EVENT.size)
            except BlockingIOError:
                break
            except OSError as exc:
                if exc.errno in _GONE_ERRNOS:
                    raise DeviceGone(os.strerror(exc.errno)) from exc
                raise
            if not data:
                if chunks:
                    break
                raise DeviceGone('end of file')
            chunks.append(data)
        events, self._rest = parse_events(self._rest + b''.join(chunks))
        return events

    def close(self) -> None:
        """Close the file descriptor (idempotent)."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclass
class PollResult:
    """What the node should do after one poll."""

    publish: bool = False
    log: list[str] = field(default_factory=list)
    warn: list[str] = field(default_factory=list)


class JoystickReader:
    """Connection handling and publish decisions for one joystick path.

    Publishes on every change and every 1/autorepeat_rate s while held
    (autorepeat_rate 0 disables repeats). A missing or vanished device is
    retried every `retry_period` s with one warning until it comes back; when it
    vanishes, one released (all-zero) state is published so that motion stops.
    """

    def __init__(
        self,
        path: str,
        retry_period: float = 1.0,
        autorepeat_rate: float = 20.0,
        opener: Callable[[str], JoystickDevice] = JoystickDevice,
    ) -> None:
        self.path = path
        self.retry_period = retry_period
        self.autorepeat_rate = autorepeat_rate
        self._opener = opener
        self.device: JoystickDevice | None = None
        self.state = JoystickState()
        self._next_retry = -float('inf')
        self._last_publish = -float('inf')
        self._warned = False
        self.events = 0
        self.disconnects = 0

    @property
    def connected(self) -> bool:
        """Whether the device is open."""
        return self.device is not None

    def poll(self, now: float) -> PollResult:
        """Read what is available at `now` [s] and decide whether to publish `state`."""
        out = PollResult()
        if self.device is None and not self._try_open(now, out):
            return out
        assert self.device is not None
        try:
            events = self.device.read_events()
        except (DeviceGone, OSError) as exc:
            self.device.close()
            self.device = None
            self.disconnects += 1
            self._next_retry = now + self.retry_period
            self._warned = True
            out.warn.append(
                f'joystick {self.path} disconnected ({exc}); '
                f'retrying every {self.retry_period:g} s'
            )
            self.state = self.state.released()
            out.publish = bool(self.state.axes or self.state.buttons)
            self._last_publish = now
            return out
        self.events += len(events)
        changed = any([self.state.apply(ev) for ev in events])  # noqa: C419 (apply every event)
        repeat_due = (
            self.autorepeat_rate > 0
            and self.state.held()
            and now - self._last_publish >= 1.0 / self.autorepeat_rate
        )
        if changed or repeat_due:
            out.publish = True
            self._last_publish = now
        return out

    def _try_open(self, now: float, out: PollResult) -> bool:
        if now < self._next_retry:
            return False
        try:
            self.device = self._opener(self.path)
        except OSError as exc:
            self._next_retry = now + self.retry_period
            if not self._warned:
                out.warn.append(
                    f'joystick {self.path} not available ({exc.strerror or exc}); '
                    f'retrying every {self.retry_period:g} s'
                )
                self._warned = True
            return False
        self._warned = False
        self.state = JoystickState()
        out.log.append(f'joystick {self.path} connected')
        return True

    def close(self) -> None:
        """Close the device if open."""
        if self.device is not None:
            self.device.close()
            self.device = None
