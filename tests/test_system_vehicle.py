"""System test of `sim.sh --vehicle-motion`: the vehicle's frames, the arm's load, stabilisation.

One short run (the arm at the ready pose, 0.1 m sideways in 1 s, then an 11 s hold while
vehicle_motion heaves the vehicle 0.1 m at 0.2 Hz): the run passes its checks; /tf_static holds
the mount (base_link -> raptor_base) and the ROS-Industrial frames, /tf world -> base_link;
base_wrench is recorded at the loop rate, about the arm's weight; dls_ik reports that it
stabilises; the tool's world motion over the hold is a fraction of what it would be fixed on the
vehicle (the report's `tool_world_motion`; the aim is 5x, the bound here 3x on a loaded machine);
the vehicle starts to move only once sim_plant applies the controller's commands.
"""

import json
from pathlib import Path

from graph_script_run import last_status_values, run_graph_script

from raptor_description.bag_reader import BagSource
from raptor_description.config import load_config

ROOT = Path(__file__).resolve().parents[1]
SIM = ROOT / 'raptor_bringup_scripts' / 'sim.sh'
PROFILE = """description: 0.1 m left, then hold 11 s.
duration: 13.0
segments:
  - {start: 0.5, end: 1.5, linear: [0.0, 0.1, 0.0]}
"""
NODES = ('mcap_record', 'state_publisher', 'dls_ik', 'base_wrench', 'vehicle_motion', 'sim_plant')


def test_sim_sh_vehicle_motion_stabilises_the_tool_and_records_the_load(procs, tmp_path):
    profile = tmp_path / 'hold.yaml'
    profile.write_text(PROFILE)
    out = tmp_path / 'sim'
    log = run_graph_script(
        procs,
        SIM,
        1,  # s after the profile started, and at least until it ended
        out,
        NODES,
        timeout=120.0,
        extra=('--vehicle-motion', '--profile', str(profile), '--no-live-view', '--no-report'),
    )
    source = BagSource(out / 'run.mcap')
    static = {
        (t.header.frame_id, t.child_frame_id)
        for _, m in source.decoded('/tf_static')
        for t in m.transforms
    }
    assert {('base_link', 'raptor_base'), ('raptor_base', 'base'), ('raptor_tool', 'tool0')} <= (
        static
    ), static
    moving = {
        (t.header.frame_id, t.child_frame_id)
        for _, m in source.decoded('/tf')
        for t in m.transforms
    }
    assert ('world', 'base_link') in moving, moving
    counts = {n: i.message_count for n, i in source.topics.items()}
    assert counts['/raptor/base_wrench'] > 0.9 * counts['/raptor/joint_states'], counts
    metrics = json.loads((out / 'report' / 'metrics.json').read_text())
    weight = sum(link.mass for link in load_config().links) * 9.81
    assert abs(metrics['base_wrench']['mean'][2] + weight) < 0.1 * weight, metrics['base_wrench']
    dls = last_status_values(out / 'run.mcap', '/dls_ik')
    assert dls['stabilising'] == 'yes' and int(dls['stabilise_cycles']) > 500, dls
    motion = metrics['tool_world_motion']
    print('tool in the world:', motion)
    assert motion['hold_s'] > 6.0 and motion['rms_fixed_on_vehicle_m'] > 0.05, motion
    assert motion['reduction'] > 3.0, motion
    assert 'tool in the world (world' in log, log
    # The vehicle moves once the arm is commanded (chain_wait_commanded), not while the
    # controller and the plant may still be finding each other.
    logs = out / 'logs'
    assert _first_stamp(logs / 'vehicle_motion.log', 'world -> base_link') > _first_stamp(
        logs / 'sim_plant.log', 'first effort_cmd accepted'
    )


def _first_stamp(log: Path, text: str) -> float:
    """Return the rclpy stamp [s] of the first line of a node's log that holds text."""
    line = next(line for line in log.read_text().splitlines() if text in line)
    return float(line.split('] [')[1].split(']')[0])
