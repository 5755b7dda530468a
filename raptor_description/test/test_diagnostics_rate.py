"""DiagnosticsPublisher: at most one status per 0.5 s, and at once on a change of level."""

import time

import rclpy

from raptor_description.ros.node import DiagnosticsPublisher, ERROR, OK, WARN


def test_statuses_are_rate_limited_except_on_a_change_of_level():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('diag_rate_probe', context=context)
    try:
        diag = DiagnosticsPublisher(node, min_period=0.2)
        sent = [diag.publish(OK, 'running') for _ in range(50)]
        assert sent[0] and not any(sent[1:])  # 50 calls within 0.2 s: one status
        assert not diag.due(OK) and diag.due(WARN)
        assert diag.publish(WARN, 'slow')  # a change of level goes out at once
        assert diag.publish(ERROR, 'stopped') and diag.publish(OK, 'running again')
        assert not diag.publish(OK, 'running')
        assert diag.publish(OK, 'running', force=True)  # forced
        assert diag.publish(OK, 'other status', name='other')  # limited per status name
        time.sleep(0.25)
        assert diag.due(OK) and diag.publish(OK, 'running')
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
