"""live_view's parameters (declarations only).

`live_view_node` declares them on the node, `param_docs` documents them.
"""

from __future__ import annotations

from raptor_bringup_scripts.topic_selection import selection_specs
from raptor_description.ros.params import ParamSpec


def _port_check(value: int) -> str | None:
    return None if 0 <= value <= 65535 else f'port: {value} is not a TCP port'


SPECS = [
    ParamSpec(
        'host',
        '127.0.0.1',
        'Address the WebSocket server binds to (0.0.0.0: every interface).',
        read_only=True,
    ),
    ParamSpec(
        'port', 8765, 'First TCP port tried (0: any free port).', check=_port_check, read_only=True
    ),
    ParamSpec(
        'port_search',
        20,
        'Ports tried from `port` on until one is free.',
        min=1,
        max=1000,
        read_only=True,
    ),
    *selection_specs('offered to clients'),
    ParamSpec(
        'discovery_period',
        1.0,
        'Graph scan period for new and vanished topics [s].',
        min=0.1,
        max=10.0,
        read_only=True,
    ),
    ParamSpec(
        'poll_period',
        0.02,
        'Subscribed topics are taken and forwarded at this period [s].',
        min=0.001,
        max=0.5,
        read_only=True,
    ),
    ParamSpec(
        'qos_depth',
        10,
        'KEEP_LAST depth of the forwarding subscriptions.',
        min=1,
        max=1000,
        read_only=True,
    ),
    ParamSpec('client_publish', False, 'Clients may publish into publish_topics.', read_only=True),
    ParamSpec(
        'publish_topics',
        ['twist_cmd', 'joy'],
        'The topics clients may publish to (client_publish).',
        fixed_length=False,
        read_only=True,
    ),
    ParamSpec(
        'parameters',
        'read',
        "Nodes' parameters for clients: off, read, or write (get and set).",
        choices=('off', 'read', 'write'),
        read_only=True,
    ),
    ParamSpec(
        'parameter_timeout',
        2.0,
        "Longest wait for the nodes' parameter services [s].",
        min=0.1,
        max=30.0,
        read_only=True,
    ),
    ParamSpec(
        'max_pending',
        200,
        'Client messages queued for publishing before dropping.',
        min=1,
        max=100000,
        read_only=True,
    ),
    ParamSpec(
        'diagnostics_period',
        1.0,
        'Period of the /diagnostics report [s].',
        min=0.1,
        max=60.0,
        read_only=True,
    ),
]
