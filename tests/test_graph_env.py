"""lib/graph.sh's network environment.

a local graph never reaches another host, whatever the shell holds, and runs Fast DDS over UDPv4
on 127.0.0.1 alone (no shared memory), as the test suite does.
"""

import os
from pathlib import Path
import subprocess
import sys
import textwrap

import pytest
from std_msgs.msg import String

from raptor_bringup_scripts.process_group import (
    localhost_graph_env,
    LOCALHOST_PROFILE,
    NOT_INHERITED,
)

GRAPH_SH = Path(__file__).resolve().parents[1] / 'raptor_bringup_scripts' / 'lib' / 'graph.sh'
PROFILE = str(LOCALHOST_PROFILE)
DDS_PREFIXES = ('ROS_', 'FASTRTPS_', 'FASTDDS_')


def graph_env(network: str | None, **env: str) -> tuple[list[str], str]:
    """Discovery range, static peers and Fast DDS profile after graph_env, and its log."""
    script = (
        f'{"GRAPH_NETWORK=" + network + "; " if network else ""}source "{GRAPH_SH}"; '
        'ROS_DOMAIN_ID=77 graph_env; echo "$ROS_AUTOMATIC_DISCOVERY_RANGE"; '
        'echo "${ROS_STATIC_PEERS-unset}"; echo "${FASTRTPS_DEFAULT_PROFILES_FILE-unset}"'
    )
    base = {k: v for k, v in os.environ.items() if not k.startswith(DDS_PREFIXES)}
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
def test_a_local_graph_drops_subnet_discovery_static_peers_and_transports(network):
    values, log = graph_env(
        network,
        ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
        ROS_STATIC_PEERS='10.9.8.7',
        FASTDDS_BUILTIN_TRANSPORTS='SHM',
    )
    assert values == ['SYSTEM_DEFAULT', 'unset', PROFILE]
    assert 'ignoring ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET ROS_STATIC_PEERS=10.9.8.7' in log
    assert 'FASTDDS_BUILTIN_TRANSPORTS=SHM' in log


@pytest.mark.parametrize('variable', NOT_INHERITED)
def test_the_scripts_and_the_test_suite_drop_the_same_variables(variable):
    script = (
        f'source "{GRAPH_SH}"; ROS_DOMAIN_ID=77 graph_env 2>/dev/null; '
        f'echo "${{{variable}-unset}}"'
    )
    base = {k: v for k, v in os.environ.items() if not k.startswith(DDS_PREFIXES)}
    out = subprocess.run(
        ['bash', '-c', script],
        env={**base, variable: '1'},
        capture_output=True,
        text=True,
        timeout=20,
        check=True,
    )
    assert out.stdout.split() == ['unset']
    assert variable not in localhost_graph_env({variable: '1'})


def test_a_local_graph_in_a_clean_or_already_local_shell_says_nothing():
    values, log = graph_env(None)
    assert values == ['SYSTEM_DEFAULT', 'unset', PROFILE] and 'ignoring' not in log
    _, log = graph_env(None, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    assert 'ignoring' not in log
    _, log = graph_env(
        None,
        ROS_AUTOMATIC_DISCOVERY_RANGE='SYSTEM_DEFAULT',
        FASTRTPS_DEFAULT_PROFILES_FILE=PROFILE,
    )
    assert 'ignoring' not in log  # what the test suite and a nested script hold


def test_a_local_graph_replaces_another_fast_dds_profile():
    values, log = graph_env(None, FASTRTPS_DEFAULT_PROFILES_FILE='/tmp/other.xml')
    assert values == ['SYSTEM_DEFAULT', 'unset', PROFILE]
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE=/tmp/other.xml' in log


def test_the_shared_memory_transport_is_a_choice_and_a_bad_one_is_refused():
    assert graph_env(None, RAPTOR_LOCAL_TRANSPORT='shm')[0] == ['LOCALHOST', 'unset', 'unset']
    with pytest.raises(subprocess.CalledProcessError) as bad:
        graph_env(None, RAPTOR_LOCAL_TRANSPORT='tcp')
    assert "RAPTOR_LOCAL_TRANSPORT: 'tcp' is not udp or shm" in bad.value.stderr


@pytest.mark.parametrize('network', ['vehicle', 'inherit'])
def test_vehicle_and_joining_scripts_keep_the_shell_network(network):
    values, _ = graph_env(
        network, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', ROS_STATIC_PEERS='10.9.8.7'
    )
    assert values == ['SUBNET', '10.9.8.7', 'unset']
    assert graph_env(network)[0] == ['LOCALHOST', 'unset', 'unset']


# A publisher in another process, with the environment the test suite gives it (conftest.py).
TALKER = textwrap.dedent("""
    import rclpy, time
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node('talker')
    pub = node.create_publisher(String, 'dds_check', 10)
    end = time.monotonic() + 20.0
    while time.monotonic() < end:
        pub.publish(String(data='hello'))
        rclpy.spin_once(node, timeout_sec=0.05)
""")


def shared_memory_segments(pid: int | str) -> list[str]:
    """Fast DDS shared-memory segments a process has mapped."""
    maps = Path(f'/proc/{pid}/maps').read_text().splitlines()
    return sorted({line.split()[-1] for line in maps if '/dev/shm/fastrtps' in line})


def test_the_local_profile_loads_and_carries_a_topic_without_shared_memory(ros):
    """A broken profile is silently replaced by Fast DDS's defaults: look at what is mapped."""
    assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == PROFILE
    got = []
    ros.node.create_subscription(String, '/dds_check', got.append, 10)
    talker = ros.start([sys.executable, '-c', TALKER], name='talker')
    ros.spin_until(lambda: len(got) >= 3, 30.0, 'messages from the talker')
    assert shared_memory_segments('self') == []
    assert shared_memory_segments(talker.pid) == []
    assert talker.poll() is None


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
    base = {k: v for k, v in os.environ.items() if not k.startswith(DDS_PREFIXES)}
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
    assert _isolation(None, **shell) == (
        f'ROS_DOMAIN_ID=77, discovery on this machine only (UDPv4 on 127.0.0.1 alone: {PROFILE})'
    )
    assert _isolation('local', **shell) == _isolation(None)
    assert _isolation('inherit', ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST') == (
        'ROS_DOMAIN_ID=77, discovery on this machine only (LOCALHOST, no static peers)'
    )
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
