"""sim_plant as its own process: rates, watchdog, rejected commands, lock-step."""

import json
from pathlib import Path
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
import yaml

from raptor_description.config import load_config
from raptor_description.ros.node import level_value
from raptor_description.ros.node import OK as OK_LEVEL
from raptor_description.ros.node import WARN as WARN_LEVEL
from raptor_dynamics.actuated_plant import build_plant, PlantConfig
from raptor_dynamics.hydraulics import HydraulicPlant, load_hydraulics
from raptor_dynamics.model import RaptorModel
from raptor_dynamics.plant import FixedStepPlant

NS = '/raptor'
PARAMS_FILE = Path(__file__).resolve().parents[1] / 'config' / 'sim_plant.yaml'
DEFAULT_HYDRAULICS = PARAMS_FILE.parent / 'hydraulics.yaml'
OK, WARN = level_value(OK_LEVEL), level_value(WARN_LEVEL)


def stamp_s(msg: JointState) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def stamp_ns(t) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


class Probe:
    def __init__(self, ros):
        self.ros = ros
        self.states: list[tuple[float, JointState]] = []
        self.diags: list[tuple[int, str, dict]] = []
        self.clock: list[float] = []
        ros.node.create_subscription(
            JointState,
            f'{NS}/joint_states',
            lambda m: self.states.append((time.monotonic(), m)),
            100,
        )
        ros.node.create_subscription(DiagnosticArray, '/diagnostics', self._diag, 10)
        ros.node.create_subscription(
            Clock, '/clock', lambda m: self.clock.append(stamp_ns(m.clock)), 100
        )
        self.pub = ros.node.create_publisher(Float64MultiArray, f'{NS}/effort_cmd', 10)

    def _diag(self, msg):
        for s in msg.status:
            if 'sim_plant' in s.name:
                self.diags.append(
                    (level_value(s.level), s.message, {kv.key: kv.value for kv in s.values})
                )

    def send(self, values):
        self.pub.publish(Float64MultiArray(data=[float(v) for v in values]))

    def send_until(self, values, predicate, timeout, what):
        """Publish `values` at ~50 Hz until `predicate()` holds (bounded)."""
        end = time.monotonic() + timeout
        while not predicate():
            assert time.monotonic() < end, f'timed out after {timeout} s waiting for {what}'
            self.send(values)
            self.ros.spin_for(0.02)

    def lockstep_step(self, tau, k: int) -> JointState:
        """Lock-step: send command k, return the state it advanced to (k control periods)."""
        self.states.clear()
        self.send(tau)
        want = k * 10_000_000  # control_period default 0.01 s
        self.ros.spin_until(
            lambda: any(stamp_ns(m.header.stamp) == want for _, m in self.states),
            5,
            f'joint_states after command {k}',
        )
        return next(m for _, m in self.states if stamp_ns(m.header.stamp) == want)

    def wait_subscribed(self):
        self.ros.spin_until(
            lambda: self.pub.get_subscription_count() > 0, 20, 'sim_plant subscribing effort_cmd'
        )


def start(ros, *params, params_file=False):
    args = ['sim_plant', '--ros-args', '-r', f'__ns:={NS}']
    if params_file:
        args += ['--params-file', str(PARAMS_FILE)]
    for p in params:
        args += ['-p', p]
    return ros.start(args)


def test_realtime_rate_watchdog_and_rejection(ros):
    probe = Probe(ros)
    proc = start(ros, 'publish_rate:=200.0', 'watchdog_timeout:=0.1')
    probe.wait_subscribed()
    ros.spin_until(lambda: len(probe.states) > 10, 20, 'first joint_states')
    tau = [0, 0, 0, 0, 0, 5.0]
    # Commands in at ~50 Hz for 2 s: joint states out at the configured rate.
    probe.states.clear()
    t0 = time.monotonic()
    probe.send_until(tau, lambda: time.monotonic() - t0 > 2.0, 3, '2 s of commands')
    wall = time.monotonic() - t0
    n = len(probe.states)
    assert 0.6 * 200 * wall <= n <= 1.3 * 200 * wall, f'{n} joint_states in {wall:.2f} s'
    first, last = probe.states[0][1], probe.states[-1][1]
    assert last.name == [f'raptor_joint{i}' for i in range(1, 7)] + ['raptor_jaw']
    # Integration keeps up with wall time (1 kHz steps, stamps = plant time on the ROS clock).
    plant_elapsed = stamp_s(last) - stamp_s(first)
    wall_elapsed = probe.states[-1][0] - probe.states[0][0]
    assert abs(plant_elapsed - wall_elapsed) < 0.2 * wall_elapsed
    assert np.allclose(last.effort[:6], tau)
    assert abs(last.velocity[5] - 5.0 / 50.0) < 0.01  # steady roll speed tau / b
    # Malformed commands and commands beyond the arm's limits: rejected, counted, never applied
    # (attack 2: 2x the shoulder's limit was saturated and applied).
    for bad in (
        [1.0] * 5,
        [0, 0, float('nan'), 0, 0, 0],
        [0, float('inf'), 0, 0, 0, 0],
        [0, 44000.0, 0, 0, 0, 0],
        [1e300, 0, 0, 0, 0, 0],
        [0, 4400.0, 0, 0, 0, 0],
        [0.0] * 1_000_000,  # 8 MB: refused unread (message_caps)
    ):
        probe.send(bad)
        ros.spin_for(0.01)
        probe.send(tau)
    ros.spin_for(0.05)
    assert all(np.all(np.isfinite(m.effort)) and len(m.effort) == 7 for _, m in probe.states)
    assert max(abs(e) for _, m in probe.states for e in m.effort) <= 5.0  # only tau applied
    probe.send_until(
        tau,
        lambda: any(
            d[2].get('rejected_non_finite') == '2'
            and d[2].get('rejected_wrong_length') == '2'
            and d[2].get('rejected_beyond_limit') == '3'
            for d in probe.diags
        ),
        5,
        'rejections in /diagnostics',
    )
    # WARN, or ERROR with the loop-rate problem first when this machine is loaded
    assert any(d[0] >= WARN and 'beyond-limit effort_cmd rejected' in d[1] for d in probe.diags)
    # Stale command: zero effort within the timeout (plus scheduling slack) and a WARN.
    trips_before = int(probe.diags[-1][2]['watchdog_trips'])
    probe.states.clear()
    stop_sending = time.monotonic()
    ros.spin_until(
        lambda: probe.states and np.allclose(probe.states[-1][1].effort, 0.0), 2, 'zero effort'
    )
    assert (
        probe.states[-1][0] - stop_sending < 0.1 + 0.3
    )  # timeout + scheduling slack on a loaded machine
    ros.spin_until(
        lambda: any(
            d[0] == WARN and 'watchdog' in d[1] and int(d[2]['watchdog_trips']) > trips_before
            for d in probe.diags
        ),
        5,
        f'watchdog WARN; got {probe.diags[-3:]}',
    )
    # Commands again: OK once more.
    probe.diags.clear()
    probe.send_until(tau, lambda: any(d[0] == OK for d in probe.diags), 5, 'OK again')
    assert proc.poll() is None, ros.log(proc)


def test_realtime_stale_action_brakes_at_start_up_and_after_a_stall(ros):
    """No effort_cmd yet.

    With stale_action brake the joints are held at the initial configuration while time runs (WARN
    'brakes on'); with zero_effort the arm falls under gravity in the same 0.5 s. After commands
    stop (a stalled controller) the watchdog brakes the moving arm where it is.
    """
    q0 = np.array(RaptorModel.default().q_init)
    probe = Probe(ros)
    for action in ('brake', 'zero_effort'):
        started = time.time()  # plant stamps are this process's epoch (system clock) + plant time

        def this_run(since: float = started) -> list[JointState]:
            """Return the states of the current process stamped from `since` on.

            Late deliveries of the previous one are older.
            """
            return [m for _, m in probe.states if stamp_s(m) >= since]

        def spin_plant_time(since: float, seconds: float, what: str) -> JointState:
            ros.spin_until(
                lambda: (
                    len(run := this_run(since)) > 1
                    and stamp_s(run[-1]) - stamp_s(run[0]) > seconds
                ),
                20,
                what,
            )
            return this_run(since)[-1]

        proc = start(ros, f'stale_action:={action}', 'watchdog_timeout:=0.1')
        last = spin_plant_time(started, 0.5, '0.5 s of joint_states')
        drift = np.max(np.abs(np.array(last.position[:6]) - q0))
        print(f'{action}: drift {drift:.3g} rad after 0.5 s without commands')
        if action == 'brake':
            assert drift == 0.0 and np.allclose(last.velocity, 0.0)
            ros.spin_until(
                lambda: any(
                    d[0] == WARN and 'no effort_cmd yet, brakes on' in d[1] for d in probe.diags
                ),
                5,
                'WARN brakes on',
            )
            # Zero-effort commands release the brakes: the arm moves; then the commands stop.
            probe.wait_subscribed()
            probe.send_until(
                [0.0] * 6,
                lambda: np.max(np.abs(np.array(this_run()[-1].position[:6]) - q0)) > 0.02,
                10,
                'the arm moving once commands arrive',
            )
            stalled = time.time()
            braked = spin_plant_time(
                stalled + 0.1 + 0.3, 0.3, '0.3 s of joint_states after the watchdog'
            )
            held = this_run(stalled + 0.1 + 0.3)
            spread = np.max(np.ptp([m.position[:6] for m in held], axis=0))
            print(f'brake after a stall: {len(held)} states, position spread {spread:.3g} rad')
            assert (
                spread == 0.0
                and np.allclose(braked.velocity, 0.0)
                and np.allclose(braked.effort, 0.0)
            )
            ros.spin_until(
                lambda: any(
                    d[0] == WARN and 'watchdog: no valid effort_cmd, brakes on' in d[1]
                    for d in probe.diags
                ),
                5,
                'WARN watchdog brakes on',
            )
        else:
            assert drift > 0.05  # falls: 0.5 s of gravity on the damped shoulder and elbow
        ros.stop(proc)
        probe.states.clear()


def test_lockstep_holds_the_start_back_until_enough_subscribers_are_matched(ros):
    """lockstep_wait_for_subscribers 2.

    With only the probe listening no state comes out; a second subscription (a controller, a
    recorder) starts the t = 0 re-publishing.
    """
    probe = Probe(ros)
    proc = start(ros, 'clock_mode:=lockstep', 'lockstep_wait_for_subscribers:=2')
    probe.wait_subscribed()
    ros.spin_until(
        lambda: probe.pub.get_subscription_count() > 0 and probe.diags, 20, 'the plant up'
    )
    ros.spin_for(1.0)  # ten re-publish periods
    assert not probe.states, f'{len(probe.states)} states before the second subscriber'
    second = ros.node.create_subscription(JointState, f'{NS}/joint_states', lambda m: None, 10)
    ros.spin_until(lambda: len(probe.states) >= 2, 20, 'the t = 0 state once two are matched')
    assert all(stamp_s(m) == 0.0 for _, m in probe.states)
    ros.node.destroy_subscription(second)
    assert proc.poll() is None, ros.log(proc)


def test_lockstep_advances_exactly_one_control_period_per_command(ros):
    probe = Probe(ros)
    proc = start(ros, 'clock_mode:=lockstep', 'disturbance_amplitude:=0.1', params_file=True)
    probe.wait_subscribed()
    # Before the first command: the t = 0 state is re-published every 0.1 s.
    ros.spin_until(lambda: len(probe.states) >= 3, 10, 're-published initial state')
    assert all(stamp_s(m) == 0.0 for _, m in probe.states)
    model = RaptorModel.default()
    np.testing.assert_allclose(probe.states[-1][1].position[:6], model.q_init)
    batch = FixedStepPlant(model, disturbance=lambda t: np.full(6, 0.1 * np.sin(t)))
    batch.reset(model.q_init)
    rng = np.random.default_rng(0)
    for k in range(1, 51):
        tau = rng.uniform(-20, 20, 6)
        probe.states.clear()
        probe.clock.clear()
        probe.send(tau)
        want = k * 10_000_000  # control_period default 0.01 s
        ros.spin_until(
            lambda: (
                want in probe.clock
                and any(stamp_ns(m.header.stamp) == want for _, m in probe.states)
            ),
            5,
            f'joint_states and /clock after command {k}',
        )
        # Only the new time (and, racing the first command, the re-published t = 0) is seen.
        allowed = {want, 0} if k == 1 else {want}
        assert set(probe.clock) <= allowed
        assert {stamp_ns(m.header.stamp) for _, m in probe.states} <= allowed
        msg = probe.states[-1][1]
        batch.advance(tau, 0.01)
        np.testing.assert_allclose(msg.position[:6], batch.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(msg.effort[:6], batch.applied_effort, rtol=0, atol=1e-12)
    probe.send([1.0, 2.0])  # rejected: no advance
    ros.spin_for(0.3)
    assert stamp_ns(probe.states[-1][1].header.stamp) == 50 * 10_000_000
    assert proc.poll() is None, ros.log(proc)


def test_lockstep_max_speed_caps_sim_time_against_wall_time(ros):
    """lockstep_max_speed 0.5: answered at once, the pair still runs at half of real time.

    Unpaced, the probe's round trip (about 1 ms) would run sim time several times faster than
    wall time.
    """
    probe = Probe(ros)
    proc = start(ros, 'clock_mode:=lockstep', 'lockstep_max_speed:=0.5')
    probe.wait_subscribed()
    ros.spin_until(lambda: probe.states, 10, 'the t = 0 state')
    answered = [0]

    def answer_each_new_state() -> bool:
        if len(probe.states) > answered[0]:
            answered[0] = len(probe.states)
            probe.send(np.zeros(6))
        return stamp_s(probe.states[-1][1]) >= 1.0

    ros.spin_until(answer_each_new_state, 30, '1 s of sim time')
    moving = [(wall, stamp_s(m)) for wall, m in probe.states if stamp_s(m) > 0.0]
    (w0, s0), (w1, s1) = moving[0], moving[-1]
    speed = (s1 - s0) / (w1 - w0)
    print(f'lock-step at max speed 0.5: {s1 - s0:.2f} s of sim time in {w1 - w0:.2f} s of wall')
    assert 0.25 < speed <= 0.5 * 1.05, speed
    assert proc.poll() is None, ros.log(proc)


def test_lockstep_linear_valve_actuator_matches_the_batch_valve_model(ros, tmp_path):
    probe = Probe(ros)
    proc = start(ros, 'clock_mode:=lockstep', 'actuator:=linear_valve', params_file=True)
    probe.wait_subscribed()
    ros.spin_until(lambda: len(probe.states) >= 1, 10, 'initial state')
    model = RaptorModel.default()
    batch = HydraulicPlant(model, load_hydraulics(model.cfg))
    batch.reset(model.q_init)
    ideal = FixedStepPlant(model)
    ideal.reset(model.q_init)
    tau = np.array([600.0, 1200.0, 400.0, 100.0, 60.0, 60.0])  # above the dead band on every joint
    for k in range(1, 31):
        msg = probe.lockstep_step(tau, k)
        batch.advance(tau, 0.01)
        ideal.advance(tau, 0.01)
        np.testing.assert_allclose(
            msg.position[:6], batch.q, rtol=0, atol=1e-12
        )  # the jaw is the seventh
        np.testing.assert_allclose(msg.effort[:6], batch.applied_effort, rtol=0, atol=1e-12)
    # The valves are not the torque source: lagged, damped by the flow limit.
    assert np.abs(batch.q - ideal.q).max() > 1e-3
    ros.spin_until(
        lambda: any(
            v.get('actuator') == 'linear_valve' and 'relief_hits' in v for _, _, v in probe.diags
        ),
        5,
        'diagnostics with the hydraulic actuator',
    )
    bad_file = tmp_path / 'bad.yaml'
    bad_file.write_text('dead_band: 0.9\n')
    refused = start(ros, 'actuator:=linear_valve', f'hydraulics_file:={bad_file}')
    refused.wait(timeout=20)
    assert refused.returncode != 0
    assert 'dead_band' in ros.log(refused)
    assert proc.poll() is None, ros.log(proc)


def test_bad_parameters_are_refused(ros, tmp_path):
    """Each refused at start with the key named; none of them publishes a state."""
    arm = yaml.safe_load(DEFAULT_HYDRAULICS.read_text())
    arm['joints']['raptor_joint3']['bulk_modulus'] = 0.0
    no_oil = tmp_path / 'no_oil.yaml'
    no_oil.write_text(yaml.safe_dump(arm))
    probe = Probe(ros)
    refused = [
        (start(ros, 'control_period:=0.0025'), 'control_period'),  # not a multiple of dt
        (start(ros, 'initial_configuration:=[0.0, 0.0, 0.0, 0.0, -1.57, 9.0]'), 'initial_config'),
        (
            start(ros, 'payload:=250.0'),
            "parameter payload: 250.0 refused (250 kg is outside 0 .. 227 kg (the arm's rated",
        ),
        (start(ros, 'payload:=-1.0'), 'parameter payload: -1.0 refused (-1 kg is outside'),
        (start(ros, 'watchdog_timeout:=10.0'), 'watchdog_timeout'),  # attack 5: over 0.5 s
        (
            start(ros, 'actuator:=hydraulic', f'hydraulics_file:={no_oil}'),
            'raptor_joint3',
        ),
    ]
    for proc, reason in refused:
        proc.wait(timeout=20)
        assert proc.returncode != 0
        assert reason in ros.log(proc), ros.log(proc)
    assert 'bulk_modulus' in ros.log(refused[-1][0])
    ros.spin_for(0.2)
    assert not probe.states and not probe.diags  # nothing started


def test_lockstep_hydraulic_arm_publishes_pressures_and_their_torque(ros):
    """Actuator hydraulic, 20 kg at the tool: the batch HydraulicArm step for step.

    joint_states effort is the torque of the chamber pressures (not the demand);
    hydraulic_pressures carries those pressures, joint x chamber.
    """
    pressures: list[Float64MultiArray] = []
    ros.node.create_subscription(
        Float64MultiArray, f'{NS}/hydraulic_pressures', pressures.append, 100
    )
    probe = Probe(ros)
    proc = start(
        ros, 'clock_mode:=lockstep', 'actuator:=hydraulic', 'payload:=20.0', params_file=True
    )
    probe.wait_subscribed()
    ros.spin_until(lambda: probe.states and pressures, 10, 'the t = 0 state and pressures')
    layout = pressures[-1].layout
    assert [(d.label, d.size, d.stride) for d in layout.dim] == [
        ('joint', 6, 12),
        ('chamber', 2, 2),
    ]
    batch = build_plant(PlantConfig('hydraulic'), load_config(), payload=20.0)
    np.testing.assert_array_equal(pressures[-1].data, batch.pressures.ravel())
    rng = np.random.default_rng(1)
    scale = np.array([1.0, 1.0, 1.0, 0.3, 0.2, 0.2])  # the wrist's smaller torques
    for k in range(1, 21):
        tau = batch.model.gravity(batch.q) + rng.uniform(-100.0, 100.0, 6) * scale
        msg = probe.lockstep_step(tau, k)
        batch.advance(tau, 0.01)
        np.testing.assert_allclose(msg.position[:6], batch.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(msg.effort[:6], batch.actuator_torque, rtol=0, atol=1e-9)
        ros.spin_until(
            lambda: np.array_equal(pressures[-1].data, batch.pressures.ravel()),
            5,
            f'the pressures of step {k}',
        )
    assert np.abs(batch.actuator_torque - tau).max() > 1.0  # pressures' torque, not the demand
    ros.spin_until(
        lambda: any(
            v.get('actuator') == 'hydraulic'
            and v.get('payload_kg') == '20'
            and len(json.loads(v.get('peak_pressures_mpa', '[]'))) == 6
            and 'pump_saturated_s' in v
            for _, _, v in probe.diags
        ),
        5,
        'diagnostics of the hydraulic arm',
    )
    assert proc.poll() is None, ros.log(proc)


def test_realtime_hydraulic_arm_closes_its_valves_when_stale(ros):
    """No effort_cmd: stale_action brake is a hydraulic lock, not a freeze.

    The trapped oil holds the arm, 30 kg at the tool (the wrist pitch at 195 of its 250 N m),
    within a few mrad while time runs, and joint_states effort is the pressures' torque carrying
    gravity (a frozen ideal arm reports 0).
    """
    q0 = np.array(RaptorModel.default().q_init)
    probe = Probe(ros)
    proc = start(ros, 'actuator:=hydraulic', 'payload:=30.0')
    ros.spin_until(
        lambda: (
            len(probe.states) > 1
            and stamp_s(probe.states[-1][1]) - stamp_s(probe.states[0][1]) > 1.0
        ),
        20,
        '1 s of joint_states',
    )
    last = probe.states[-1][1]
    drift = np.abs(np.array(last.position[:6]) - q0)
    gravity = RaptorModel.from_config(load_config(), payload=30.0).gravity(last.position[:6])
    print(f'locked for 1 s, 30 kg: drift {drift.max():.3g} rad, effort {last.effort[:6]}')
    assert 0.0 < drift.max() < 5e-3
    np.testing.assert_allclose(last.effort[:6], gravity, rtol=0.05, atol=5.0)
    ros.spin_until(
        lambda: any(
            d[0] == WARN and 'no effort_cmd yet, valves closed' in d[1] for d in probe.diags
        ),
        5,
        'WARN valves closed',
    )
    assert proc.poll() is None, ros.log(proc)


def test_jaw_opens_closes_stops_at_its_limits_and_when_the_command_goes_stale(ros):
    """Check the jaw: it opens, closes and stops at its limits, and when the command goes stale.

    gripper_cmd +1 opens the jaw at its speed up to the upper limit, -1 closes it down to the
    lower; commands stop -> the jaw stops within gripper_timeout; NaN and out-of-range commands
    never move it.
    """
    jaw = load_config().jaw
    probe = Probe(ros)
    grip = ros.node.create_publisher(Float64, f'{NS}/gripper_cmd', 10)
    start(ros, 'publish_rate:=100.0')
    probe.wait_subscribed()
    ros.spin_until(
        lambda: grip.get_subscription_count() > 0 and probe.states,
        20,
        'sim_plant subscribing gripper_cmd',
    )

    def opening() -> float:
        m = probe.states[-1][1]
        return m.position[m.name.index(jaw.name)]

    def drive(u: float, predicate, timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not predicate():
            assert time.monotonic() < end, (
                f'timed out after {timeout} s waiting for {what}: opening {opening()}'
            )
            grip.publish(Float64(data=u))
            ros.spin_for(0.02)

    assert opening() == pytest.approx(jaw.initial_opening)
    t0 = time.monotonic()
    drive(1.0, lambda: opening() > 0.5 * jaw.position_upper, 10, 'half open')
    rate = (opening() - jaw.initial_opening) / (time.monotonic() - t0)
    assert 0.4 * jaw.velocity < rate <= 1.05 * jaw.velocity, f'opened at {rate} m/s'
    drive(1.0, lambda: opening() >= jaw.position_upper, 10, 'fully open')
    probe.states.clear()
    drive(1.0, lambda: len(probe.states) > 30, 5, 'held open')
    assert max(m.position[6] for _, m in probe.states) == pytest.approx(
        jaw.position_upper
    )  # stops at its limit
    assert probe.states[-1][1].velocity[6] == 0.0
    drive(-1.0, lambda: opening() < 0.7 * jaw.position_upper, 10, 'closing')
    # Stale: no more commands -> the jaw stops within gripper_timeout (plus slack).
    stopped_sending = time.monotonic()
    ros.spin_until(
        lambda: probe.states[-1][1].velocity[6] == 0.0 or opening() <= jaw.position_lower,
        3,
        'the jaw stopping',
    )
    ros.spin_for(0.3)
    probe.states.clear()
    ros.spin_until(lambda: len(probe.states) > 20, 5, 'joint_states while stale')
    still = [m.position[6] for _, m in probe.states]
    assert max(still) - min(still) < 1e-9, (
        f'the jaw moved on a stale command: {still[:3]}..{still[-3:]}'
    )
    assert time.monotonic() - stopped_sending > 0.2
    # Bad commands: refused and counted, the jaw does not move.
    held = opening()
    for bad in (float('nan'), float('inf'), 1.5, -1e9):
        grip.publish(Float64(data=bad))
        ros.spin_for(0.02)
    ros.spin_until(
        lambda: any(
            d[2].get('gripper_rejected_non_finite') == '2'
            and d[2].get('gripper_rejected_out_of_range') == '2'
            for d in probe.diags
        ),
        5,
        'gripper rejections on /diagnostics',
    )
    assert opening() == pytest.approx(held, abs=1e-12)
    drive(-1.0, lambda: opening() <= jaw.position_lower, 10, 'fully closed')
    probe.states.clear()
    drive(-1.0, lambda: len(probe.states) > 30, 5, 'held closed')
    assert min(m.position[6] for _, m in probe.states) == pytest.approx(jaw.position_lower)


def test_a_second_effort_cmd_writer_brakes_the_arm_and_names_both_writers(ros):
    """Attack 2: a second writer interleaving zeros let joint 2 fall; now the plant brakes."""
    import rclpy

    probe = Probe(ros)
    proc = start(ros, 'stale_action:=zero_effort', 'watchdog_timeout:=0.1')
    probe.wait_subscribed()
    gravity = [0.0] * 6  # the legitimate writer holds nothing up: the arm moves under gravity
    probe.send_until(gravity, lambda: len(probe.states) > 20, 20, 'joint_states')
    intruder = rclpy.create_node('intruder', context=ros.context)
    ros.executor.add_node(intruder)
    zeros = intruder.create_publisher(Float64MultiArray, f'{NS}/effort_cmd', 10)

    def fault() -> dict | None:  # the first status naming both (discovery may name one late)
        return next(
            (d for d in probe.diags if 'intruder' in d[2].get('writer_fault_effort_cmd', '')),
            None,
        )

    end = time.monotonic() + 10
    while fault() is None:
        assert time.monotonic() < end, f'no one-writer fault; got {probe.diags[-2:]}'
        probe.send(gravity)
        zeros.publish(Float64MultiArray(data=[0.0] * 6))
        ros.spin_for(0.02)
    level, message, values = fault()
    assert level == 2 and message.startswith('FAULT 2 writers on /raptor/effort_cmd')
    assert values['writer_fault_effort_cmd'].endswith(f'/intruder, /{ros.node.get_name()}'), values
    # Brakes on: the joints stay where they are while both keep sending.
    ros.spin_for(0.1)
    held = np.array(probe.states[-1][1].position[:6])
    probe.send_until(
        gravity,
        lambda: stamp_s(probe.states[-1][1]) > stamp_s(probe.states[-30][1]) + 0.25,
        5,
        '0.25 s of joint_states',
    )
    assert np.array_equal(np.array(probe.states[-1][1].position[:6]), held)
    assert np.allclose(probe.states[-1][1].velocity[:6], 0.0)
    # Latched: after the intruder has gone the arm stays braked (a restart clears it).
    ros.executor.remove_node(intruder)
    intruder.destroy_node()
    probe.send_until(
        gravity,
        lambda: probe.diags[-1][2].get('writers_effort_cmd') == f'/{ros.node.get_name()}',
        10,
        'one writer again',
    )
    assert probe.diags[-1][0] == 2 and int(probe.diags[-1][2]['rejected_second_writer']) > 0
    assert np.array_equal(np.array(probe.states[-1][1].position[:6]), held)
    assert proc.poll() is None, ros.log(proc)


def test_a_second_valve_cmd_writer_closes_the_valves_for_good_and_names_both_writers(ros):
    """valve_cmd (the actuator experiments) has one writer, as effort_cmd: a second one holds."""
    import rclpy

    probe = Probe(ros)
    valve = ros.node.create_publisher(Float64MultiArray, f'{NS}/valve_cmd', 10)
    proc = start(ros, 'actuator:=hydraulic')
    ros.spin_until(lambda: valve.get_subscription_count() > 0 and probe.states, 20, 'sim_plant')
    u = Float64MultiArray(data=[0.18, 0.0, 0.0, 0.0, 0.0, 0.0])

    def q() -> np.ndarray:
        return np.array(probe.states[-1][1].position[:6])

    def send_until(pred, timeout, what, *others):
        end = time.monotonic() + timeout
        while not pred():
            assert time.monotonic() < end, f'timed out after {timeout} s waiting for {what}'
            for pub in (valve, *others):
                pub.publish(u)
            ros.spin_for(0.02)

    def fault() -> dict | None:  # the first status naming both (discovery may name one late)
        return next(
            (d for d in probe.diags if 'intruder' in d[2].get('writer_fault_valve_cmd', '')),
            None,
        )

    q0 = q()
    send_until(lambda: q()[0] - q0[0] > 0.02, 10, 'the valve moving joint 1')
    intruder = rclpy.create_node('intruder', context=ros.context)
    ros.executor.add_node(intruder)
    second = intruder.create_publisher(Float64MultiArray, f'{NS}/valve_cmd', 10)
    send_until(lambda: fault() is not None, 10, 'the one-writer fault', second)
    level, message, values = fault()
    assert level == 2 and message.startswith('FAULT 2 writers on /raptor/valve_cmd'), message
    assert 'valves closed' in message
    assert values['writer_fault_valve_cmd'].endswith(f'/intruder, /{ros.node.get_name()}'), values
    # Valves closed (a hydraulic lock): joint 1 at 0.18 opening would run on at about 0.2 rad/s.
    # The locked joint rings on its oil spring (a few mrad, settled within about 0.7 s).
    t0 = time.monotonic()
    send_until(lambda: time.monotonic() - t0 > 0.8, 5, '0.8 s of both writers', second)
    held = q()
    t0 = time.monotonic()
    send_until(lambda: time.monotonic() - t0 > 0.5, 5, '0.5 s more of both writers', second)
    assert abs(q()[0] - held[0]) < 3e-3, q() - held
    # Latched: after the intruder has gone the valves stay closed (a restart clears it).
    ros.executor.remove_node(intruder)
    intruder.destroy_node()
    send_until(
        lambda: probe.diags[-1][2].get('writers_valve_cmd') == f'/{ros.node.get_name()}',
        10,
        'one writer again',
    )
    assert probe.diags[-1][0] == 2 and int(probe.diags[-1][2]['rejected_second_writer']) > 0
    assert abs(q()[0] - held[0]) < 3e-3, q() - held
    assert proc.poll() is None, ros.log(proc)


def test_a_second_gripper_cmd_writer_stops_the_jaw_for_good_and_names_both_writers(ros):
    """One writer of gripper_cmd (trajectory_controller): a second one stops the jaw."""
    import rclpy

    jaw = load_config().jaw
    probe = Probe(ros)
    grip = ros.node.create_publisher(Float64, f'{NS}/gripper_cmd', 10)
    proc = start(ros, 'publish_rate:=100.0')
    probe.wait_subscribed()
    ros.spin_until(lambda: grip.get_subscription_count() > 0 and probe.states, 20, 'sim_plant up')

    def opening() -> float:
        m = probe.states[-1][1]
        return m.position[m.name.index(jaw.name)]

    def fault() -> dict | None:  # the first status naming both (discovery may name one late)
        return next(
            (d for d in probe.diags if 'intruder' in d[2].get('writer_fault_gripper_cmd', '')),
            None,
        )

    intruder = rclpy.create_node('intruder', context=ros.context)
    ros.executor.add_node(intruder)
    second = intruder.create_publisher(Float64, f'{NS}/gripper_cmd', 10)
    end = time.monotonic() + 10
    while fault() is None:
        assert time.monotonic() < end, f'no one-writer fault; got {probe.diags[-2:]}'
        grip.publish(Float64(data=1.0))
        second.publish(Float64(data=1.0))
        ros.spin_for(0.02)
    level, message, values = fault()
    assert (
        level == 2
        and 'FAULT 2 writers on /raptor/gripper_cmd' in message
        and 'jaw stopped' in message
    )
    assert values['writer_fault_gripper_cmd'].endswith(f'/intruder, /{ros.node.get_name()}')
    # Stopped for good: the legitimate writer's +1 no longer opens it, after the intruder left too.
    ros.executor.remove_node(intruder)
    intruder.destroy_node()
    # The jaw's speed decays on its time constant to the valve's dead band, then it stands still.
    previous = opening()
    end = time.monotonic() + 3.0
    while True:
        ros.spin_for(0.1)
        stopped = opening()
        if stopped == previous:
            break
        assert time.monotonic() < end, f'the jaw is still moving: {previous} -> {stopped} m'
        previous = stopped
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        grip.publish(Float64(data=1.0))
        ros.spin_for(0.02)
    assert opening() == pytest.approx(stopped, abs=1e-9) and stopped < jaw.position_upper
    assert int(probe.diags[-1][2]['rejected_second_writer']) > 0
    assert proc.poll() is None, ros.log(proc)
