"""Two hosts as network namespaces joined by a veth: DDS discovery, link drop, netem, relay delay.

Where the machine cannot create namespaces these tests say why and skip; the
loopback variant of the tether scenario (test_tether_system.py) still runs.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import statistics
import subprocess
import sys
import time
from typing import Iterator

import pytest
from tether_scenario import SUBNET_ENV

from raptor_bringup_scripts.reports.run_checks import loop_rate_failures
from raptor_bringup_scripts.tether.tether_net import (
    netns_unavailable_reason,
    remove_stale,
    ROV,
    TetherNet,
    TOPSIDE,
)
from raptor_bringup_scripts.tether.tether_relay import TetherConditions

NETNS_REASON = netns_unavailable_reason()
PROBE = [sys.executable, '-m', 'raptor_bringup_scripts.tether.tether_probe_node']


@pytest.fixture
def tether() -> Iterator[TetherNet]:
    """Give a fresh topside/ROV namespace pair for this test, deleted afterwards."""
    if NETNS_REASON:
        pytest.skip(
            f'network namespaces unavailable here ({NETNS_REASON}); '
            'the loopback tether scenario covers the behaviour'
        )
    remove_stale()
    net = TetherNet(f'{os.getpid()}_{os.environ["ROS_DOMAIN_ID"]}')
    with net:
        yield net
    assert not net.exists(), 'namespaces left behind'


def _rx_lines(log: str) -> list[tuple[int, int]]:
    return [
        (int(a), int(b))
        for _, a, b in (ln.split() for ln in log.splitlines() if ln.startswith('rx '))
    ]


def _wait_rx(procs, proc, count: int, timeout: float) -> list[tuple[int, int]]:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        rx = _rx_lines(procs.log(proc))
        if len(rx) >= count:
            return rx
        assert proc.poll() is None, 'listener exited early'
        time.sleep(0.1)
    pytest.fail(f'fewer than {count} messages crossed the veth within {timeout} s')


def test_namespaces_are_unique_and_removed(tether: TetherNet) -> None:
    assert tether.exists()
    assert str(os.getpid()) in tether.ns[TOPSIDE] and os.environ['ROS_DOMAIN_ID'] in tether.ns[ROV]
    shown = subprocess.run(
        ['ip', '-n', tether.ns[TOPSIDE], 'addr', 'show', tether.dev[TOPSIDE]],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert tether.addr[TOPSIDE] in shown and 'UP' in shown
    tether.close()
    assert not tether.exists()


def test_dds_crosses_the_veth_and_stops_when_the_link_drops(procs, tether: TetherNet) -> None:
    ip = shutil.which('ip')
    assert ip
    listener = procs.start(
        [ip, *tether.prefix(TOPSIDE)[1:], *PROBE, 'listen', '--duration', '60'],
        name='listener',
        env=SUBNET_ENV,
    )
    procs.start(
        [ip, *tether.prefix(ROV)[1:], *PROBE, 'talk', '--rate', '50', '--duration', '60'],
        name='talker',
        env=SUBNET_ENV,
    )
    rx = _wait_rx(procs, listener, 25, timeout=20.0)
    lat = [(a - b) * 1e-9 for a, b in rx]
    assert statistics.median(lat) < 0.05, (
        'an unloaded veth should carry a message in well under 50 ms'
    )

    tether.set_link(False)
    time.sleep(0.5)  # messages already in flight
    before = len(_rx_lines(procs.log(listener)))
    time.sleep(2.0)
    assert len(_rx_lines(procs.log(listener))) == before, 'messages crossed a veth that is down'

    tether.set_link(True)
    _wait_rx(procs, listener, before + 25, timeout=20.0)


def test_netem_detection_reports_what_it_did(tether: TetherNet) -> None:
    result = tether.netem(TetherConditions(delay=0.05, jitter=0.01, loss=0.01))
    qdisc = subprocess.run(
        ['tc', '-n', tether.ns[TOPSIDE], 'qdisc', 'show', 'dev', tether.dev[TOPSIDE]],
        capture_output=True,
        text=True,
    ).stdout
    print(f'tc netem applied: {result.applied} {result.reason}')
    if result.applied:
        assert 'netem' in qdisc and 'delay 50ms' in qdisc
    else:
        assert 'netem' not in qdisc and result.reason.startswith(
            ('tc netem refused', 'tc not runnable')
        )


def test_relay_delays_messages_across_the_veth(procs, tether: TetherNet, tmp_path: Path) -> None:
    """Talker on the ROV, relay + listener on the topside: 200 ms added to the veth's latency."""
    ip = shutil.which('ip')
    assert ip
    relay = str(Path(sys.executable).parent / 'tether_relay')
    listener = procs.start(
        [
            ip,
            *tether.prefix(TOPSIDE)[1:],
            *PROBE,
            'listen',
            '--topic',
            'delayed',
            '--duration',
            '60',
        ],
        name='listener',
        env=SUBNET_ENV,
    )
    procs.start(
        [
            ip,
            *tether.prefix(TOPSIDE)[1:],
            relay,
            '--ros-args',
            '-p',
            'delay:=0.2',
            '-p',
            'jitter:=0.01',
            '-p',
            'routes:=["sensor_msgs/msg/JointState tether_probe delayed"]',
        ],
        name='relay',
        env=SUBNET_ENV,
    )
    procs.start(
        [ip, *tether.prefix(ROV)[1:], *PROBE, 'talk', '--rate', '50', '--duration', '60'],
        name='talker',
        env=SUBNET_ENV,
    )
    rx = _wait_rx(procs, listener, 100, timeout=25.0)
    lat = sorted((a - b) * 1e-9 for a, b in rx[10:])
    assert lat[0] >= 0.19 - 0.002, 'released before delay - jitter'
    assert 0.19 <= statistics.median(lat) <= 0.25  # upper side: scheduling on a loaded machine


def test_sim_sh_reaches_no_other_host_whatever_the_shell_holds(
    procs, tether: TetherNet, tmp_path: Path
) -> None:
    """sim.sh on the 'topside' reaches no other host, whatever the shell holds.

    With SUBNET discovery and the other host as a static peer exported in its shell, the same
    domain id: a listener on the 'ROV' hears the talker of the same shell settings (the link
    works), and not one of sim.sh's joint_states.
    """
    ip = shutil.which('ip')
    assert ip
    shell = {**SUBNET_ENV, 'ROS_STATIC_PEERS': tether.peer_addr(TOPSIDE)}
    listener = procs.start(
        [
            ip,
            *tether.prefix(ROV)[1:],
            *PROBE,
            'listen',
            '--topic',
            '/raptor/joint_states',
            '--duration',
            '240',
        ],
        name='listener',
        env=shell,
    )
    talker = procs.start(
        [
            ip,
            *tether.prefix(TOPSIDE)[1:],
            *PROBE,
            'talk',
            '--topic',
            '/raptor/joint_states',
            '--rate',
            '50',
            '--duration',
            '60',
        ],
        name='talker',
        env=shell,
    )
    _wait_rx(procs, listener, 25, timeout=30.0)
    procs.stop(talker)
    time.sleep(1.0)
    heard = len(_rx_lines(procs.log(listener)))
    sim = Path(__file__).resolve().parents[1] / 'raptor_bringup_scripts' / 'sim.sh'
    run = procs.start(
        [
            ip,
            *tether.prefix(TOPSIDE)[1:],
            'bash',
            str(sim),
            '--duration',
            '5',
            '--no-report',
            '--out',
            str(tmp_path / 'sim'),
        ],
        name='sim',
        env=shell,
    )
    try:
        run.wait(timeout=240)
    except subprocess.TimeoutExpired:
        pytest.fail('sim.sh did not end within 240 s')
    log = procs.log(run)
    # A loaded machine may fail the run on its loop rates only; what is judged here is the
    # isolation.
    assert run.returncode == 0 or loop_rate_failures(log), log[-3000:]
    assert 'ignoring ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET' in log
    assert (tmp_path / 'sim' / 'run.mcap').stat().st_size > 10_000, (
        'sim.sh recorded nothing: it did not run'
    )
    assert len(_rx_lines(procs.log(listener))) == heard, (
        "sim.sh's joint_states reached the other host"
    )
