"""tether_relay carries the jaw.

Its default routes take `topside/gripper_cmd` (joy_to_twist on the topside, remapped by
topside.sh) to `gripper_cmd` (sim_plant or rs485_driver on the ROV) one tether delay late, every
value and in order, as they take the joint setpoints.
"""

import time

from std_msgs.msg import Float64

from raptor_bringup_scripts.tether.tether_relay import parse_route
from raptor_bringup_scripts.tether.tether_relay_node import DEFAULT_ROUTES

DELAY = 0.1  # s, one way


def test_default_routes_carry_the_jaw_command_down_without_a_rate_limit():
    routes = {r.src: r for r in map(parse_route, DEFAULT_ROUTES)}
    jaw = routes['topside/gripper_cmd']
    assert (jaw.msg_type, jaw.dst, jaw.max_rate) == ('std_msgs/msg/Float64', 'gripper_cmd', 0.0)


def test_relay_forwards_gripper_cmd_one_delay_late(ros):
    relay = ros.start(
        ['tether_relay', '--ros-args', '-r', '__ns:=/raptor', '-p', f'delay:={DELAY}']
    )
    pub = ros.node.create_publisher(Float64, '/raptor/topside/gripper_cmd', 10)
    got: list[tuple[float, float]] = []
    ros.node.create_subscription(
        Float64, '/raptor/gripper_cmd', lambda m: got.append((time.monotonic(), m.data)), 10
    )
    ros.spin_until(
        lambda: (
            pub.get_subscription_count() > 0 and ros.node.count_publishers('/raptor/gripper_cmd')
        ),
        20,
        "the relay's gripper_cmd endpoints",
    )
    ros.spin_for(0.5)  # the relay's publisher matched to the probe as well
    values = [1.0, 1.0, 0.5, 0.0, -1.0, -1.0, 0.0]
    sent = {}
    for k, v in enumerate(values):
        value = v + k * 1e-6  # each message told apart
        sent[value] = time.monotonic()
        pub.publish(Float64(data=value))
        ros.spin_for(0.02)
    ros.spin_until(lambda: len(got) >= len(values), 10, 'every gripper_cmd through the relay')
    assert [v for _, v in got] == list(sent), got  # all of them, in order, unchanged
    lags = [t - sent[v] for t, v in got]
    print('gripper_cmd lag through the relay [ms]:', [round(x * 1e3, 1) for x in lags])
    assert min(lags) >= DELAY - 0.005, lags  # held for the tether delay
    assert relay.poll() is None, ros.log(relay)
