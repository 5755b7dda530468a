"""A stalled controller does not lurch the arm when it comes back (issue 29, attack 4b).

sim_plant (hydraulic arm), smc_controller and dls_ik in a live graph; the test holds the stick
(a twist of 0.17 m/s) and freezes smc_controller (SIGSTOP) for 2 s. joint_states keep coming, so
dls_ik's staleness hold does not apply; the plant's command watchdog brakes the arm (hydraulic
lock). dls_ik must not run its setpoint away from the braked arm (it holds beyond
`follow_error`), and the resumed controller must rejoin the setpoint from where the arm is at
a bounded speed (`rejoin_speed`). Before both, the tool travelled 211 mm in the 0.45 s after the
stall at up to 1.1 m/s (benchmarks/controller_stall.py on sim.sh).
"""

from __future__ import annotations

import signal
import time

from geometry_msgs.msg import TwistStamped
import numpy as np
from sensor_msgs.msg import JointState

from raptor_description.config import load_config
from raptor_description.dh import dh_fk
from raptor_description.joint_order import joint_vector

NS = ['--ros-args', '-r', '__ns:=/raptor']
SPEED = 0.17  # [m/s] commanded, along -x of raptor_base
STALL = 2.0  # [s]
AFTER = 0.45  # [s] the window the lurch is judged in


def test_a_controller_stall_does_not_lurch_the_tool(ros):
    cfg = load_config()
    names = cfg.joints.names
    nodes = [
        ros.start(['sim_plant', *NS, '-p', 'actuator:=hydraulic']),
        ros.start(['smc_controller', *NS]),
        ros.start(['dls_ik', *NS, '-r', 'teleop/joint_setpoint:=joint_setpoint']),
    ]
    states: list[tuple[float, np.ndarray]] = []
    ros.node.create_subscription(
        JointState,
        '/raptor/joint_states',
        lambda m: states.append(
            (time.monotonic(), joint_vector(names, m.name, m.position, 'position'))
        ),
        100,
    )
    pub = ros.node.create_publisher(TwistStamped, '/raptor/twist_cmd', 10)
    dls = ros.status_values('dls_ik')
    smc = ros.status_values('smc_controller')

    def twist() -> None:
        msg = TwistStamped()
        msg.header.stamp = ros.node.get_clock().now().to_msg()
        msg.twist.linear.x = -SPEED
        pub.publish(msg)

    ros.spin_until(
        lambda: (
            ros.node.count_publishers('/raptor/effort_cmd') > 0
            and ros.node.count_subscribers('/raptor/twist_cmd') > 0
            and len(states) > 50
        ),
        60,
        'the chain up',
    )
    ros.spin_for(1.0)  # the controller holds the arm
    ros.node.create_timer(0.02, twist)
    ros.spin_for(1.5)
    controller = nodes[1]
    t_stop = time.monotonic()
    controller.send_signal(signal.SIGSTOP)
    try:
        ros.spin_for(STALL)
    finally:
        controller.send_signal(signal.SIGCONT)
    t_cont = time.monotonic()
    ros.spin_for(1.5)
    assert all(n.poll() is None for n in nodes), 'a node died'

    t = np.array([s[0] for s in states])
    p = np.array([dh_fk(cfg, s[1])[:3, 3] for s in states])
    moving = (t > t_stop - 1.0) & (t < t_stop)
    after = (t >= t_cont) & (t < t_cont + AFTER)
    stalled = (t > t_stop + 0.3) & (t < t_cont)
    before_speed = np.linalg.norm(p[moving][-1] - p[moving][0]) / np.ptp(t[moving])
    travel = np.linalg.norm(p[after][-1] - p[after][0])
    braked = np.linalg.norm(p[stalled][-1] - p[stalled][0])
    # the worst speed over 0.1 s windows after the stall
    w = [
        np.linalg.norm(p[j] - p[i]) / (t[j] - t[i])
        for i in np.nonzero(after)[0]
        for j in [int(np.searchsorted(t, t[i] + 0.1))]
        if j < len(t)
    ]
    print(
        f'tool {before_speed:.3f} m/s before the stall ({SPEED} commanded), moved '
        f'{braked * 1e3:.1f} mm while braked; after it {travel * 1e3:.1f} mm in {AFTER} s, '
        f'at most {max(w):.3f} m/s over 0.1 s; dls_ik follow_hold_cycles '
        f'{dls[-1].get("follow_hold_cycles")}, smc_controller rejoins {smc[-1].get("rejoins")}'
    )
    assert before_speed > 0.5 * SPEED, 'the arm did not follow the stick before the stall'
    assert braked < 0.02, 'the plant did not brake the arm while the controller was stopped'
    # no lurch: what the stick commands in that time, with room for the restart
    assert travel < 1.3 * SPEED * AFTER
    assert max(w) < 2.0 * SPEED
