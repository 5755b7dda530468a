"""System test of the two-host split: topside.sh and rov.sh across a tether (issue 9).

Two hosts as network namespaces joined by a veth (raptor_bringup_scripts.tether.tether_net):
rov.sh in the ROV namespace, topside.sh in the topside one, same ROS_DOMAIN_ID,
discovery on the subnet and Fast DDS over UDPv4, each given the other's address
(--peer). Tether conditions of the issue (200 ms delay, 10 ms jitter, 1 % loss)
with `tc netem` when the kernel has it, otherwise through topside.sh's tether_relay;
where namespaces cannot be made (or with RAPTOR_TETHER_LOOPBACK=1), both scripts run
on loopback with the relay and the link drop is the relay killed. The test output
says which. Never skipped.

Checked from the two MCAPs (tether_scenario.analyse):
- the ROV receives the pilot's setpoints one tether delay late (and ~99 % of them),
- the arm stays stable (bounded tracking error of the received setpoints on the ROV,
  no joint faster than the commands call for),
- the tool moves in the commanded direction by about the commanded distance, one
  delay (plus the controller's lag) behind the command,
- it stops within the configured time after the deadman release (delay + jitter +
  the ramp-down at dls_ik's acceleration_limit) and after a link drop (delay + jitter
  + smc_controller's setpoint_timeout), both from config/tether.yaml, and then holds.
"""

from __future__ import annotations

import os
from typing import Iterator

import pytest
from tether_scenario import (
    analyse,
    load_recording,
    run_scenario,
    SETTLE_S,
    stop_bound,
    tether_tuning,
)

from raptor_bringup_scripts.tether.tether_net import (
    netns_unavailable_reason,
    remove_stale,
    TetherNet,
)
from raptor_bringup_scripts.tether.tether_relay import TetherConditions
from raptor_description.config import load_config

CONDITIONS = TetherConditions(delay=0.2, jitter=0.01, loss=0.01)
#: Time the controller takes to brake the arm to rest once its command stops, plus the
#: scheduling of a loaded 2-core machine [s]. Measured here: 0.05-0.15 s.
BRAKING_MARGIN = 0.5
#: Live bounds on the ROV. Measured here (200 ms): RMS ~3 mrad, max ~20 mrad; an unstable
#: loop (the 500 Hz sim starved of CPU) showed errors of 1-3 rad and joints at 20-60 rad/s.
TRACKING_RMS_BOUND = 0.03  # rad, worst joint
TRACKING_MAX_BOUND = 0.15  # rad
#: Tool travel while held, from SETTLE_S after coming to rest to the end [m] (creep). After a
#: link drop the hold is the pose measured when the setpoint went stale; the arm brakes a little
#: past it and settles back within SETTLE_S.
HOLD_DRIFT_BOUND = 0.01
#: RAPTOR_TETHER_LOOPBACK=1 runs the loopback variant even where namespaces work.
_NETNS_REASON = (
    'RAPTOR_TETHER_LOOPBACK=1'
    if os.environ.get('RAPTOR_TETHER_LOOPBACK') == '1'
    else netns_unavailable_reason()
)


@pytest.fixture
def tether() -> Iterator[TetherNet | None]:
    """Topside/ROV namespaces for this test, or None (loopback) where they cannot be made."""
    if _NETNS_REASON:
        print(
            f'network namespaces unavailable ({_NETNS_REASON}): both scripts on loopback, '
            'tether conditions through tether_relay'
        )
        yield None
        return
    remove_stale()
    net = TetherNet(f'{os.getpid()}_{os.environ["ROS_DOMAIN_ID"]}')
    with net:
        print(f'two hosts: namespaces {net.ns} joined by a veth')
        yield net
    assert not net.exists(), 'namespaces left behind'


def _show(metrics: dict) -> None:
    for key, value in metrics.items():
        print(f'  {key}: {value:.4g}' if isinstance(value, float) else f'  {key}: {value}')


def _common_checks(m: dict) -> None:
    c = CONDITIONS
    lag = m['setpoint_lag_s']
    assert lag['p05'] >= c.delay - c.jitter - 0.005, (
        f'setpoints crossed faster than the tether delay: {lag}'
    )
    assert lag['median'] <= c.delay + 0.1, f'setpoints late beyond the tether delay: {lag}'
    assert m['carried_fraction'] >= 0.95, (
        f'1 % loss, yet only {m["carried_fraction"]:.1%} of setpoints arrived'
    )
    assert (
        m['tracking_rms_rad'] < TRACKING_RMS_BOUND and m['tracking_max_rad'] < TRACKING_MAX_BOUND
    ), m
    assert m['max_joint_speed_rad_s'] < max(1.0, 2.0 * m['max_commanded_joint_speed_rad_s']), (
        'a joint moved much faster than any command: the loop is not stable'
    )
    assert m['travel_direction_cos'] > 0.95, 'the tool did not move in the commanded direction'
    assert c.delay - c.jitter <= m['ee_lag_s'] <= c.delay + 0.2, (
        f'the tool trails the command by {m["ee_lag_s"]} s, not about one delay'
    )


def test_tether_200ms_follows_and_stops_after_the_deadman_release(tether, procs, tmp_path) -> None:
    cfg = load_config()
    run = run_scenario(tmp_path / 'run', procs, CONDITIONS, tether, hold_after=1.0)
    print(f'tether made with: {run.how}; {run.wall_s:.0f} s')
    m = analyse(load_recording(run.topside_mcap, run.rov_mcap, cfg), cfg)
    _show(m)
    _common_checks(m)
    assert m['commanded_travel_m'] > 0.5, 'the tether profile moves the tool ~0.7 m'
    # The ROV carries out the setpoints that crossed the tether...
    ratio = m['measured_travel_m'] / m['setpoint_travel_m']
    assert 0.9 <= ratio <= 1.1, (
        f'tool moved {m["measured_travel_m"]:.3f} m of {m["setpoint_travel_m"]:.3f} m'
    )
    # ... and those follow the pilot's twists: less on a loaded machine, where dls_ik (topside,
    # low priority here) drops the part of a stall beyond 0.1 s.
    ratio = m['measured_travel_m'] / m['commanded_travel_m']
    assert 0.7 <= ratio <= 1.1, (
        f'tool moved {m["measured_travel_m"]:.3f} m of {m["commanded_travel_m"]:.3f} m'
    )

    assert m['release_s'] is not None, 'no zero twist after the move: the deadman was not released'
    bound = stop_bound(CONDITIONS, m['max_commanded_joint_speed_rad_s'], BRAKING_MARGIN)['release']
    assert m['stop_time_s'] is not None, 'the arm never came to rest after the release'
    print(
        f'stopped {m["stop_time_s"]:.3f} s after the release (configured bound {bound:.3f} s), '
        f'tool travel {m["stop_distance_m"] * 1e3:.1f} mm'
    )
    assert m['stop_time_s'] <= bound
    assert m['stop_distance_m'] <= m['commanded_ee_speed_m_s'] * bound
    assert (
        m['drift_after_stop_m'] < HOLD_DRIFT_BOUND and m['rov_hold_after_stop_s'] > SETTLE_S + 0.5
    )


def test_tether_link_drop_holds_within_setpoint_timeout(tether, procs, tmp_path) -> None:
    cfg = load_config()
    run = run_scenario(tmp_path / 'run', procs, CONDITIONS, tether, drop_after=1.5, hold_after=1.0)
    print(f'tether made with: {run.how}; link drop: {run.drop}; {run.wall_s:.0f} s')
    m = analyse(load_recording(run.topside_mcap, run.rov_mcap, cfg), cfg, drop_wall=run.drop_wall)
    _show(m)
    _common_checks(m)
    assert m['release_s'] is None or m['release_s'] > m['drop_s'], (
        'the deadman was released before the drop'
    )
    assert m['last_setpoint_sent_s'] <= m['drop_s'] + 0.01, (
        'setpoints sent after the drop reached the ROV'
    )
    bound = stop_bound(CONDITIONS, m['max_commanded_joint_speed_rad_s'], BRAKING_MARGIN)[
        'link_drop'
    ]
    print(
        f'held {m["stop_time_s"]} s after the drop (configured bound {bound:.3f} s: delay + '
        f'jitter + setpoint_timeout {tether_tuning()["setpoint_timeout"]} s + braking), tool '
        f'travel {m["stop_distance_m"] * 1e3:.1f} mm'
    )
    assert m['stop_time_s'] is not None and m['stop_time_s'] <= bound
    assert m['stop_distance_m'] <= m['commanded_ee_speed_m_s'] * bound
    assert (
        m['drift_after_stop_m'] < HOLD_DRIFT_BOUND and m['rov_hold_after_stop_s'] > SETTLE_S + 0.5
    )
