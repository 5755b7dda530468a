"""System test of `raptor_bringup_scripts/hil.sh`: the teleoperation graph on the RS-485 driver.

rs485_driver and arm_emulator talk over the link simulator at a bit-error rate of 1e-4 for a
short run of the thesis joystick profile: all nodes come up (hil.sh exits 0 only if none
died), the driver stays armed with the link up for the whole run (no link loss, so no
disarm), it polls at about its cycle rate, the arm moves with the joystick and tracks the
setpoints within a live bound.
"""
import json
from pathlib import Path

import numpy as np

from raptor_bringup_scripts.player import BagSource
from raptor_bringup_scripts.report import ee_positions, load_run
from raptor_description.config import load_config

from graph_script_run import last_status_values, run_graph_script

ROOT = Path(__file__).resolve().parents[1]
HIL = ROOT / 'raptor_bringup_scripts' / 'hil.sh'
DURATION = 8  # s after the joystick starts
CYCLE_HZ = 100  # hil.sh's default driver cycle
#: rad, per joint: positions-only joint states at 100 Hz (velocity observer) over a line with bit
#: errors; measured 0.005-0.010 rad; a disarmed arm that stays put while dls_ik moves its
#: setpoint gave 0.055 rad, an unstable loop gives tenths of a rad or more.
HIL_RMS_BOUND = 0.03
#: m of tool travel: from the thesis' singular start the arm leaves at a time that varies
#: (0.17-0.70 m measured in 8 s); a disarmed arm moved 0.006 m.
MIN_TRAVEL_M = 0.05
NODES = ('link_simulator', 'arm_emulator', 'rs485_driver', 'smc_controller', 'dls_ik', 'joy_to_twist',
         'joy_script', 'mcap_record')


def test_hil_sh_runs_the_graph_over_the_rs485_link(procs, tmp_path):
    out = tmp_path / 'hil'
    run_graph_script(procs, HIL, DURATION, out, NODES)

    driver = last_status_values(out / 'run.mcap', '/rs485_driver')
    print('rs485_driver at the end:', driver)
    assert driver['link_losses'] == '0' and driver['armed'] == 'True' and driver['link'] == 'connected', driver
    assert int(driver['responses']) > 0.5 * CYCLE_HZ * DURATION, driver
    counts = {name: info.message_count for name, info in BagSource(out / 'run.mcap').topics.items()}
    assert counts['/raptor/joint_states'] > 0.5 * CYCLE_HZ * DURATION, counts
    assert counts['/raptor/effort_cmd'] > 0.5 * counts['/raptor/joint_states'], counts

    cfg = load_config()
    ee = ee_positions(cfg, load_run(out / 'run.mcap', cfg).measured_q.values)
    travel = float(np.sum(np.linalg.norm(np.diff(ee, axis=0), axis=1)))
    metrics = json.loads((out / 'report' / 'metrics.json').read_text())
    rms = {n: v['rms_error_rad'] for n, v in metrics['joints'].items()}
    print(f'tool travel {travel:.3f} m; tracking RMS per joint [rad]: {rms}')
    assert travel > MIN_TRAVEL_M
    assert max(rms.values()) < HIL_RMS_BOUND, rms
