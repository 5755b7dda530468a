"""live_view's bridge to the nodes' parameters: Foxglove get/set/subscribe on their services.

A client's request arrives on the SDK's thread (`parameter_request`), which waits, bounded, for
the executor's thread to answer it through the nodes' parameter services; parameter events of
subscribed names go to the clients. `ParameterBridge` is a mixin of LiveViewNode, which holds the
state it uses (`params`, `counts`, `server`, `post`, `_param_clients`, `_param_names`,
`_param_events`). The request's bookkeeping is `live.parameter_jobs` (pure).
"""

from __future__ import annotations

import time

from foxglove.websocket import StatusLevel
from rcl_interfaces.msg import Parameter as RosParameter
from rcl_interfaces.msg import ParameterEvent, ParameterValue
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.event_handler import SubscriptionEventCallbacks

from raptor_bringup_scripts.live import live_view as lv
from raptor_bringup_scripts.live.parameter_jobs import by_node, ParamJob, to_foxglove

_LEAN = SubscriptionEventCallbacks(use_default_callbacks=False)


class ParameterBridge:
    """The parameter side of LiveViewNode (a mixin: its methods run on the node)."""

    def parameter_request(self, kind: str, items: list) -> list:
        """Answer a client's get/set (SDK thread): the executor does it, this waits, bounded."""
        job = ParamJob(kind, items)
        if kind == 'set' and self.params.parameters != 'write':
            job.kind = 'get'
            job.items = [p.name for p in items]
            job.errors.append(
                'live_view: parameters are read-only (parameter parameters:=write to set them)'
            )
        self.post(('param_job', job))
        if not job.done.wait(self.params.parameter_timeout + 0.5):
            job.errors.append('some nodes did not answer in time')
        if job.errors:
            self.server.publish_status('; '.join(job.errors), StatusLevel.Warning)
        return [to_foxglove(name, kind_value) for name, kind_value in sorted(job.values().items())]

    def _param_client(self, node: str, srv: type, suffix: str):
        key = (node, suffix)
        if key not in self._param_clients:
            self._param_clients[key] = self.create_client(srv, f'{node}/{suffix}')
        return self._param_clients[key]

    def _param_nodes(self) -> list[str]:
        ns = self.get_namespace()
        me = self.get_fully_qualified_name()
        nodes = []
        for name, node_ns in self.get_node_names_and_namespaces():
            full = f'{node_ns.rstrip("/")}/{name}'
            if node_ns == ns and full != me and not name.startswith('_'):
                nodes.append(full)
        return sorted(set(nodes))

    def _call(self, job: ParamJob, node: str, srv: type, suffix: str, request, then) -> None:
        """Call a node's parameter service once it is there (bounded).

        `then(response)` on the answer.
        """
        client = self._param_client(node, srv, suffix)
        job.start()
        deadline = time.monotonic() + self.params.parameter_timeout

        def done(future) -> None:
            if time.monotonic() <= deadline and not job.done.is_set():
                try:
                    then(future.result())
                except Exception as exc:  # noqa: BLE001 - reported to the client
                    job.errors.append(f'{node}/{suffix}: {exc}')
            job.finish()

        def attempt() -> None:
            if client.service_is_ready():
                client.call_async(request).add_done_callback(done)
            elif time.monotonic() > deadline:
                job.errors.append(f'{node} has no {suffix} service')
                job.finish()
            else:  # a client just made, or a node just started: not discovered yet
                self._later(0.05, attempt)

        attempt()

    def _later(self, delay: float, fn) -> None:
        """Run `fn` once, `delay` s from now, on the executor."""
        timer = None

        def fire() -> None:
            self.destroy_timer(timer)
            fn()

        timer = self.create_timer(delay, fire)

    def _on_param_job(self, job: ParamJob) -> None:
        self.counts['parameter_requests'] += 1
        job.start()  # held until every first call is issued
        if job.kind == 'get' and not job.items:
            for node in self._param_nodes():
                self._call(
                    job,
                    node,
                    ListParameters,
                    'list_parameters',
                    ListParameters.Request(),
                    lambda r, n=node: self._get(job, n, list(r.result.names)),
                )
        elif job.kind == 'get':
            for node, names in by_node(job.items, job.errors).items():
                self._get(job, node, names)
        else:
            values = {p.name: p.get_value() for p in job.items}
            for node, names in by_node(list(values), job.errors).items():
                self._call(
                    job,
                    node,
                    GetParameters,
                    'get_parameters',
                    GetParameters.Request(names=names),
                    lambda r, n=node, ns=names: self._set(job, n, ns, r.values, values),
                )
        job.finish()

    def _get(self, job: ParamJob, node: str, names: list[str]) -> None:
        def got(response) -> None:
            for name, value in zip(names, response.values):
                kind, v = lv.from_ros(value)
                if kind != lv.NOT_SET:
                    job.put(lv.param_name(node, name), (kind, v))

        if names:
            self._call(
                job, node, GetParameters, 'get_parameters', GetParameters.Request(names=names), got
            )

    def _set(
        self, job: ParamJob, node: str, names: list[str], current: list, values: dict
    ) -> None:
        request = SetParameters.Request()
        for name, value in zip(names, current):
            full = lv.param_name(node, name)
            try:
                kind, v = lv.to_ros(values[full], int(value.type))
            except ValueError as exc:
                job.errors.append(f'{full}: {exc}')
                continue
            pv = ParameterValue(type=kind)
            setattr(pv, lv.field_name(kind), v)
            request.parameters.append(RosParameter(name=name, value=pv))

        def set_done(response) -> None:
            for p, result in zip(request.parameters, response.results):
                if not result.successful:
                    job.errors.append(f'{lv.param_name(node, p.name)}: {result.reason}')
            self._get(job, node, names)  # what the node holds now, set or not

        if request.parameters:
            self._call(job, node, SetParameters, 'set_parameters', request, set_done)
        else:
            self._get(job, node, names)

    def _on_param_subscribe(self, names: list[str]) -> None:
        self._param_names.update(names)
        if self._param_events is None and self._param_names:
            self._param_events = self.create_subscription(
                ParameterEvent,
                '/parameter_events',
                self._on_parameter_event,
                10,
                event_callbacks=_LEAN,
            )

    def _on_param_unsubscribe(self, names: list[str]) -> None:
        self._param_names.difference_update(names)
        if self._param_events is not None and not self._param_names:
            self.destroy_subscription(self._param_events)
            self._param_events = None

    def _on_parameter_event(self, event: ParameterEvent) -> None:
        changed = []
        for p in [*event.new_parameters, *event.changed_parameters]:
            full = lv.param_name(event.node, p.name)
            kind, v = lv.from_ros(p.value)
            if full in self._param_names and kind != lv.NOT_SET:
                changed.append(to_foxglove(full, (kind, v)))
        if changed:
            self.server.publish_parameter_values(changed)
