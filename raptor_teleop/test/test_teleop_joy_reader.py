"""joy_reader against a fake joystick: a FIFO at a temp path fed with packed js_events."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from sensor_msgs.msg import Joy

from raptor_teleop.joystick_device import (
    JoystickReader,
    JoystickState,
    JS_EVENT_AXIS,
    JS_EVENT_BUTTON,
    JS_EVENT_INIT,
    JsEvent,
    normalize_axis,
    parse_events,
)


class FakeJoystick:
    """Stands in for /dev/input/jsN: plug() creates it (atomically), unplug() removes it."""

    def __init__(self, path: Path, n_axes: int = 8, n_buttons: int = 11) -> None:
        self.path = path
        self.n_axes, self.n_buttons = n_axes, n_buttons
        self.fd = -1
        self.t_ms = 0

    def plug(self) -> None:
        tmp = self.path.with_suffix('.tmp')
        os.mkfifo(tmp)
        self.fd = os.open(tmp, os.O_RDWR)  # a writer that never blocks; the reader sees no EOF
        os.rename(tmp, self.path)
        # The kernel reports the whole state with INIT events at open.
        self.write(
            [(JS_EVENT_AXIS | JS_EVENT_INIT, i, 0) for i in range(self.n_axes)]
            + [(JS_EVENT_BUTTON | JS_EVENT_INIT, i, 0) for i in range(self.n_buttons)]
        )

    def write(self, events: list[tuple[int, int, int]]) -> None:
        self.t_ms += 10
        os.write(self.fd, b''.join(JsEvent(self.t_ms, v, t, n).pack() for t, n, v in events))

    def axis(self, number: int, value: int) -> None:
        self.write([(JS_EVENT_AXIS, number, value)])

    def button(self, number: int, pressed: bool) -> None:
        self.write([(JS_EVENT_BUTTON, number, int(pressed))])

    def unplug(self) -> None:
        os.close(self.fd)
        self.fd = -1
        self.path.unlink()


def test_event_packing_and_normalization() -> None:
    raw = (
        JsEvent(123, -32768, JS_EVENT_AXIS, 3).pack() + JsEvent(124, 1, JS_EVENT_BUTTON, 2).pack()
    )
    assert len(raw) == 16
    events, rest = parse_events(raw + b'\x01\x02')
    assert events == [JsEvent(123, -32768, JS_EVENT_AXIS, 3), JsEvent(124, 1, JS_EVENT_BUTTON, 2)]
    assert rest == b'\x01\x02'
    assert normalize_axis(-32768, invert=False) == -1.0
    assert normalize_axis(32767, invert=True) == -1.0
    assert normalize_axis(16384, invert=False) == pytest.approx(0.50002, abs=1e-5)
    s = JoystickState()
    assert s.apply(events[0]) and s.axes == [0, 0, 0, -32768]
    assert not s.apply(events[0])
    assert s.apply(events[1]) and s.buttons == [0, 0, 1] and s.held()
    assert not s.released().held()


def test_reader_reconnects_and_repeats(tmp_path: Path) -> None:
    fake = FakeJoystick(tmp_path / 'js0', n_axes=2, n_buttons=2)
    r = JoystickReader(str(fake.path), retry_period=1.0, autorepeat_rate=10.0)
    out = r.poll(0.0)
    assert not r.connected and not out.publish and 'not available' in out.warn[0]
    assert r.poll(0.5).warn == []  # one log line, not one per retry
    fake.plug()
    assert not r.poll(0.9).publish  # not yet time to retry
    out = r.poll(1.0)
    assert r.connected and out.publish and out.log == [f'joystick {fake.path} connected']
    assert r.state.axes == [0, 0] and r.state.buttons == [0, 0]
    assert not r.poll(1.5).publish  # nothing held: no autorepeat
    fake.axis(1, -20000)
    assert r.poll(1.6).publish and r.state.axes == [0, -20000]
    assert not r.poll(1.65).publish
    assert r.poll(1.71).publish  # held: repeated after 0.1 s
    fake.unplug()
    out = r.poll(1.8)
    assert out.publish and not r.connected and 'disconnected' in out.warn[0]
    assert r.state.axes == [0, 0]  # released state published so motion stops
    assert r.poll(2.0).warn == [] and not r.connected
    fake.plug()
    fake.button(1, True)
    out = r.poll(2.8)
    assert r.connected and out.publish and r.state.buttons == [0, 1] and r.disconnects == 1


def test_joy_reader_process_fake_device_unplug_replug(ros, tmp_path: Path) -> None:
    fake = FakeJoystick(tmp_path / 'js0')
    got: list[Joy] = []
    ros.node.create_subscription(Joy, '/raptor/joy', got.append, 100)
    proc = ros.start(
        [
            'joy_reader',
            '--ros-args',
            '-r',
            '__ns:=/raptor',
            '-p',
            f'device:={fake.path}',
            '-p',
            'retry_period:=0.2',
            '-p',
            'autorepeat_rate:=20.0',
        ]
    )
    ros.spin_until(lambda: 'not available' in ros.log(proc), 20, 'missing-device log line')
    ros.spin_until(lambda: ros.node.count_publishers('/raptor/joy') > 0, 10, 'joy publisher')
    ros.spin_for(0.5)
    fake.plug()
    ros.spin_until(
        lambda: got and len(got[-1].axes) == 8 and len(got[-1].buttons) == 11, 10, 'initial state'
    )
    fake.axis(1, -32767)  # left stick fully up (kernel: negative)
    fake.axis(3, 16384)  # right stick half right
    fake.button(4, True)  # LB
    ros.spin_until(lambda: got[-1].buttons[4] == 1 and got[-1].axes[3] != 0.0, 5, 'events')
    assert got[-1].axes[1] == pytest.approx(1.0)  # inverted: up = +1
    assert got[-1].axes[3] == pytest.approx(-0.50002, abs=1e-4)
    n = len(got)
    ros.spin_for(1.0)  # held: autorepeat at 20 Hz
    assert 10 <= len(got) - n <= 30
    fake.unplug()
    ros.spin_until(lambda: 'disconnected' in ros.log(proc), 5, 'unplug log line')
    ros.spin_until(
        lambda: not any(got[-1].buttons) and not any(got[-1].axes), 5, 'released Joy on unplug'
    )
    ros.spin_for(0.8)
    assert ros.log(proc).count('not available') == 1  # retries do not flood the log
    assert proc.poll() is None
    fake.plug()
    fake.button(0, True)
    ros.spin_until(lambda: got[-1].buttons[0] == 1, 10, 'events after replug')
    assert ros.log(proc).count(f'joystick {fake.path} connected') == 2
