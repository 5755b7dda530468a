"""The shared rclpy layer of every Raptor node (thin nodes, no maths here).

- `params`: `ParamSpec`, `Params` (declared and validated parameters);
- `diagnostics`: `OK`/`WARN`/`ERROR`/`STALE`, `DiagnosticsPublisher` (rate-limited `/diagnostics`),
  `diagnostic_status`, `with_loop_status`, `level_value`;
- `qos`: `LATCHED_QOS`, `lean_publisher`, `lean_subscription`;
- `spin`: `run_node`, `run_nodes` (main() of every node), `spin_nodes`, `events_executor_class`;
- `stamps`: builtin_interfaces Time/Duration as integer nanoseconds or float seconds (pure).

The names of the first four are importable from `raptor_description.ros` itself.
"""

from raptor_description.ros.diagnostics import (
    diagnostic_status,
    DiagnosticsPublisher,
    ERROR,
    level_value,
    OK,
    STALE,
    WARN,
    with_loop_status,
)
from raptor_description.ros.params import Params, ParamSpec
from raptor_description.ros.qos import LATCHED_QOS, lean_publisher, lean_subscription
from raptor_description.ros.spin import (
    events_executor_class,
    run_node,
    run_nodes,
    spin_node,
    spin_nodes,
)

__all__ = [
    'ERROR',
    'LATCHED_QOS',
    'OK',
    'STALE',
    'WARN',
    'DiagnosticsPublisher',
    'ParamSpec',
    'Params',
    'diagnostic_status',
    'events_executor_class',
    'lean_publisher',
    'lean_subscription',
    'level_value',
    'run_node',
    'run_nodes',
    'spin_node',
    'spin_nodes',
    'with_loop_status',
]
