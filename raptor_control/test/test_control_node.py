"""smc_controller as its own process: against sim_plant, against a probe plant, in lock-step."""

import os
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from raptor_control.experiments.scenarios import hold, run_sampled
from raptor_control.law_factory import make_law
from raptor_description.config import load_config
from raptor_description.joint_order import joint_vector
from raptor_description.ros.node import ERROR as _ERROR
from raptor_description.ros.node import level_value
from raptor_dynamics.model import RaptorModel
from raptor_dynamics.plant import FixedStepPlant

NAMES = [f'raptor_joint{i}' for i in range(1, 7)]
Q_INIT = RaptorModel.default().q_init
ERROR = level_value(_ERROR)
DEPTH = 10000  # a lock-step plant can outrun the probe: keep every message


ARM_JOINTS = load_config().joints.names


def arm_positions(msg) -> np.ndarray:
    """Return the six arm joints of a joint_states message by name (sim_plant adds the jaw)."""
    return joint_vector(ARM_JOINTS, msg.name, msg.position)


class Probe:
    """Records joint_states, effort_cmd and the controller's diagnostics with arrival times.

    Arrival times on the probe's clock.
    """

    def __init__(self, ros, ns='/raptor'):
        self.ros, self.ns = ros, ns
        self.states, self.efforts, self.diags = [], [], []
        n = ros.node
        n.create_subscription(
            JointState,
            f'{ns}/joint_states',
            lambda m: self.states.append((time.monotonic(), m)),
            DEPTH,
        )
        n.create_subscription(
            Float64MultiArray,
            f'{ns}/effort_cmd',
            lambda m: self.efforts.append((time.monotonic(), m)),
            DEPTH,
        )
        n.create_subscription(DiagnosticArray, '/diagnostics', self._diag, 50)
        self.setpoint_pub = n.create_publisher(JointTrajectory, f'{ns}/joint_setpoint', 10)

    def _diag(self, msg):
        """(probe arrival time, level, message, values, controller stamp [s])."""
        for s in msg.status:
            if s.name == f'{self.ns}/smc_controller':
                self.diags.append(
                    (
                        time.monotonic(),
                        level_value(s.level),
                        s.message,
                        {kv.key: kv.value for kv in s.values},
                        stamp_s(msg),
                    )
                )

    def send_setpoint(self, q, qd=()):
        msg = JointTrajectory(joint_names=NAMES)
        msg.points = [JointTrajectoryPoint(positions=list(q), velocities=list(qd))]
        self.setpoint_pub.publish(msg)

    def q(self):
        return arm_positions(self.states[-1][1])


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def start_controller(ros, *params, ns='/raptor'):
    args = ['smc_controller', '--ros-args', '-r', f'__ns:={ns}']
    for p in params:
        args += ['-p', p]
    return ros.start(args)


def test_malformed_duplicate_and_position_only_states(ros):
    probe = Probe(ros, '/probe_plant')
    ctrl = start_controller(ros, ns='/probe_plant')
    pub = ros.node.create_publisher(JointState, '/probe_plant/joint_states', 10)
    ros.spin_until(lambda: pub.get_subscription_count() > 1, 20, 'controller subscribed')

    def send(k, q, velocity=(), names=NAMES):
        msg = JointState(name=list(names), position=list(q), velocity=list(velocity))
        msg.header.stamp.sec, msg.header.stamp.nanosec = 100 + k // 500, (k % 500) * 2_000_000
        pub.publish(msg)
        ros.spin_for(0.02)

    k = 0
    while not probe.efforts:  # until discovery has matched effort_cmd both ways
        assert k < 500, 'no effort_cmd'
        send(k, Q_INIT)
        k += 1
    ros.spin_for(0.2)
    n0 = len(probe.efforts)
    for k in range(
        k, k + 20
    ):  # position only -> the observer's velocity is used; one command each
        send(k, Q_INIT)
        ros.spin_until(lambda: len(probe.efforts) == n0 + 1, 2, 'the command for this state')
        n0 += 1
    n0 -= 20
    send(k, Q_INIT)  # duplicate stamp: no command
    send(k + 1, [np.nan] + list(Q_INIT[1:]))  # malformed: no command, ERROR
    ros.spin_until(
        lambda: probe.diags and probe.diags[-1][1] == ERROR, 3, 'ERROR for malformed state'
    )
    assert 'malformed' in probe.diags[-1][2]
    send(k + 2, Q_INIT, velocity=[0.0] * 5)  # wrong velocity length
    send(k + 3, Q_INIT, names=NAMES[::-1][:5] + ['bogus'])
    ros.spin_for(0.2)
    assert len(probe.efforts) == n0 + 20
    send(k + 4, Q_INIT, velocity=[0.0] * 6)  # valid again: commands resume
    ros.spin_until(lambda: len(probe.efforts) == n0 + 21, 3, 'command after recovery')
    ros.spin_until(lambda: probe.diags[-1][3]['malformed_states'] == '3', 3, 'counters')
    values = probe.diags[-1][3]
    assert values['duplicate_states'] == '1' and values['out_of_order_states'] == '0'
    assert np.all(np.isfinite(probe.efforts[-1][1].data)) and len(probe.efforts[-1][1].data) == 6
    # Gains and limits are validated on set: a refused request changes nothing.
    client = ros.node.create_client(SetParameters, '/probe_plant/smc_controller/set_parameters')
    assert client.wait_for_service(timeout_sec=5.0)

    def set_param(name, value, kind):
        pv = ParameterValue(type=kind)
        setattr(
            pv,
            {
                ParameterType.PARAMETER_DOUBLE: 'double_value',
                ParameterType.PARAMETER_STRING: 'string_value',
                ParameterType.PARAMETER_DOUBLE_ARRAY: 'double_array_value',
            }[kind],
            value,
        )
        future = client.call_async(
            SetParameters.Request(parameters=[Parameter(name=name, value=pv)])
        )
        ros.spin_until(future.done, 5, f'set {name}')
        return future.result().results[0]

    assert not set_param('reaching_per_period', 0.95, ParameterType.PARAMETER_DOUBLE).successful
    assert not set_param('law', 'pid', ParameterType.PARAMETER_STRING).successful
    refused = set_param('effort_limit', [1e4] * 6, ParameterType.PARAMETER_DOUBLE_ARRAY)
    assert not refused.successful and 'effort_limit' in refused.reason
    # The loop's gains change only once the controller has stopped commanding (1 s without).
    ros.spin_until(lambda: probe.diags[-1][1] == ERROR, 3, 'ERROR on stale joint_states')
    ros.spin_for(1.1)
    assert set_param('k_switch', 2.0, ParameterType.PARAMETER_DOUBLE).successful
    assert ctrl.poll() is None, ros.log(ctrl)


def probe_plant(ros, *params):
    """smc_controller in /probe_plant, held still at Q_INIT + 0.01 by a 100 Hz joint_states timer.

    Returns the probe, the controller's process and the timer.
    """
    probe = Probe(ros, '/probe_plant')
    ctrl = start_controller(ros, *params, ns='/probe_plant')
    pub = ros.node.create_publisher(JointState, '/probe_plant/joint_states', 10)
    ros.spin_until(lambda: pub.get_subscription_count() > 1, 20, 'controller subscribed')

    def send_state():
        msg = JointState(name=NAMES, position=list(Q_INIT + 0.01), velocity=[0.0] * 6)
        msg.header.stamp = ros.node.get_clock().now().to_msg()
        pub.publish(msg)

    return probe, ctrl, ros.node.create_timer(0.01, send_state)


def test_stale_setpoint_and_stale_states_with_a_probe_plant(ros):
    """Wall-clock rules.

    Setpoint stale -> hold within 0.1 s; no joint_states -> ERROR within 0.1 s.
    """
    probe, ctrl, timer = probe_plant(ros, 'setpoint_timeout:=0.2')
    ros.spin_until(
        lambda: probe.efforts and probe.diags and probe.diags[-1][1] != ERROR, 10, 'commands'
    )
    target = Q_INIT + 0.2
    probe.send_setpoint(target)
    ros.spin_until(lambda: probe.diags[-1][3]['mode'] == 'setpoint', 5, 'setpoint mode')
    ros.spin_until(lambda: probe.diags[-1][3]['mode'] == 'hold', 5, 'hold')
    # Stamps of the controller's own transition reports (its clock, free of the probe's delays):
    # the first joint state after the setpoint's receipt -> 'setpoint', the first after expiry ->
    # 'hold'.
    modes = [(d[4], d[3]['mode']) for d in probe.diags]
    entered = next(t for t, m in modes if m == 'setpoint')
    held = next(t for t, m in modes if m == 'hold' and t > entered)
    assert held - entered < 0.2 + 0.1
    # In hold the error is measured against the position latched then: zero here.
    ros.spin_until(lambda: probe.diags[-1][3]['error'] == str([0.0] * 6), 2, 'zero hold error')
    ros.node.destroy_timer(timer)
    ros.spin_until(lambda: probe.diags[-1][1] == ERROR, 2, 'ERROR on stale joint_states')
    last_state = max(stamp_s(m) for _, m in probe.states)
    error_at = next(d[4] for d in probe.diags if d[1] == ERROR and d[4] > last_state)
    assert 'stale' in probe.diags[-1][2]
    assert error_at - last_state < 0.1  # 0.05 s timeout checked every 10 ms
    assert_commands_stopped(ros, probe)
    assert probe.diags[-1][1] == ERROR and ctrl.poll() is None, ros.log(ctrl)


def assert_commands_stopped(ros, probe: Probe) -> None:
    """No command without a new joint state: effort_cmd goes quiet and stays quiet.

    The probe may still be draining commands sent before the joint states stopped (a lock-step
    pair runs ahead of it, seconds on a loaded machine), so it first waits up to 5 s for 0.3 s
    without one; a controller that kept commanding never gets there.
    """
    ros.spin_until(
        lambda: time.monotonic() - probe.efforts[-1][0] > 0.3, 5.0, 'effort_cmd to stop'
    )
    n_efforts = len(probe.efforts)
    ros.spin_for(0.3)
    assert len(probe.efforts) == n_efforts


def test_lockstep_closed_loop_with_sim_plant(ros):
    """Lock-step (deterministic whatever the machine load).

    Hold, track a setpoint stream, stale rules.
    """
    probe = Probe(ros)
    plant = ros.start(
        [
            'sim_plant',
            '--ros-args',
            '-r',
            '__ns:=/raptor',
            '-p',
            'clock_mode:=lockstep',
            '-p',
            'actuator_gain:=0.8',
            '-p',
            'lockstep_max_speed:=2.0',
        ]
    )
    # The lock-step pair runs sim time at most twice as fast as wall time: unpaced, beside a CPU
    # hog, it outran the probe, which builds the setpoint stream from the states it has seen, by
    # more than the stream's horizon. Discovery is slow on a loaded machine: the probe must see
    # the plant before the controller starts it (the t = 0 state is re-sent until then), and the
    # controller's endpoints before it sends setpoints or reads diagnostics (else they are lost).
    ros.spin_until(lambda: probe.states, 30, "the plant's t = 0 state")
    ctrl = start_controller(ros, 'use_sim_time:=true', 'setpoint_timeout:=0.2')
    sim_time = lambda: stamp_s(probe.states[-1][1]) if probe.states else 0.0  # noqa: E731
    ros.spin_until(lambda: sim_time() >= 0.6, 60, '0.6 s of lock-step time')
    ros.spin_until(
        lambda: probe.setpoint_pub.get_subscription_count() > 0 and probe.diags and probe.efforts,
        30,
        "the controller's setpoint subscription, diagnostics and effort_cmd",
    )
    # 1. Holds the initial pose (no setpoint yet; K = 0.8 uncompensated) and is the batch runner's
    # loop to rounding.
    plant_model = FixedStepPlant(RaptorModel.default(), 1e-3, actuator_gain=0.8)
    plant_model.reset(Q_INIT)
    period = 0.01  # both nodes' default control_period (the 100 Hz loop)
    run = run_sampled(
        make_law('discrete', RaptorModel.default(), period), plant_model, hold(Q_INIT), 0.6, period
    )
    graph = {round(stamp_s(m) / period): arm_positions(m) for _, m in probe.states}
    compared = [np.max(np.abs(graph[k] - run.q[k])) for k in range(len(run.t)) if k in graph]
    assert len(compared) > 50 and max(compared) < 1e-6
    assert np.max(np.abs(run.q - Q_INIT)) > 1e-7  # not a trivial comparison
    # K = 0.8 uncompensated: at 100 Hz the integral takes the 20 % shortfall out within the run.
    assert np.max(np.abs(probe.q() - Q_INIT)) < 5e-3
    # 2. Tracks a stream of multi-point setpoints: every 0.2 s (sim) one message of 250 points
    #    20 ms apart (5 s ahead: the lock-step pair runs faster than real time and a busy probe may
    #    lag it by seconds).
    amp, w = np.array([0.1, 0.05, -0.05, 0.1, 0.1, 0.1]), 2.0
    # The sine starts 2 s (sim) after the probe's view of the time: the controller, ahead of the
    # probe by up to that much, gets it before it starts instead of a step into a running sine.
    t0 = sim_time() + 2.0
    desired = lambda t: Q_INIT + amp * np.sin(w * max(t - t0, 0.0))  # noqa: E731
    velocity = lambda t: amp * w * np.cos(w * (t - t0)) if t >= t0 else np.zeros(6)  # noqa: E731
    next_send = sim_time()
    while sim_time() < t0 + 1.2:
        if sim_time() >= next_send:
            start = sim_time()
            msg = JointTrajectory(joint_names=NAMES)
            msg.header.stamp.sec, msg.header.stamp.nanosec = (
                int(start),
                int(round((start % 1) * 1e9)),
            )
            for i in range(250):
                tp = start + 0.02 * i
                pt = JointTrajectoryPoint(
                    positions=list(desired(tp)), velocities=list(velocity(tp))
                )
                pt.time_from_start.sec, pt.time_from_start.nanosec = divmod(
                    20_000_000 * i, 1_000_000_000
                )
                msg.points.append(pt)
            probe.setpoint_pub.publish(msg)
            next_send, stream_end = start + 0.2, start + 4.98
        ros.spin_for(0.005)
    # Judged on every state received in the window, not on the probe's loop turns: the pair may run
    # sim time several times faster than the probe loops.
    errors = [
        np.abs(arm_positions(m) - desired(stamp_s(m)))
        for _, m in probe.states
        if t0 + 0.4 < stamp_s(m) <= t0 + 1.2
    ]
    # The controller's reports stamped inside the stream (2 a second of wall time; the pair may
    # run sim time faster than that, so wait for one): all of them in trajectory mode.
    in_stream = lambda d: t0 + 0.4 < d[4] < stream_end  # noqa: E731
    ros.spin_until(lambda: any(map(in_stream, probe.diags)), 30, 'a report in the stream')
    modes = {d[3]['mode'] for d in probe.diags if in_stream(d)}
    assert modes == {'trajectory'}, modes
    print(
        f'stream tracking: {len(errors)} states, max error per joint [rad]', np.max(errors, axis=0)
    )
    # 80 states in the window at 100 Hz; the 100 Hz design with K = 0.8 follows this 0.2 rad/s sine
    # within about 11 mrad (a diverging or stalled loop misses it by tenths of a rad).
    assert len(errors) > 40 and np.max(errors) < 0.02
    # 3. Stale setpoint -> hold within 0.1 s (sim time, the controller's stamp of its report) of
    #    the expiry at stream_end + setpoint_timeout (0.2 s); the arm then stays put.
    ros.spin_until(
        lambda: probe.diags[-1][3]['mode'] == 'hold', 30, 'hold after the stale setpoint'
    )
    last_tracking = max(i for i, d in enumerate(probe.diags) if d[3]['mode'] == 'trajectory')
    held = next(d[4] for d in probe.diags[last_tracking:] if d[3]['mode'] == 'hold')
    assert 0.0 <= held - (stream_end + 0.2) < 0.1
    # The probe may lag the pair: judge the hold from states stamped after it began (+0.1 s to
    # settle).
    ros.spin_until(lambda: sim_time() > held + 0.1, 30, 'states after the hold began')
    q_hold, t_hold = probe.q(), sim_time()
    ros.spin_until(lambda: sim_time() > t_hold + 0.3, 30, '0.3 s of hold')
    # The hold latched an arm moving at up to 0.2 rad/s: its overshoot (v / lam ~ 7 mrad at
    # lam = 30/s) settles back; what is left to see is a few mrad, not a drift away.
    assert np.max(np.abs(probe.q() - q_hold)) < 5e-3
    assert probe.diags[-1][1] != ERROR and ctrl.poll() is None
    # 4. Plant gone (killed, the probe keeps spinning) -> stale joint states: commands stop, ERROR
    #    in 0.1 s.
    os.killpg(plant.pid, signal.SIGKILL)
    ros.spin_until(lambda: probe.diags[-1][1] == ERROR, 5.0, 'ERROR on stale joint_states')
    last_state = probe.states[-1][0]
    error_at = next(d[0] for d in probe.diags if d[1] == ERROR)
    assert 'stale' in probe.diags[-1][2] and error_at - last_state < 0.1
    assert_commands_stopped(ros, probe)
    assert probe.diags[-1][1] == ERROR and ctrl.poll() is None, ros.log(ctrl)


def _trajectory(points: int) -> JointTrajectory:
    msg = JointTrajectory(joint_names=NAMES)
    point = JointTrajectoryPoint(positions=list(Q_INIT), velocities=[0.0] * 6)
    msg.points = [point] * points
    for k, p in enumerate(msg.points[:1]):  # times need not be valid: the caps come first
        p.time_from_start.nanosec = k + 1
    return msg


def _set_double(ros, client, name: str, value: float):
    pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
    ros.spin_until(future.done, 5, f'set {name}')
    return future.result().results[0]


def test_loop_parameters_are_read_only_while_commanding_and_a_future_stamp_is_survived(ros):
    """Attacks 5 and 7: gains set while the controller commands, one future stamp.

    In-range gains set on a running controller destabilised it; one joint_states stamped in 2038
    stopped it for good ('stale').
    """
    probe = Probe(ros, '/probe_plant')
    ctrl = start_controller(ros, ns='/probe_plant')
    pub = ros.node.create_publisher(JointState, '/probe_plant/joint_states', 10)
    ros.spin_until(lambda: pub.get_subscription_count() > 1, 20, 'controller subscribed')
    future = [False]

    def send_state():
        msg = JointState(name=NAMES, position=list(Q_INIT), velocity=[0.0] * 6)
        msg.header.stamp = ros.node.get_clock().now().to_msg()
        if future[0]:
            msg.header.stamp.sec, future[0] = 2_147_000_000, False  # 2038, once
        pub.publish(msg)

    timer = ros.node.create_timer(0.01, send_state)
    ros.spin_until(lambda: len(probe.efforts) > 20 and probe.diags, 20, 'commands')
    client = ros.node.create_client(SetParameters, '/probe_plant/smc_controller/set_parameters')
    assert client.wait_for_service(timeout_sec=5.0)
    for name, value in (('reaching_per_period', 0.8), ('k_switch', 1000.0)):
        refused = _set_double(ros, client, name, value)
        assert not refused.successful and 'read-only while' in refused.reason, (name, refused)
    for name, value in (('control_period', 1e-4), ('loop_delay', 0.0)):  # graph.yaml's, always
        refused = _set_double(ros, client, name, value)
        assert not refused.successful and 'read-only parameter' in refused.reason, (name, refused)
    for name in ('state_timeout', 'setpoint_timeout'):  # safety timeouts: at most 0.5 s
        assert not _set_double(ros, client, name, 10.0).successful
    # One state from 2038: the controller follows the running clock again within a few states.
    future[0] = True
    n = len(probe.efforts)
    ros.spin_until(
        lambda: probe.diags[-1][3].get('stamp_resyncs') == '1', 5, 'a resync in diagnostics'
    )
    ros.spin_for(0.3)
    assert len(probe.efforts) > n + 20, 'commands did not resume after the future stamp'
    assert 'out of order' in ros.log(ctrl)
    # Attack 9: a 10^5-point trajectory blocked the controller for 5.5 s. Refused unread (12.8 MB)
    # and by its point count (10001 points), the loop goes on.
    probe.setpoint_pub.publish(_trajectory(100_000))
    probe.setpoint_pub.publish(_trajectory(10_001))
    n = len(probe.efforts)
    ros.spin_until(lambda: probe.diags[-1][3].get('rejected_setpoints') == '2', 10, 'both refused')
    ros.spin_for(0.3)
    assert len(probe.efforts) > n + 20, 'the loop stalled on the long trajectories'
    assert 'bytes, more than 4194304 (refused unread)' in ros.log(ctrl)  # (the next: throttled)
    # Stopped (no joint_states for 1 s), the loop parameters may change.
    ros.node.destroy_timer(timer)
    ros.spin_until(lambda: probe.diags[-1][1] == ERROR, 3, 'ERROR on stale joint_states')
    ros.spin_for(1.1)
    assert _set_double(ros, client, 'k_switch', 2.0).successful
    assert ctrl.poll() is None, ros.log(ctrl)


def test_a_second_joint_setpoint_writer_holds_the_arm_and_names_both(ros):
    """One writer of joint_setpoint (trajectory_controller): a second one is a fault, held."""
    import rclpy

    probe, ctrl, _ = probe_plant(ros)
    ros.spin_until(lambda: probe.efforts and probe.diags, 10, 'commands')
    target = Q_INIT + 0.2
    intruder = rclpy.create_node('intruder', context=ros.context)
    ros.executor.add_node(intruder)
    second = intruder.create_publisher(JointTrajectory, '/probe_plant/joint_setpoint', 10)

    def fault():
        return next(
            (d for d in probe.diags if 'intruder' in d[3].get('writer_fault_joint_setpoint', '')),
            None,
        )

    end = time.monotonic() + 10
    while fault() is None:
        assert time.monotonic() < end, f'no one-writer fault; got {probe.diags[-1][2:4]}'
        probe.send_setpoint(target)
        second.publish(
            JointTrajectory(
                joint_names=NAMES, points=[JointTrajectoryPoint(positions=list(target))]
            )
        )
        ros.spin_for(0.02)
    _, level, message, values, _ = fault()
    assert level == ERROR and message.startswith('FAULT 2 writers on /probe_plant/joint_setpoint')
    assert message.endswith('holding')
    # Held at the measured position for good: the legitimate setpoints no longer apply.
    ros.executor.remove_node(intruder)
    intruder.destroy_node()
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        probe.send_setpoint(target)
        ros.spin_for(0.02)
    last = probe.diags[-1]
    assert (
        last[1] == ERROR
        and last[3]['mode'] == 'hold'
        and int(last[3]['rejected_second_writer']) > 0
    )
    assert last[3]['error'] == str([0.0] * 6)  # against the held measured position
    assert ctrl.poll() is None, ros.log(ctrl)


def test_the_controller_model_carries_the_payload_it_is_told():
    """smc_controller `payload` [kg]: a point mass at the tool in its model (sim.sh --payload)."""
    from raptor_control.smc_controller_node import _controller_model

    bare, loaded = _controller_model(1.0), _controller_model(1.0, '', 40.0)
    q = bare.q_init
    extra = loaded.gravity(q) - bare.gravity(q)  # m g dz_tool/dq: its weight through the arm
    np.testing.assert_allclose(extra, 40.0 * 9.81 * bare.jacobian(q)[2], atol=1e-6)
    assert abs(extra[1]) > 500.0  # about 650 N m more at the shoulder, stretched
