"""Run checks of issue 29: a joint beyond its velocity limit, a one-writer fault, fail the run."""

import numpy as np
import pytest
from test_report import write_run

from raptor_bringup_scripts.reports.metrics import joint_speed
from raptor_bringup_scripts.reports.report import main
from raptor_bringup_scripts.reports.safety_checks import peak_speeds, velocity_failures

NAMES = [f'raptor_joint{i}' for i in range(1, 7)]
LIMIT = [1.0, 1.0, 1.2, 1.5, 1.5, 2.0]


def _ramp(speed: float, jitter: float, seed: int = 0):
    """Position-only joint states at 100 Hz: joint 1 at `speed` rad/s, receipt stamps jittered."""
    rng = np.random.default_rng(seed)
    t_true = np.arange(300) * 0.01
    q = np.zeros((300, 6))
    q[:, 0] = speed * t_true
    t = t_true + rng.uniform(-jitter, jitter, 300)  # a driver stamps on receipt
    return np.sort(t), q, np.full((300, 6), np.nan)


def test_position_only_speeds_are_judged_over_a_window_not_between_jittered_stamps():
    t, q, qd = _ramp(1.0, 0.003)
    naive = np.max(np.abs(np.diff(q[:, 0]) / np.diff(t)))
    assert naive > 1.5  # two stamps 4 ms apart for 10 ms of motion
    peak = peak_speeds(t, q, qd)
    assert 0.95 < peak[0] < 1.05 and velocity_failures(peak, LIMIT, NAMES) == []
    # 7x the limit (attack 1: two sim.sh in one domain) and 6 % over both fail; 4 % over passes.
    for speed, fails in ((7.1, True), (1.065, True), (1.04, False)):
        t, q, qd = _ramp(speed, 0.0)
        failures = velocity_failures(peak_speeds(t, q, qd), LIMIT, NAMES)
        assert bool(failures) == fails, (speed, failures)
    assert (
        'raptor_joint1 reached 7.100 rad/s, 7.10 times its velocity limit'
        in (velocity_failures(peak_speeds(*_ramp(7.1, 0.0)), LIMIT, NAMES)[0])
    )


def test_the_summary_s_joint_speed_is_the_speed_the_check_judges():
    """One speed for the summary line and the run check.

    hil.sh --mode position printed 'at 1.11 of its limit, 9 samples over' and passed: the
    summary differentiated jittered receipt stamps, the check took windowed slopes.
    """
    t, q, qd = _ramp(1.0, 0.003)
    speed = joint_speed(t, q, qd, np.array(LIMIT), tuple(NAMES))
    assert speed['worst_fraction'] == pytest.approx(peak_speeds(t, q, qd)[0] / LIMIT[0])
    assert 0.95 < speed['worst_fraction'] < 1.05


def test_measured_velocities_are_used_as_they_are():
    t = np.arange(100) * 0.01
    q, qd = np.zeros((100, 6)), np.zeros((100, 6))
    qd[50, 2] = 1.3  # one sample 8 % over joint 3's 1.2 rad/s
    assert velocity_failures(peak_speeds(t, q, qd), LIMIT, NAMES)[0].startswith('raptor_joint3')


def test_raptor_report_check_fails_a_run_with_a_writer_fault(tmp_path, capsys):
    """Attack 2's run exited 0; now raptor_report --check (and so sim.sh/hil.sh) fails it."""
    path = tmp_path / 'run.mcap'
    fault = '2 writers on /raptor/effort_cmd (at most 1 allowed): /raptor/mcap_replay, /x'
    write_run(path, plant_status={'writer_fault_effort_cmd': fault, 'actuator': 'ideal'})
    assert main([str(path), '--out', str(tmp_path / 'r'), '--no-plots', '--check']) == 3
    assert f'FAILED: one-writer fault reported by /raptor/sim_plant: {fault}' in (
        capsys.readouterr().out
    )
    clean = tmp_path / 'clean.mcap'
    write_run(clean)
    assert main([str(clean), '--out', str(tmp_path / 'c'), '--no-plots', '--check']) == 0
