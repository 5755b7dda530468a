"""rs485_driver against an arm in the test process, on a pty it can unplug (issue 29's attacks).

The arm (ArmEmulatorCore, a thread of this process) answers on the master side of a pty whose
slave the driver opens through a symlink, as udev's /dev/serial/by-id links: an unplug closes
the pty and removes the link, a re-plug makes a new pty behind the same link.
"""

from __future__ import annotations

import os
from pathlib import Path
import select
import threading
import time
import tty

from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool

from raptor_description.ros.diagnostics import level_value
from raptor_driver.codec import FrameCodec
from raptor_driver.emulator_core import ArmEmulatorCore
from raptor_driver.frame_spec import load_frame_spec
from raptor_dynamics.model import RaptorModel
from raptor_dynamics.plant import FixedStepPlant

NS = ['--ros-args', '-r', '__ns:=/raptor']
CODEC = FrameCodec(load_frame_spec())


class PtyArm:
    """The arm end on a pty behind the symlink `link`, answering in a thread."""

    def __init__(self, link: Path) -> None:
        self.link = link
        model = RaptorModel.default()
        plant = FixedStepPlant(model)
        plant.reset(model.q_init)
        self.core = ArmEmulatorCore(CODEC, plant, hold_timeout=0.1, t0=time.monotonic())
        self.applied = 0
        self._master: int | None = None
        self._stop = threading.Event()
        self.plug()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def plug(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        path = os.ttyname(slave)
        os.close(slave)  # the driver opens it by name
        if self.link.is_symlink():
            self.link.unlink()
        self.link.symlink_to(path)
        self._master = master

    def unplug(self) -> None:
        master, self._master = self._master, None
        if master is not None:
            os.close(master)
        self.link.unlink()

    def _run(self) -> None:
        while not self._stop.is_set():
            master = self._master
            if master is None:
                time.sleep(0.01)
                continue
            try:
                ready, _, _ = select.select([master], [], [], 0.01)
                data = os.read(master, 4096) if ready else b''
            except OSError:
                time.sleep(0.01)
                continue
            for reply in self.core.receive(data, time.monotonic()) if data else []:
                self.applied += reply.effort is not None
                try:
                    os.write(master, reply.data)
                except OSError:
                    pass

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        if self._master is not None:
            os.close(self._master)


def _statuses(ros) -> list[tuple[int, str, dict[str, str]]]:
    got: list[tuple[int, str, dict[str, str]]] = []
    ros.node.create_subscription(
        DiagnosticArray,
        '/diagnostics',
        lambda m: got.extend(
            (level_value(s.level), s.message, {kv.key: kv.value for kv in s.values})
            for s in m.status
            if s.name == '/raptor/rs485_driver'
        ),
        50,
    )
    return got


def _arm(ros, client, on: bool) -> SetBool.Response:
    future = client.call_async(SetBool.Request(data=on))
    ros.spin_until(future.done, 10, 'the ~/arm answer')
    return future.result()


def _start_driver(ros, link: Path, *params: str):
    args = [
        f'port:={link}',
        'cycle_rate:=50.0',
        'response_timeout:=0.015',
        'link_timeout:=0.3',
        'reopen_timeout:=1.5',
        *params,
    ]
    return ros.start(['rs485_driver', *NS, *(a for p in args for a in ('-p', p))])


def test_a_second_effort_writer_disarms_and_the_port_comes_back_after_a_replug(ros, tmp_path):
    """Attacks 2 and 6: a second writer, a re-plug, a port gone for good.

    A second effort_cmd writer had full authority; after a USB re-plug the port was never
    reopened and the process stayed up.
    """
    arm = PtyArm(tmp_path / 'ttyRaptor')
    try:
        statuses = _statuses(ros)
        drv = _start_driver(ros, arm.link)
        client = ros.node.create_client(SetBool, '/raptor/rs485_driver/arm')
        ros.spin_until(
            lambda: statuses and statuses[-1][1] == 'connected, disarmed', 30, 'telemetry'
        )
        assert _arm(ros, client, True).success
        effort = ros.node.create_publisher(Float64MultiArray, '/raptor/effort_cmd', 10)
        hold = Float64MultiArray(data=[0.0] * 6)
        ros.spin_until(lambda: effort.get_subscription_count() > 0, 10, 'driver subscribed')
        end = time.monotonic() + 5
        while arm.applied < 10:
            assert time.monotonic() < end, 'no effort reached the arm'
            effort.publish(hold)
            ros.spin_for(0.02)
        # A second writer: disarmed at once, ERROR naming both, arming refused while it lasts.
        intruder = rclpy.create_node('intruder', context=ros.context)
        ros.executor.add_node(intruder)
        second = intruder.create_publisher(Float64MultiArray, '/raptor/effort_cmd', 10)
        end = time.monotonic() + 10
        # the first status naming the intruder (discovery may name it a status late)
        while not (
            statuses
            and statuses[-1][0] == 2
            and 'writers' in statuses[-1][1]
            and '/intruder' in statuses[-1][1]
        ):
            assert time.monotonic() < end, f'no one-writer fault naming both: {statuses[-1:]}'
            effort.publish(hold)
            second.publish(hold)
            ros.spin_for(0.02)
        level, message, values = statuses[-1]
        assert values['armed'] == 'False', values
        assert '/raptor/intruder' not in message and '/intruder' in message, message
        assert f'/{ros.node.get_name()}' in message
        refused = _arm(ros, client, True)
        assert not refused.success and 'writers on /raptor/effort_cmd' in refused.message
        applied = arm.applied
        ros.spin_for(0.3)
        assert arm.applied == applied, 'efforts reached the arm after the one-writer fault'
        ros.executor.remove_node(intruder)
        intruder.destroy_node()
        end = time.monotonic() + 10
        while not _arm(ros, client, True).success:  # once the intruder has gone
            assert time.monotonic() < end, 'arming still refused after the intruder left'
            ros.spin_for(0.2)
        # Unplug: disarmed, ERROR while the port is gone; re-plug: reopened, connected, disarmed.
        arm.unplug()
        ros.spin_until(
            lambda: statuses[-1][0] == 2 and 'port' in statuses[-1][1], 5, 'port lost ERROR'
        )
        assert statuses[-1][2]['armed'] == 'False'
        ros.spin_for(0.3)
        arm.plug()
        ros.spin_until(
            lambda: (
                statuses[-1][2].get('port_reopens') == '1'
                and statuses[-1][1] == 'connected, disarmed'
            ),
            10,
            'the port reopened and telemetry again',
        )
        assert drv.poll() is None, ros.log(drv)
        # Unplugged for good: the driver exits 1 after reopen_timeout (1.5 s).
        arm.unplug()
        t0 = time.monotonic()
        ros.spin_until(lambda: drv.poll() is not None, 10, 'the driver to exit')
        assert drv.returncode == 1 and time.monotonic() - t0 < 1.5 + 2.0
        assert 'gone for' in ros.log(drv)
    finally:
        arm.stop()


def test_an_effort_limit_above_the_arms_own_is_refused_at_start(ros, tmp_path):
    """Attack 3: effort_limit [1e4]*6 was accepted and 3000 N m reached the 135 N m wrist."""
    drv = _start_driver(ros, tmp_path / 'nothing', 'effort_limit:=[1e4, 1e4, 1e4, 1e4, 1e4, 1e4]')
    assert drv.wait(timeout=20) != 0
    assert 'effort_limit' in ros.log(drv) and 'the arm limit' in ros.log(drv)


FAILING_NODE = """
import sys
from raptor_driver.serial_io_node import run_serial_io_node, SerialIoNode

class Failing(SerialIoNode):
    def __init__(self):
        super().__init__('failing_io')
        self.start_io()

    def io_step(self):
        raise RuntimeError('an effort beyond the frame field')

    def io_failed(self, exc):
        print(f'safe state after: {exc}', flush=True)

    def close(self):
        self.stop_io()

run_serial_io_node(Failing, sys.argv)
"""


def test_an_exception_in_the_io_thread_puts_the_node_in_its_safe_state_and_exits_1(ros):
    """Attack 3: an exception in the driver's I/O thread stopped polling; the node stayed up."""
    import sys

    proc = ros.start([sys.executable, '-c', FAILING_NODE], name='failing_io')
    assert proc.wait(timeout=30) == 1
    log = ros.log(proc)
    assert 'safe state after: an effort beyond the frame field' in log
    assert 'failing_io: serial I/O thread failed' in log


FAULTY_PLANT = """
import sys, threading
from raptor_driver import emulator_core
from raptor_driver.arm_emulator_node import main

update = emulator_core.ArmEmulatorCore.update

def failing_update(self, now):
    if threading.current_thread().name == 'arm_steps':
        raise FloatingPointError('the plant diverged')
    update(self, now)

emulator_core.ArmEmulatorCore.update = failing_update
main(sys.argv)
"""


def test_an_exception_in_the_emulators_stepping_thread_fails_the_node_with_exit_1(ros):
    """Issue 29 review: the arm_steps thread (simulated line) ended silently, the node ran on."""
    import sys

    proc = ros.start(
        [sys.executable, '-c', FAULTY_PLANT, *NS, '-p', 'simulated_line:=true'],
        name='faulty_emulator',
    )
    assert proc.wait(timeout=30) == 1
    log = ros.log(proc)
    assert "arm stepping thread failed: FloatingPointError('the plant diverged')" in log
    assert 'arm_emulator: arm stepping thread failed' in log
