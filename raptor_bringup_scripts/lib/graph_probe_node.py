"""Small graph probe for the bash scripts (there is no `ros2` CLI here).

graph_probe_node.py wait --timeout 30 /raptor/joint_states:pub /raptor/twist_cmd:sub:2
    exits 0 once every topic has at least N (default 1) publishers (pub) / subscribers (sub)
    in the ROS graph (endpoint discovery; no messages are read)
graph_probe_node.py setbool --timeout 10 /raptor/rs485_driver/arm true
    calls a std_srvs/SetBool service, prints its answer, exits 0 when it succeeded
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import rclpy
from rclpy.node import Node
from std_srvs.srv import SetBool

POLL_PERIOD = 0.1  # [s] between looks at the graph


def _parse(item: str) -> tuple[str, str, int] | None:
    """TOPIC:pub|sub[:N] -> (topic, kind, N), or None when malformed."""
    parts = item.split(':')
    if len(parts) == 2:
        parts.append('1')
    if len(parts) != 3 or parts[1] not in ('pub', 'sub') or not parts[0] or not parts[2].isdigit():
        return None
    return parts[0], parts[1], int(parts[2])


def _wait(node: Node, timeout: float, endpoints: list[str]) -> int:
    wanted = []
    for item in endpoints:
        spec = _parse(item)
        if spec is None:
            print(
                f'bad condition {item!r}: expected TOPIC:pub[:N] or TOPIC:sub[:N]', file=sys.stderr
            )
            return 2
        wanted.append(spec)

    def count(topic: str, kind: str) -> int:
        return node.count_publishers(topic) if kind == 'pub' else node.count_subscribers(topic)

    # The graph cache is filled by the middleware's discovery threads: no spinning needed.
    end = time.monotonic() + timeout
    missing = wanted
    while time.monotonic() < end:
        missing = [(t, k, n) for t, k, n in wanted if count(t, k) < n]
        if not missing:
            print('graph up: ' + ' '.join(endpoints))
            return 0
        time.sleep(POLL_PERIOD)
    print(
        'still missing after %.0f s: %s'
        % (timeout, ', '.join(f'{t} ({count(t, k)} of {n} {k})' for t, k, n in missing)),
        file=sys.stderr,
    )
    return 1


def _setbool(node: Node, timeout: float, service: str, value: bool) -> int:
    client = node.create_client(SetBool, service)
    if not client.wait_for_service(timeout_sec=timeout):
        print(f'service {service} not available after {timeout} s', file=sys.stderr)
        return 1
    future = client.call_async(SetBool.Request(data=value))
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done() or future.result() is None:
        print(f'no answer from {service} within {timeout} s', file=sys.stderr)
        return 1
    res = future.result()
    print(f'{service}({value}): success={res.success} message={res.message!r}')
    return 0 if res.success else 1


def main() -> int:
    """Parse the command line, run one probe, return the exit code."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest='cmd', required=True)
    w = sub.add_parser('wait', help='wait for publishers/subscribers')
    w.add_argument('--timeout', type=float, default=30.0)
    w.add_argument('endpoints', nargs='+', metavar='TOPIC:pub|sub[:N]')
    s = sub.add_parser('setbool', help='call a std_srvs/SetBool service')
    s.add_argument('--timeout', type=float, default=10.0)
    s.add_argument('service')
    s.add_argument('value', choices=['true', 'false'])
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node(f'graph_probe_{os.getpid()}')
    try:
        if args.cmd == 'wait':
            return _wait(node, args.timeout, args.endpoints)
        return _setbool(node, args.timeout, args.service, args.value == 'true')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
