"""lib/graph.sh's network environment.

a local graph never reaches another host, whatever the shell holds.
"""

import os
from pathlib import Path
import subprocess

import pytest

GRAPH_SH = Path(__file__).resolve().parents[1] / 'raptor_bringup_scripts' / 'lib' / 'graph.sh'


def graph_env(network: str | None, **env: str) -> tuple[list[str], str]:
    """ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_STATIC_PEERS after graph_env, and its log."""
    script = (
        f'{"GRAPH_NETWORK=" + network + "; " if network else ""}source "{GRAPH_SH}"; '
        'ROS_DOMAIN_ID=77 graph_env; echo "$ROS_AUTOMATIC_DISCOVERY_RANGE"; '
        'echo "${ROS_STATIC_PEERS-unset}"'
    )
    base = {k: v for k, v in os.environ.items() if not k.startswith('ROS_')}
    out = subprocess.run(
        ['bash', '-c', script],
        env={**base, **env},
        capture_output=True,
        text=True,
        timeout=20,
        check=True,
    )
    return out.stdout.split(), out.stderr


@pytest.mark.parametrize('network', [None, 'local'])
def test_a_local_graph_drops_subnet_discovery_and_static_peers(network):
    values, log = graph_env(
        network, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', ROS_STATIC_PEERS='10.9.8.7'
    )
    assert values == ['LOCALHOST', 'unset']
    assert 'ignoring ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET ROS_STATIC_PEERS=10.9.8.7' in log


def test_a_local_graph_in_a_clean_shell_says_nothing():
    values, log = graph_env(None)
    assert values == ['LOCALHOST', 'unset'] and 'ignoring' not in log


@pytest.mark.parametrize('network', ['vehicle', 'inherit'])
def test_vehicle_and_joining_scripts_keep_the_shell_network(network):
    values, _ = graph_env(
        network, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', ROS_STATIC_PEERS='10.9.8.7'
    )
    assert values == ['SUBNET', '10.9.8.7']
    assert graph_env(network)[0] == ['LOCALHOST', 'unset']


def graph_params(*triplets: str) -> dict:
    """Return the parameters file of lib/graph.sh's graph_params for NODE KEY VALUE triplets."""
    import tempfile

    import yaml

    with tempfile.TemporaryDirectory() as tmp:
        file = Path(tmp) / 'params.yaml'
        args = ' '.join(f'"${{{i + 1}}}"' for i in range(len(triplets)))
        subprocess.run(
            [
                'bash',
                '-c',
                f'source "{GRAPH_SH}"; graph_params "{file}" {args}',
                'bash',
                *triplets,
            ],
            check=True,
            timeout=30,
            capture_output=True,
        )
        return yaml.safe_load(file.read_text())


def test_graph_params_types_numbers_and_lists_and_keeps_every_other_value_a_string():
    nasty = [
        "/tmp/it's here/run.mcap",
        'thesis\n/raptor/sim_plant:\n  ros__parameters:\n    end_stops: false',
        '{initial_configuration: [1, 2]}',
        'a: b',
        "'quoted'",
    ]
    doc = graph_params(
        'mcap_record',
        'output',
        nasty[0],
        'joy_script',
        'profile',
        nasty[1],
        'joy_script',
        'other',
        nasty[2],
        'joy_script',
        'colon',
        nasty[3],
        'joy_script',
        'q',
        nasty[4],
        'sim_plant',
        'publish_rate',
        '100',
        'smc_controller',
        'control_period',
        '0.010000',
        'smc_controller',
        'flag',
        'true',
        'mcap_record',
        'topics',
        '[joint_states, /tf]',
    )
    assert set(doc) == {
        '/raptor/mcap_record',
        '/raptor/joy_script',
        '/raptor/sim_plant',
        '/raptor/smc_controller',
    }
    joy = doc['/raptor/joy_script']['ros__parameters']
    assert [joy['profile'], joy['other'], joy['colon'], joy['q']] == nasty[1:]
    rec = doc['/raptor/mcap_record']['ros__parameters']
    assert rec == {'output': nasty[0], 'topics': ['joint_states', '/tf']}
    assert doc['/raptor/sim_plant']['ros__parameters'] == {'publish_rate': 100}
    assert doc['/raptor/smc_controller']['ros__parameters'] == {
        'control_period': 0.01,
        'flag': True,
    }


def _isolation(network: str | None, **env: str) -> str:
    script = (
        f'source "{GRAPH_SH}"; {"graph_network_option " + network + "; " if network else ""}'
        'export ROS_DOMAIN_ID=77; graph_env 2>/dev/null; graph_isolation'
    )
    base = {k: v for k, v in os.environ.items() if not k.startswith('ROS_')}
    return subprocess.run(
        ['bash', '-c', script],
        env={**base, **env},
        capture_output=True,
        text=True,
        timeout=20,
        check=True,
    ).stdout.strip()


def test_the_isolation_line_says_how_far_discovery_reaches():
    shell = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_STATIC_PEERS': '10.9.8.7'}
    assert (
        _isolation(None, **shell)
        == 'ROS_DOMAIN_ID=77, discovery on this machine only (LOCALHOST, no static peers)'
    )
    assert _isolation('local', **shell) == _isolation(None)
    assert _isolation('inherit', **shell) == (
        'ROS_DOMAIN_ID=77, discovery beyond this machine '
        '(ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, ROS_STATIC_PEERS=10.9.8.7)'
    )


@pytest.mark.parametrize('script', ['record.sh', 'replay.sh'])
def test_record_and_replay_stay_local_unless_told_and_refuse_a_bad_network(script, tmp_path):
    """They source graph.sh without GRAPH_NETWORK (sealed by default).

    --network takes only local|inherit.
    """
    text = (GRAPH_SH.parents[1] / script).read_text()
    assert 'GRAPH_NETWORK=' not in text and '--network) graph_network_option' in text
    args = [str(tmp_path / 'none.mcap')] if script == 'replay.sh' else []
    touch = tmp_path / 'none.mcap'
    touch.write_bytes(b'')
    out = subprocess.run(
        [
            'bash',
            str(GRAPH_SH.parents[1] / script),
            *args,
            '--network',
            'subnet',
            '--out',
            str(tmp_path / 'o'),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, 'RAPTOR_SKIP_SETUP': '1'},
    )
    assert out.returncode != 0 and "--network: 'subnet' is not local or inherit" in out.stderr, (
        out.stderr
    )
