"""`ClearancePublisher`: dls_ik's keep-out clearance (`keep_out_msgs.clearance_array`) on a topic.

The rclpy side of `keep_out_msgs`: a lean publisher and the rule of when a step's state goes out.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray

from raptor_description.ros.node import lean_publisher, OK
from raptor_ik.avoidance import Clearance
from raptor_ik.keep_out_msgs import clearance_array, clearance_level


class ClearancePublisher:
    """`clearance_array` on `topic`.

    Every step while the keep-out stage acts (`limited`), at once on a change of level, and at most
    every `idle_period` s otherwise.

    A pair the stage does not slow closes at most at `approach_speed` s(d) (`avoidance`),
    so between two messages its distance falls by at most that times `idle_period`, less
    the nearer it is to the margin: the recorded minimum is close to the true one, while
    pairs that sit within the slow-down distance by construction (the wrist's link 4 and
    link 6) do not cost a message per step.
    """

    def __init__(self, node, topic: str = 'keep_out_clearance', idle_period: float = 0.1) -> None:
        self._node = node
        self._pub = lean_publisher(node, DiagnosticArray, topic, 10)
        self._name = f'{node.get_fully_qualified_name()}: keep_out'
        self._idle_period = idle_period
        self._last = -float('inf')
        self._level: int | None = None

    def publish(self, clearance: Clearance, margin: float, slowdown: float) -> bool:
        """Publish the step's state when due; whether it was published."""
        now = time.monotonic()
        c = clearance.closest
        level = clearance_level(c.distance, margin, slowdown) if c is not None else OK
        if not clearance.limited and level == self._level and now - self._last < self._idle_period:
            return False
        self._last, self._level = now, level
        self._pub.publish(
            clearance_array(
                self._name, clearance, margin, slowdown, self._node.get_clock().now().to_msg()
            )
        )
        return True
