"""The loop rate has one owner, config/graph.yaml: the loop nodes' parameters agree with it."""

import subprocess
import sys

import pytest
import yaml

from raptor_bringup_scripts import graph_config, param_docs
from raptor_bringup_scripts.graph_config import (
    disagreement,
    load_graph,
    LOOP_PARAMETERS,
    loop_values,
    node_params,
)

ROOT = param_docs.ROOT
PARAMS_YAML = ROOT / 'raptor_bringup_scripts' / 'lib' / 'params_yaml.py'


def _defaults(node: str) -> dict:
    """Return a node's packaged defaults: its config/<node>.yaml, or its SPECS."""
    docs = next(d for d in param_docs.NODES if d.node == node)
    if docs.defaults:
        doc = yaml.safe_load((ROOT / docs.defaults).read_text())
        return doc['/**']['ros__parameters']
    return {s.name: s.default for s in param_docs.load_specs(docs.specs)}


def test_every_loop_nodes_packaged_default_is_the_graphs_loop_rate():
    graph = load_graph()
    values = {p: _defaults(p.node)[p.key] for p in LOOP_PARAMETERS}
    assert disagreement(values) is None
    assert {round(p.rate(v), 6) for p, v in values.items()} == {graph.loop_rate}
    # sim_plant's lock-step period (plant time per effort_cmd) is the controller's too; the
    # scripts run sim_plant in real time and do not set it (it must be a multiple of
    # integration_dt, which 1/150 s is not)
    assert (
        _defaults('sim_plant')['control_period'] == _defaults('smc_controller')['control_period']
    )


def test_a_loop_node_out_of_step_is_named():
    values = {p: p.value(100.0) for p in LOOP_PARAMETERS}
    smc = next(p for p in LOOP_PARAMETERS if p.node == 'smc_controller')
    values[smc] = 0.008
    problem = disagreement(values)
    assert problem and 'smc_controller control_period 0.008 (125 Hz)' in problem


def test_nested_namespaces_count_and_a_bad_loop_value_is_refused_by_name():
    flat = {'/raptor/smc_controller': {'ros__parameters': {'control_period': 0.01}}}
    nested = {'/raptor': {'dls_ik': {'ros__parameters': {'rate': 30.0}}}}
    problem = disagreement(loop_values([flat, nested]))  # ROS 2 reads both layouts
    assert problem and 'dls_ik rate 30 (30 Hz)' in problem
    zero = {'/raptor/smc_controller': {'ros__parameters': {'control_period': 0}}}
    with pytest.raises(ValueError, match='/raptor/smc_controller control_period: must be > 0'):
        loop_values([zero])


@pytest.mark.parametrize('rate', ['100', '150.0', '250'])
def test_the_params_file_a_script_writes_agrees_at_any_rate(tmp_path, rate):
    out = subprocess.run(
        [sys.executable, '-m', 'raptor_bringup_scripts.graph_config', 'params', '--rate', rate],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    path = tmp_path / 'params.yaml'
    subprocess.run([sys.executable, str(PARAMS_YAML), str(path), '/raptor', *out], check=True)
    doc = yaml.safe_load(path.read_text())
    values = loop_values([doc])
    assert set(values) == set(LOOP_PARAMETERS)
    assert disagreement(values) is None
    assert {round(p.rate(v), 3) for p, v in values.items()} == {float(rate)}
    assert isinstance(doc['/raptor/dls_ik']['ros__parameters']['rate'], float)
    check = [sys.executable, '-m', 'raptor_bringup_scripts.graph_config', 'check', str(path)]
    assert subprocess.run(check).returncode == 0
    user = tmp_path / 'user.yaml'
    user.write_text('/**/sim_plant:\n  ros__parameters:\n    publish_rate: 200.0\n')
    bad = subprocess.run([*check, str(user)], capture_output=True, text=True)
    assert bad.returncode == 1 and 'sim_plant publish_rate 200' in bad.stderr, bad.stderr


def test_hil_gets_the_response_timeout_and_every_run_the_loop_delay():
    graph = load_graph()
    params = {(n, k): v for n, k, v in node_params(graph, 200.0, emulated_line=True)}
    assert params[('rs485_driver', 'response_timeout')] == pytest.approx(
        graph.emulated_response / 200.0
    )
    assert params[('smc_controller', 'loop_delay')] == graph.loop_delay
    assert params[('smc_controller', 'control_period')] == 0.005
    assert ('rs485_driver', 'response_timeout') not in dict.fromkeys(
        (n, k) for n, k, _ in node_params(graph)
    )


@pytest.mark.parametrize('rate', ['50', '99.9', '251', 'nan', 'inf', '', 'fast', '-100'])
def test_a_rate_outside_the_scripts_range_is_refused(rate):
    with pytest.raises(ValueError, match=f"--rate: '{rate}' is not a loop rate in 100..250 Hz"):
        node_params(load_graph(), rate)
    with pytest.raises(ValueError, match=f"--cycle-rate: '{rate}' is not a loop rate"):
        node_params(load_graph(), rate, rate_option='--cycle-rate')


def test_a_bad_graph_file_is_refused(tmp_path):
    bad = tmp_path / 'graph.yaml'
    bad.write_text('loop_rate: 100.0\nloop_delay: .inf\nemulated_response: 0.9\n')
    with pytest.raises(ValueError, match='loop_delay: expected a finite number'):
        graph_config.load_graph(bad)


def _spec(node: str, key: str):
    docs = next(d for d in param_docs.NODES if d.node == node)
    return next(s for s in param_docs.load_specs(docs.specs) if s.name == key)


def test_a_graph_wide_parameter_set_on_a_running_node_is_refused():
    """The loop nodes agree at start (check); a set on one running node would break that.

    Every parameter graph_config gives a node (ros2 param set, live_view's parameter bridge)
    is read-only in the node's own declaration, each loop rate naming graph.yaml.
    """
    import rclpy
    from rclpy.parameter import Parameter

    from raptor_description.ros.node import Params

    graph = load_graph()
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        for n, (node, key, value) in enumerate(node_params(graph, 150.0, emulated_line=True)):
            spec = _spec(node, key)
            if any(p.node == node and p.key == key for p in LOOP_PARAMETERS):
                assert 'graph.yaml' in spec.description, (node, key)
            probe = rclpy.create_node(f'{node}_probe_{n}', context=context)
            try:
                params = Params(probe, [spec])
                result = probe.set_parameters([Parameter(key, value=float(value))])[0]
                assert not result.successful, f'{node} {key} changed while running'
                assert 'read-only' in result.reason
                assert params[key] == spec.default
            finally:
                probe.destroy_node()
    finally:
        rclpy.shutdown(context=context)
