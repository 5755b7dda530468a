"""lib/graph.sh's network environment: a local graph never reaches another host, whatever the shell holds."""
import os
import subprocess
from pathlib import Path

import pytest

GRAPH_SH = Path(__file__).resolve().parents[1] / 'raptor_bringup_scripts' / 'lib' / 'graph.sh'


def graph_env(network: str | None, **env: str) -> tuple[list[str], str]:
    """ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_STATIC_PEERS after graph_env, and its log."""
    script = (f'{"GRAPH_NETWORK=" + network + "; " if network else ""}source "{GRAPH_SH}"; '
              'ROS_DOMAIN_ID=77 graph_env; echo "$ROS_AUTOMATIC_DISCOVERY_RANGE"; echo "${ROS_STATIC_PEERS-unset}"')
    base = {k: v for k, v in os.environ.items() if not k.startswith('ROS_')}
    out = subprocess.run(['bash', '-c', script], env={**base, **env}, capture_output=True, text=True, timeout=20,
                         check=True)
    return out.stdout.split(), out.stderr


@pytest.mark.parametrize('network', [None, 'local'])
def test_a_local_graph_drops_subnet_discovery_and_static_peers(network):
    values, log = graph_env(network, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', ROS_STATIC_PEERS='10.9.8.7')
    assert values == ['LOCALHOST', 'unset']
    assert 'ignoring ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET ROS_STATIC_PEERS=10.9.8.7' in log


def test_a_local_graph_in_a_clean_shell_says_nothing():
    values, log = graph_env(None)
    assert values == ['LOCALHOST', 'unset'] and 'ignoring' not in log


@pytest.mark.parametrize('network', ['vehicle', 'inherit'])
def test_vehicle_and_joining_scripts_keep_the_shell_network(network):
    values, _ = graph_env(network, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', ROS_STATIC_PEERS='10.9.8.7')
    assert values == ['SUBNET', '10.9.8.7']
    assert graph_env(network)[0] == ['LOCALHOST', 'unset']
