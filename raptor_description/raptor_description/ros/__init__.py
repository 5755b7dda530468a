"""The shared node layer of every Raptor node (thin nodes, no maths here).

- `node`: the rclpy side: `Params`, `DiagnosticsPublisher`, `LATCHED_QOS`, `lean_publisher`,
  `lean_subscription`, `run_node` / `run_nodes` (main() of every node), `spin_nodes`,
  `events_executor_class`; it also re-exports the pure names below, so that a node imports
  from `raptor_description.ros.node` alone;
- `params`: `ParamSpec`, a parameter's declaration (pure);
- `diagnostics`: `OK`/`WARN`/`ERROR`/`STALE`, `diagnostic_status`, `with_loop_status`,
  `level_value` (pure);
- `stamps`: builtin_interfaces Time/Duration as integer nanoseconds or float seconds (pure);
- `vectors`: `six`, two geometry_msgs vectors (a twist, a wrench) as six numbers (pure).

`node`, `tf` (/tf and /tf_static: `TfListener`, `transform_msg`) and `writer_guard`
(`WriterGuard`, the rclpy side of the pure `one_writer`) import rclpy; the pure modules (and tools
such as `param_docs`) load without it.
"""
