"""rs485_driver + arm_emulator over the link simulator (BPM line, BER 1e-4), as processes.

Closed loop through the link: the test turns joint_states into effort_cmd
(gravity compensation + P). Checks: the loop keeps running, errors are counted,
only positions the emulator really sent reach joint_states and only efforts
really commanded reach the arm; the jaw opens on gripper_cmd and stops when
it goes stale, a NaN gripper_cmd is refused and counted; pulling the link
disarms within 100 ms and a new arm call is needed after recovery.
"""

import os
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from hil_link import start_hil_link
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool

from raptor_description.config import load_config
from raptor_description.joint_order import joint_vector
from raptor_description.ros.diagnostics import ERROR, level_value, OK, WARN
from raptor_dynamics.model import RaptorModel

EFFORT_SCALE = 0.1  # joint_command effort step [N m] in the default frame spec


def _call_arm(ros, client, on):
    fut = client.call_async(SetBool.Request(data=on))
    ros.spin_until(fut.done, 10, 'arm service answer')
    return fut.result()


def test_closed_loop_over_noisy_link_and_cable_pull(ros):
    sim, emu, drv = start_hil_link(ros, 11)
    model = RaptorModel.default()
    q_hold = model.q_init + np.array([0.1, 0.05, -0.05, 0.0, 0.0, 0.0])
    effort_pub = ros.node.create_publisher(Float64MultiArray, '/raptor/effort_cmd', 10)
    gripper_pub = ros.node.create_publisher(Float64, '/raptor/gripper_cmd', 10)
    jaw_cfg = load_config().jaw
    jaw = []  # the jaw opening [m] of each joint_states
    js, sent_pos, applied, commanded, diags = [], set(), [], set(), []
    n_sent = [0]

    def on_sent(msg):
        n_sent[0] += 1
        sent_pos.add(tuple(msg.position))

    def on_js(msg):
        q = joint_vector(model.joint_names, msg.name, msg.position)
        jaw.append(joint_vector((jaw_cfg.name,), msg.name, msg.position)[0])
        if n_sent[0] >= 5:  # the emulator's report stream is matched (earlier reports are lost)
            js.append(tuple(msg.position))
        tau = np.clip(
            model.gravity(q) + 300.0 * (q_hold - q), -model.effort_limit, model.effort_limit
        )
        commanded.add(tuple(int(round(t / EFFORT_SCALE)) for t in tau))
        effort_pub.publish(Float64MultiArray(data=list(tau)))

    ros.node.create_subscription(JointState, '/raptor/joint_states', on_js, 1000)
    ros.node.create_subscription(JointState, '/raptor/arm_emulator/sent_positions', on_sent, 1000)
    ros.node.create_subscription(
        Float64MultiArray,
        '/raptor/arm_emulator/applied_effort',
        lambda m: applied.append(tuple(m.data)),
        1000,
    )
    ros.node.create_subscription(
        DiagnosticArray,
        '/diagnostics',
        lambda m: diags.extend(
            (m.header.stamp, s) for s in m.status if s.name == '/raptor/rs485_driver'
        ),
        50,
    )
    client = ros.node.create_client(SetBool, '/raptor/rs485_driver/arm')

    def last_diag():
        stamp, s = diags[-1]
        return stamp, level_value(s.level), s.message, {kv.key: kv.value for kv in s.values}

    rearms = []

    def keep_armed_until(pred, timeout, what):
        """Spin until pred(); re-arm whenever the driver is connected but disarmed.

        On a loaded 2-core machine a process can stall past the 100 ms link
        timeout: the driver then disarms (correctly); such re-arms are counted.
        """
        end = time.monotonic() + timeout
        while not pred():
            assert time.monotonic() < end, f'timed out after {timeout} s waiting for {what}'
            ros.spin_for(0.05)
            if diags and last_diag()[2] == 'connected, disarmed':
                rearms.append(_call_arm(ros, client, True).success)

    ros.spin_until(lambda: len(js) > 10, 30, 'joint_states through the link')
    ros.spin_until(client.service_is_ready, 10, 'arm service')
    assert not applied, 'the arm moved before it was armed'
    assert _call_arm(ros, client, True).success

    t_end = time.monotonic() + 5.0  # closed loop through the noisy link for 5 s
    keep_armed_until(lambda: time.monotonic() > t_end, 10.0, 'the closed-loop run')
    print(f'link timeouts under load: re-armed {len(rearms)} times')
    ros.spin_for(0.3)  # let the emulator's reports catch up
    for p in (sim, emu, drv):
        assert p.poll() is None, ros.log(p)
    assert len(js) > 50 and len(applied) > 25  # 250 cycles nominal; fewer under heavy load
    assert set(js) <= sent_pos, 'a position reached joint_states that the arm never sent'
    bad = [a for a in applied if tuple(int(round(x / EFFORT_SCALE)) for x in a) not in commanded]
    assert not bad, f'the arm applied efforts nobody commanded: {bad[:3]}'
    _, level, message, values = last_diag()
    # Bit errors cost answers: the driver may WARN that its loop is below 95 % of the cycle rate.
    loop_warning = level == level_value(WARN) and message.startswith('loop at ')
    assert (level == level_value(OK) or loop_warning) and message.split('; ')[-1] in (
        'armed',
        'connected, disarmed',
    ), (message, values)
    errors = sum(int(values[k]) for k in ('crc_errors', 'header_errors', 'timeouts'))
    assert errors > 0 and float(values['frame_rate_hz']) > 20, values
    # The arm followed: near q_hold (the loop really closed through the link).
    assert np.abs(np.array(js[-1][:6]) - q_hold).max() < 0.05

    # The jaw: closed at the start; gripper_cmd +1 for 1 s opens it at its speed (0.1 m/s) through
    # the link, a NaN in between is refused and counted, and without gripper_cmd it stops within
    # its timeout (0.2 s) plus its valve lag.
    assert jaw[-1] == jaw_cfg.initial_opening
    refused0 = int(last_diag()[3]['gripper_refused'])
    t_end = time.monotonic() + 1.0
    gripper_pub.publish(Float64(data=float('nan')))

    def open_jaw():
        gripper_pub.publish(Float64(data=1.0))
        return time.monotonic() > t_end

    keep_armed_until(open_jaw, 10.0, 'the jaw opening')
    opened = jaw[-1]
    ros.spin_for(0.8)
    stopped = jaw[-1]
    ros.spin_for(0.5)
    print(f'jaw: opened to {opened * 1e3:.1f} mm in 1 s, stopped at {stopped * 1e3:.1f} mm')
    assert 0.05 < opened <= 0.11, opened  # 1 s at 0.1 m/s (a stall of the loaded cores costs some)
    assert stopped - opened < 0.2 * jaw_cfg.velocity + 0.02 and abs(jaw[-1] - stopped) < 1e-4
    assert int(last_diag()[3]['gripper_refused']) == refused0 + 1, last_diag()

    # Pull the cable.
    n_diag = len(diags)
    t_cut = time.time()
    os.kill(sim.pid, signal.SIGUSR1)
    ros.spin_until(
        lambda: any(level_value(s.level) == level_value(ERROR) for _, s in diags[n_diag:]),
        5,
        'link lost ERROR',
    )
    stamp, s = next(
        (st, s) for st, s in diags[n_diag:] if level_value(s.level) == level_value(ERROR)
    )
    values = {kv.key: kv.value for kv in s.values}
    assert values['armed'] == 'False' and values['link'] == 'link lost'
    detect = stamp.sec + stamp.nanosec * 1e-9 - t_cut
    print(
        f'disarmed {detect * 1e3:.1f} ms after the cut (since last valid frame '
        f'{values["since_valid_ms"]} ms)'
    )
    assert (
        float(values['since_valid_ms']) <= 100.0 + 20.0
    )  # link_timeout + one 50 Hz cycle of slack
    assert detect <= 0.1 + 0.05

    # Plug it back: connected but disarmed; the effort_cmd stream does not move the arm.
    os.kill(sim.pid, signal.SIGUSR2)
    ros.spin_until(
        lambda: last_diag()[2] == 'connected, disarmed', 10, 'recovery to connected, disarmed'
    )
    ros.spin_for(0.3)
    n_applied, n_js = len(applied), len(js)
    ros.spin_for(1.0)
    assert len(js) > n_js + 20  # telemetry flows, the test keeps sending effort_cmd
    assert len(applied) == n_applied, 'the arm moved after recovery without a new arm call'
    assert _call_arm(ros, client, True).success
    keep_armed_until(lambda: len(applied) > n_applied + 10, 10, 'efforts applied after re-arming')
    assert _call_arm(ros, client, False).message == 'disarmed'
