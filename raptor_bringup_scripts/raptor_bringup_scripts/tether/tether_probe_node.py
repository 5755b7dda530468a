"""Check a tether with DDS: a stamped talker on one host, a listener on the other.

    python -m raptor_bringup_scripts.tether.tether_probe_node talk
        --topic tether_probe --rate 50 --duration 20
    python -m raptor_bringup_scripts.tether.tether_probe_node listen
        --topic tether_probe --duration 20

The talker publishes sensor_msgs/JointState stamped with the system clock; the
listener prints one line per message, `rx <receive time ns> <stamp ns>`, so
that the one-way latency (same clock on both ends, or synchronised hosts) and
gaps are visible. Run with the same ROS_DOMAIN_ID on both hosts.
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState

from raptor_description.ros.stamps import to_ns


def _talk(node: Node, topic: str, rate: float, duration: float) -> None:
    pub = node.create_publisher(JointState, topic, 10)
    end = time.monotonic() + duration
    k = 0
    while time.monotonic() < end:
        msg = JointState(name=['seq'], position=[float(k)])
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
        k += 1
        rclpy.spin_once(node, timeout_sec=1.0 / rate)


def _listen(node: Node, topic: str, duration: float) -> None:
    def on_msg(msg: JointState) -> None:
        stamp = to_ns(msg.header.stamp)
        print(f'rx {time.time_ns()} {stamp}', flush=True)

    node.create_subscription(JointState, topic, on_msg, 10)
    end = time.monotonic() + duration
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


def main(argv: list[str] | None = None) -> int:
    """Entry point: `talk` or `listen` for --duration seconds."""
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument('mode', choices=['talk', 'listen'])
    ap.add_argument('--topic', default='tether_probe')
    ap.add_argument('--rate', type=float, default=50.0, help='talker rate [Hz]')
    ap.add_argument('--duration', type=float, default=20.0, help='run time [s]')
    args = ap.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node(f'tether_probe_{args.mode}')
    try:
        if args.mode == 'talk':
            _talk(node, args.topic, args.rate, args.duration)
        else:
            _listen(node, args.topic, args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
