"""QoS for the node layer: the latched profile and endpoints without QoS event handlers."""

from __future__ import annotations

from typing import Any, Callable

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription

#: QoS for the URDF: late joiners get the last message (as robot_state_publisher).
LATCHED_QOS = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)


def lean_publisher(node: Node, msg_type: type, topic: str, qos: QoSProfile | int) -> Publisher:
    """Return a publisher without QoS event handlers, for the control loop's topics.

    rclpy gives every endpoint default handlers (incompatible QoS / type), which the
    executor adds to every wait round (bench_latency: about a tenth of smc_controller's
    CPU per command). The loop's QoS is fixed in code; the other side of an incompatible
    pairing still warns.
    """
    return node.create_publisher(
        msg_type, topic, qos, event_callbacks=PublisherEventCallbacks(use_default_callbacks=False)
    )


def lean_subscription(
    node: Node, msg_type: type, topic: str, callback: Callable[[Any], None], qos: QoSProfile | int
) -> Subscription:
    """Return a subscription without QoS event handlers (see `lean_publisher`)."""
    return node.create_subscription(
        msg_type,
        topic,
        callback,
        qos,
        event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
    )
