"""Small graph probe for the bash scripts (there is no `ros2` CLI here).

    graph_probe_node.py wait --timeout 30 /raptor/joint_states:pub /raptor/twist_cmd:sub:2 \
                                          diag:dls_ik:twist_publishers:1
        exits 0 once every topic has at least N (default 1) publishers (pub) / subscribers (sub)
        and every diag:NAME:KEY:N holds: a /diagnostics status whose name ends with NAME has
        the integer value KEY >= N (a node's own view: data flows, not only endpoints exist)
    graph_probe_node.py setbool --timeout 10 /raptor/rs485_driver/arm true
        calls a std_srvs/SetBool service, prints its answer, exits 0 when it succeeded
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from std_srvs.srv import SetBool


def _parse(item: str) -> tuple[str, str, int] | None:
    """TOPIC:pub|sub[:N] -> (topic, kind, N); diag:NAME:KEY:N -> ('NAME:KEY', 'diag', N)."""
    parts = item.split(':')
    if parts[0] == 'diag':
        if len(parts) == 4 and parts[1] and parts[2] and parts[3].isdigit():
            return f'{parts[1]}:{parts[2]}', 'diag', int(parts[3])
        return None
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
            print(f'bad condition {item!r}: expected TOPIC:pub[:N], TOPIC:sub[:N] or diag:NAME:KEY:N',
                  file=sys.stderr)
            return 2
        wanted.append(spec)
    diag_values: dict[str, int] = {}  # 'NAME:KEY' -> latest value
    diag_wanted = [(name_key, *name_key.split(':')) for name_key, kind, _ in wanted if kind == 'diag']

    def on_diag(msg: DiagnosticArray) -> None:
        for status in msg.status:
            for name_key, name, key in diag_wanted:
                if status.name.endswith(name):
                    for kv in status.values:
                        if kv.key == key and kv.value.lstrip('-').isdigit():
                            diag_values[name_key] = int(kv.value)

    if diag_wanted:
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)

    def count(topic: str, kind: str) -> int:
        if kind == 'diag':
            return diag_values.get(topic, -1)
        return node.count_publishers(topic) if kind == 'pub' else node.count_subscribers(topic)

    end = time.monotonic() + timeout
    missing = wanted
    while time.monotonic() < end:
        missing = [(t, k, n) for t, k, n in wanted if count(t, k) < n]
        if not missing:
            print('graph up: ' + ' '.join(endpoints))
            return 0
        rclpy.spin_once(node, timeout_sec=0.1)

    def have(topic: str, kind: str) -> str:
        value = count(topic, kind)
        return f'{value} of' if value >= 0 else 'no status yet, need'

    print('still missing after %.0f s: %s' % (timeout, ', '.join(
        f'{t} ({have(t, k)} {n} {k})' for t, k, n in missing)), file=sys.stderr)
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
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest='cmd', required=True)
    w = sub.add_parser('wait', help='wait for publishers/subscribers and diagnostics values')
    w.add_argument('--timeout', type=float, default=30.0)
    w.add_argument('endpoints', nargs='+', metavar='TOPIC:pub|sub[:N] | diag:NAME:KEY:N')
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
