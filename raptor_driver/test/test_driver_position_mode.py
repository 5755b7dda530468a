"""Position mode (command_mode position).

The driver core's setpoint frames and the emulator's servo, frame by frame between the two cores
(the line itself: test_driver_hil.py).
"""

import math

import numpy as np
import pytest

from raptor_driver.codec import FrameCodec
from raptor_driver.driver_config import check_timing, DriverConfig
from raptor_driver.driver_core import DriverCore
from raptor_driver.emulator_core import ArmEmulatorCore
from raptor_driver.frame_spec import load_frame_spec
from raptor_dynamics.hydraulics import HydraulicPlant, load_hydraulics
from raptor_dynamics.model import RaptorModel
from raptor_dynamics.plant import FixedStepPlant

CODEC = FrameCodec(load_frame_spec())
MODEL = RaptorModel.default()
CFG = DriverConfig(
    cycle_period=0.01,
    response_timeout=0.007,
    turnaround=0.0005,
    link_timeout=0.1,
    command_mode='position',
    setpoint_lower=tuple(MODEL.lower),
    setpoint_upper=tuple(MODEL.upper),
)


class Pair:
    """DriverCore and ArmEmulatorCore (hydraulic servo) joined without a line, cycle by cycle."""

    def __init__(self):
        self.driver = DriverCore(CODEC, CFG)
        servo = HydraulicPlant(MODEL, load_hydraulics(MODEL.cfg))
        servo.reset(MODEL.q_init)
        self.arm = ArmEmulatorCore(CODEC, servo, hold_timeout=0.05)
        self.t = 0.0
        self.sent = []

    def cycle(self, answer=True):
        frame = self.driver.poll(self.t)
        assert frame is not None
        self.sent.append(CODEC.decode(frame))
        if answer:
            for r in self.arm.receive(frame, self.t + 0.001):
                self.driver.receive(r.data, self.t + 0.002)
        else:
            self.arm.update(self.t + 0.001)
        self.driver.update(self.t + 0.009)
        self.t += 0.01

    def run(self, seconds, setpoint=None, answer=True, velocity=None):
        for _ in range(int(round(seconds / 0.01))):
            if setpoint is not None:
                qd = None if velocity is None else velocity(self.t)
                assert self.driver.set_setpoint(setpoint(self.t), self.t, qd) is None
            self.cycle(answer)

    @property
    def q(self):
        return self.arm.plant.q


HYD = load_hydraulics(MODEL.cfg)
#: The P servo's static offset under gravity at qinit, (G / relief + dead band) / gain [rad]: how
#: far the loaded joints sag when the brakes release into a hold at the measured position.
SAG = (np.abs(MODEL.gravity(MODEL.q_init)) / HYD.relief_torque + HYD.dead_band) / HYD.servo_gain


DIRECTION = np.array([1.0, 1.0, -1.0, 1.0, 1.0, 1.0])


def ramp(t):
    return MODEL.q_init + 0.3 * np.sin(2.0 * t) * DIRECTION


def ramp_speed(t):
    return 0.6 * np.cos(2.0 * t) * DIRECTION


def test_timing_and_spec_checks_name_the_position_frame():
    assert check_timing(CFG, CODEC, 115200) is None
    bad = DriverConfig(command_mode='torque')
    assert 'command_mode' in check_timing(bad, CODEC, 115200)


def test_disarmed_sends_heartbeats_and_the_arm_does_not_move():
    pair = Pair()
    pair.run(0.5, setpoint=lambda t: MODEL.q_init + 0.3)
    assert {f.message for f in pair.sent} == {'heartbeat'}
    assert pair.q.tolist() == MODEL.q_init.tolist()
    assert pair.arm.counters.position_commands == 0


def test_armed_arm_follows_the_setpoint_stream_then_holds_when_it_goes_stale():
    pair = Pair()
    pair.run(0.05)
    assert pair.driver.request_arm(True, pair.t) == (True, 'armed')
    pair.run(0.3)  # armed, no setpoint since arming: hold where it is
    assert {f.message for f in pair.sent[-30:]} == {'joint_position_command'}
    assert np.all(np.abs(pair.q - MODEL.q_init) < 1.2 * SAG + 1e-6)
    pair.run(3.0, setpoint=ramp)
    lag = np.abs(pair.q - ramp(pair.t)).max()
    assert (
        lag < 0.03
    )  # P servo without feed-forward: lag ~ speed / (gain v_max) plus the gravity offset
    errors = []
    for _ in range(300):  # with the setpoint's speeds sent along: the lag goes
        pair.run(0.01, setpoint=ramp, velocity=ramp_speed)
        errors.append(np.abs(pair.q - ramp(pair.t)).max())
    assert max(errors[100:]) < 0.6 * lag
    assert pair.driver.counters.position_commands_sent >= 590
    assert np.abs(CODEC.value(pair.sent[-1], 'velocity') - ramp_speed(pair.t - 0.01)).max() < 1e-4
    # The setpoints stop: after command_timeout the driver sends the position measured then.
    pair.run(0.2)
    hold = CODEC.value(pair.sent[-1], 'position')
    assert pair.driver.counters.hold_commands_sent > 0
    assert CODEC.value(pair.sent[-1], 'velocity') == (0.0,) * 6
    measured = pair.driver.last_telemetry.position
    pair.run(2.0)
    assert CODEC.value(pair.sent[-1], 'position') == pytest.approx(
        hold, abs=1e-12
    )  # latched, not chasing
    assert np.abs(pair.q - np.array(hold)).max() < 1e-2
    assert np.abs(np.array(measured) - np.array(hold)).max() < 0.02


def test_after_a_link_loss_the_arm_holds_until_re_armed():
    pair = Pair()
    pair.run(0.05)
    pair.driver.request_arm(True, pair.t)
    target = MODEL.q_init + np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    pair.run(0.5, setpoint=lambda t: target)
    pair.run(0.3, setpoint=lambda t: target, answer=False)  # no answers: link lost, disarmed
    assert not pair.driver.armed and pair.driver.counters.link_losses == 1
    frozen = pair.q
    pair.run(
        1.0, setpoint=lambda t: target
    )  # telemetry again, setpoints keep coming: still disarmed
    assert {f.message for f in pair.sent[-100:]} == {'heartbeat'}
    assert pair.arm.holding
    assert np.abs(pair.q - frozen).max() == 0.0
    assert pair.driver.request_arm(True, pair.t)[0]
    pair.run(2.0, setpoint=lambda t: target)
    assert abs(pair.q[0] - target[0]) < 2e-3


@pytest.mark.parametrize(
    'setpoint, match',
    [
        ([0.0] * 5, 'points[0].positions: 5 values for 6 joint names'),
        ([math.nan] + [0.0] * 5, 'NaN or Inf'),
        ([0.0] * 5 + [math.inf], 'NaN or Inf'),
        ([3.0] + [0.0] * 5, 'raptor_joint1 = 3.0000 rad outside its limits'),  # +-2.09 rad
    ],
)
def test_malformed_setpoints_are_refused_counted_and_never_sent(setpoint, match):
    pair = Pair()
    pair.run(0.05)
    pair.driver.request_arm(True, pair.t)
    pair.run(0.05)
    for k in range(20):
        assert match in pair.driver.set_setpoint(setpoint, pair.t)
        pair.cycle()
    assert pair.driver.counters.setpoints_refused == 20
    assert pair.driver.counters.position_commands_sent == 0  # only holds went out
    assert np.all(np.abs(pair.q - MODEL.q_init) < 1.2 * SAG + 1e-6)


@pytest.mark.parametrize(
    'velocity, match',
    [
        ([0.0] * 5, 'points[0].velocities: 5 values for 6 joint names'),
        ([math.nan] + [0.0] * 5, 'NaN or Inf'),
        (
            [0.0] * 5 + [2.5],
            'raptor_joint6 at 2.5000 rad/s beyond its limit 2 rad/s',
        ),
    ],
)
def test_setpoints_with_bad_speeds_are_refused(velocity, match):
    pair = Pair()
    pair.run(0.05)
    pair.driver.request_arm(True, pair.t)
    assert match in pair.driver.set_setpoint(MODEL.q_init + 0.1, pair.t, velocity)
    pair.cycle()
    assert (
        pair.driver.counters.setpoints_refused == 1
        and pair.driver.counters.position_commands_sent == 0
    )


def test_a_joint_setpoint_is_read_by_the_one_acceptor_picked_by_name():
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectoryPoint as P

    pair = Pair()
    names = list(MODEL.joint_names)
    core = pair.driver
    given = [0.5, 0.4, 0.3, -0.2, 0.1, 0.0]  # in reversed joint order, the jaw beside
    jaw_too = [P(positions=given + [9.0])]
    assert core.accept_setpoint(names[::-1] + ['raptor_jaw'], jaw_too, 0.0) is None
    assert core._setpoint == tuple(given[::-1]) and core._setpoint_qd == (0.0,) * 6
    moving = P(positions=[0.0] * 6, velocities=[0.1] * 6, time_from_start=Duration(nanosec=10**7))
    assert core.accept_setpoint(names, [moving], 0.0) is None  # a rate stream: a moving end
    assert core._setpoint_qd == (0.1,) * 6
    refusals = [
        (names, [moving, moving], 'expected 1 trajectory point, got 2'),
        (names[:5], [P(positions=[0.0] * 5)], 'joints missing'),
        (names, [P(positions=[0.0] * 6, velocities=[0.0] * 5)], 'velocities'),
        (names, [P(positions=[0.0] * 6, effort=[1.0] * 6)], 'effort values are not accepted'),
        (names + names[:1], [P(positions=[0.0] * 7)], 'named twice'),
    ]
    for n, points, match in refusals:
        assert match in core.accept_setpoint(n, points, 0.0)
    assert core.counters.setpoints_refused == len(refusals) and core._setpoint_qd == (0.1,) * 6


def test_emulator_without_a_servo_ignores_position_commands():
    ideal = FixedStepPlant(MODEL)  # a torque source has no position servo
    ideal.reset(MODEL.q_init)
    arm = ArmEmulatorCore(CODEC, ideal)
    frame = CODEC.encode(
        'joint_position_command',
        {'position': MODEL.q_init + 0.1, 'velocity': [0.0] * 6, 'jaw_rate': 0.0},
        1,
    )
    replies = arm.receive(frame, 0.0)
    assert replies == [] and arm.counters.ignored == 1


def test_effort_frames_after_position_frames_drive_the_same_valves():
    """On the linear valves both kinds of frame command the valves, as in sim_plant.

    An effort frame after position frames is a valve command K tau / relief torque, not a
    torque at the joint.
    """
    servo = HydraulicPlant(MODEL, load_hydraulics(MODEL.cfg))
    servo.reset(MODEL.q_init)
    arm = ArmEmulatorCore(CODEC, servo)
    arm.receive(
        CODEC.encode(
            'joint_position_command',
            {'position': MODEL.q_init, 'velocity': [0.0] * 6, 'jaw_rate': 0.0},
            1,
        ),
        0.0,
    )
    arm.update(0.02)
    tau = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 60.0])  # the wrist roll: 60 N m of its relief 135
    replies = arm.receive(CODEC.encode('joint_command', {'effort': tau, 'jaw_rate': 0.0}, 2), 0.02)
    assert replies[0].effort is not None and arm.counters.position_commands == 1
    arm.update(0.069)  # just inside hold_timeout: the spool has nearly settled at K tau / relief
    target = (60.0 / HYD.relief_torque[5] - HYD.dead_band[5]) / (1.0 - HYD.dead_band[5])
    assert 0.9 * target < servo.spool[5] <= target
    arm.update(0.2)  # the commands stopped: hold, the valves closed
    assert arm.holding and servo.spool.tolist() == [0.0] * 6


def test_emulator_refuses_positions_beyond_the_joint_limits_and_speeds_beyond_the_limits():
    """The arm end refuses what the driver would never send (attack 6: it clipped it)."""
    model = RaptorModel.default()
    servo = HydraulicPlant(model, load_hydraulics(model.cfg))
    servo.reset(model.q_init)
    emu = ArmEmulatorCore(CODEC, servo)
    beyond = list(model.q_init)
    beyond[1] = model.upper[1] + 0.1
    too_fast = [0.0] * 6
    too_fast[0] = 1.5 * model.velocity_limit[0]
    for position, velocity in ((beyond, [0.0] * 6), (list(model.q_init), too_fast)):
        frame = CODEC.encode(
            'joint_position_command',
            {'position': position, 'velocity': velocity, 'jaw_rate': 0.0},
            1,
        )
        reply = emu.receive(frame, 0.0)[0]
        assert reply.setpoint is None and 'fault' in CODEC.value(
            CODEC.decode(reply.data), 'status'
        )
    assert emu.counters.refused == 2 and emu.counters.position_commands == 0
