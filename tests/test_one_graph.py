"""One graph per domain (issue 29, attacks 1 and 9).

The scripts' domain lock, their refusal of a domain whose arm already has a commander, replay
beside a live graph, the environment checked before use.

Cheap on purpose: each script is stopped as soon as it has said what it does.
"""

from __future__ import annotations

import fcntl
from pathlib import Path
import re
import time

from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from raptor_bringup_scripts.recording.recorder import Rosbag2McapWriter
from raptor_description.rosbag2_qos import Qos, to_yaml

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / 'raptor_bringup_scripts'
T0 = 1_000_000_000_000  # [ns]


def _wait_log(procs, proc, pattern: str, timeout: float) -> re.Match:
    end = time.monotonic() + timeout
    while True:
        match = re.search(pattern, procs.log(proc))
        if match:
            return match
        assert proc.poll() is None or time.monotonic() < end, procs.log(proc)
        assert time.monotonic() < end, f'no {pattern!r} within {timeout} s:\n{procs.log(proc)}'
        time.sleep(0.1)


def _free_domain() -> str:
    """Return a domain id whose lock no process holds now (it is not held on return)."""
    for domain in range(101, 200):
        with open(f'/tmp/raptor_ros_domain_{domain}.lock', 'a+') as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                continue
            return str(domain)
    raise RuntimeError('no free domain id in 101..199')


def _second_is_refused(procs, tmp_path, script: str, *args: str, domain: str | None = None):
    """Start `script` on a free domain, then a second one in it: refused. Return the first, id.

    domain None: the first claims a free id of its own, as a user's first sim.sh does.
    """
    first = procs.start(
        [str(SCRIPTS / script), '--out', str(tmp_path / 'a'), *args],
        name=f'first {script}',
        env={'ROS_DOMAIN_ID': domain},
    )
    domain = _wait_log(procs, first, r'ROS_DOMAIN_ID=(\d+), discovery', 60).group(1)
    second = procs.start(
        [str(SCRIPTS / script), '--out', str(tmp_path / 'b'), *args],
        name=f'second {script}',
        env={'ROS_DOMAIN_ID': domain},
    )
    assert second.wait(timeout=60) == 1
    log = procs.log(second)
    held = f'ROS_DOMAIN_ID={domain} is in use by another graph on this machine ({script} pid'
    assert held in log, log
    assert 'started ' not in log, log
    return first, domain


def test_a_second_sim_sh_in_the_domain_of_a_running_one_is_refused(procs, tmp_path):
    """Attack 1: two sim.sh with the same exported ROS_DOMAIN_ID became one graph (7.1x)."""
    first, domain = _second_is_refused(procs, tmp_path, 'sim.sh', '--no-live-view')
    # record.sh joins that graph (it records, it commands nothing) and says whose it is.
    record = procs.start(
        [str(SCRIPTS / 'record.sh'), '--duration', '1', '--out', str(tmp_path / 'r')],
        name='record',
        env={'ROS_DOMAIN_ID': domain},
    )
    assert record.wait(timeout=60) == 0, procs.log(record)
    assert f'ROS_DOMAIN_ID={domain} belongs to another graph (sim.sh pid' in procs.log(record)
    procs.stop(first)


def test_sim_sh_refuses_a_domain_whose_arm_already_has_a_commander(ros, procs, tmp_path):
    """A graph started by hand (no lock): its effort_cmd publisher is found and named."""
    ros.node.create_publisher(Float64MultiArray, '/raptor/effort_cmd', 10)
    proc = procs.start(  # a loaded machine may take more than the 2 s default to discover it
        [str(SCRIPTS / 'hil.sh'), '--out', str(tmp_path / 'h'), '--no-live-view'],
        name='hil.sh',
        env={'RAPTOR_DISCOVERY_WAIT': '6'},
    )
    assert proc.wait(timeout=60) == 1
    log = procs.log(proc)
    assert (
        f'refusing to start: /raptor/effort_cmd has publishers: /{ros.node.get_name()}' in log
    ), log
    assert 'started ' not in log, log


def test_a_second_rov_sh_in_the_domain_of_a_running_one_is_refused(procs, tmp_path):
    """Issue 29 review: rov.sh (the arm's host, across a tether) took no domain lock."""
    first, _ = _second_is_refused(procs, tmp_path, 'rov.sh', '--no-report', domain=_free_domain())
    procs.stop(first)


def test_the_tether_scripts_need_a_domain_id(procs, tmp_path):
    """Two hosts meet in one domain: an id claimed on each would differ, and they never meet."""
    for script in ('rov.sh', 'topside.sh'):
        proc = procs.start(
            [str(SCRIPTS / script), '--out', str(tmp_path / script)],
            name=script,
            env={'ROS_DOMAIN_ID': None},
        )
        assert proc.wait(timeout=30) == 1
        log = procs.log(proc)
        assert 'ROS_DOMAIN_ID is not set' in log and 'started ' not in log, log


def test_rov_sh_and_topside_sh_refuse_a_domain_where_what_they_write_has_a_writer(
    ros, procs, tmp_path
):
    """Issue 29 review: neither tether script probed for another commander of the arm.

    rov.sh refuses another effort_cmd writer (a second ROV graph); topside.sh another
    joint_setpoint writer (a second topside), and neither refuses the other end's topics.
    """
    ros.node.create_publisher(Float64MultiArray, '/raptor/effort_cmd', 10)
    ros.node.create_publisher(JointState, '/raptor/joint_setpoint', 10)
    env = {'RAPTOR_DISCOVERY_WAIT': '6'}  # a loaded machine may take more than 2 s to discover
    rov = procs.start(
        [str(SCRIPTS / 'rov.sh'), '--out', str(tmp_path / 'r'), '--no-report'],
        name='rov.sh',
        env=env,
    )
    topside = procs.start(
        [str(SCRIPTS / 'topside.sh'), '--out', str(tmp_path / 't'), '--no-live-view'],
        name='topside.sh',
        env=env,
    )
    me = f'/{ros.node.get_name()}'
    for proc, topic in ((rov, 'effort_cmd'), (topside, 'joint_setpoint')):
        assert proc.wait(timeout=60) == 1
        log = procs.log(proc)
        assert f'refusing to start: /raptor/{topic} has publishers: {me} (' in log, log
        assert 'started ' not in log, log


def _effort_run(path: Path) -> None:
    w = Rosbag2McapWriter(path)
    w.add_topic('/raptor/effort_cmd', 'std_msgs/msg/Float64MultiArray', to_yaml([Qos()]))
    for k in range(50):
        msg = Float64MultiArray(data=[0.0, 900.0, 0.0, 0.0, 0.0, 0.0])
        w.write('/raptor/effort_cmd', T0 + k * 10_000_000, serialize_message(msg))
    w.close()


def test_replay_plays_beside_a_live_graph_and_live_only_where_nothing_applies_commands(
    ros, procs, tmp_path
):
    """Attack 1: replay.sh of an old run into a live hil.sh drove the emulated arm 3.4 m."""
    run = tmp_path / 'old.mcap'
    _effort_run(run)
    live, beside = [], []
    ros.node.create_subscription(
        Float64MultiArray, '/raptor/effort_cmd', live.append, 100
    )  # an arm that applies effort_cmd
    ros.node.create_subscription(
        Float64MultiArray, '/replay/raptor/effort_cmd', beside.append, 100
    )
    replay = procs.start(  # paused until its publisher is seen here (a loaded machine)
        [str(SCRIPTS / 'replay.sh'), str(run), '--start-paused', '--out', str(tmp_path / 'p')],
        name='replay',
    )
    ros.spin_until(
        lambda: ros.node.count_publishers('/replay/raptor/effort_cmd') > 0, 60, 'the replay'
    )
    ros.spin_for(1.0)  # and our subscription seen there
    resume = ros.node.create_client(Trigger, '/replay/mcap_replay/resume')
    ros.spin_until(resume.service_is_ready, 30, 'its ~/resume service')
    future = resume.call_async(Trigger.Request())
    ros.spin_until(future.done, 10, 'resumed')
    ros.spin_until(lambda: replay.poll() is not None, 60, 'replay.sh to end')
    ros.spin_for(0.2)
    assert replay.returncode == 0, procs.log(replay)
    assert live == [] and len(beside) > 0, (len(live), len(beside))
    refused = procs.start(
        [str(SCRIPTS / 'replay.sh'), str(run), '--live', '--out', str(tmp_path / 'q')],
        name='replay_live',
        env={'RAPTOR_DISCOVERY_WAIT': '6'},
    )
    ros.spin_until(lambda: refused.poll() is not None, 60, 'replay.sh --live to end')
    assert refused.returncode == 1 and live == []
    assert (
        f'--live refused: /raptor/effort_cmd has subscribers: /{ros.node.get_name()}'
        in procs.log(refused)
    )


def test_the_environment_is_checked_before_bash_arithmetic_sees_it(procs, tmp_path):
    """Attack 9: RAPTOR_STOP_TIMEOUT went through bash arithmetic (command substitution ran)."""
    witness = tmp_path / 'ran'
    for name, value in (
        ('RAPTOR_STOP_TIMEOUT', f'GRAPH_PIDS[$(touch {witness})]'),  # runs in main's arithmetic
        ('RAPTOR_NS', '/raptor; touch x'),
        ('ROS_DOMAIN_ID', '1e3'),
        ('RAPTOR_EXECUTOR', 'multi'),
    ):
        proc = procs.start(
            [str(SCRIPTS / 'record.sh'), '--duration', '1', '--out', str(tmp_path / 'r')],
            name=f'record_{name}',
            env={name: value},
        )
        assert proc.wait(timeout=60) == 1
        assert f'ERROR: {name}: ' in procs.log(proc) and 'started ' not in procs.log(proc)
    assert not witness.exists()
