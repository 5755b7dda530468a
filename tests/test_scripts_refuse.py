"""The graph scripts refuse bad arguments and inputs with one clear line and a non-zero exit."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / 'raptor_bringup_scripts'


def _run(procs, args: list[str], timeout: float = 60.0) -> tuple[int, str]:
    proc = procs.start(args, name=Path(args[0]).name)
    rc = proc.wait(timeout=timeout)
    return rc, procs.log(proc)


def test_replay_of_a_file_that_is_not_mcap_fails_and_says_so(procs, tmp_path):
    notes = tmp_path / 'notes.mcap'
    notes.write_text('not a recording\n')
    rc, log = _run(procs, [str(SCRIPTS / 'replay.sh'), str(notes), '--out', str(tmp_path / 'out')])
    assert rc != 0, log
    assert 'not an MCAP file' in log, log
    assert 'Traceback' not in log, log


@pytest.mark.parametrize(
    'script,args,reason',
    [
        ('record.sh', ['--duration', 'abc'], "--duration: 'abc' is not a number of seconds"),
        ('hil.sh', ['--ber', 'abc'], "--ber: 'abc' is not a probability"),
        ('hil.sh', ['--mode', 'torque'], "--mode: 'torque' is not effort or position"),
        (
            'hil.sh',
            ['--mode', 'position', '--profile', 'excitation'],
            '--mode position: --profile excitation',
        ),
        ('sim.sh', ['--profile', 'nosuch'], 'nosuch'),
        (
            'sim.sh',
            ['--profile', 'actuator_identification', '--actuator', 'ideal'],
            '--profile actuator_identification: needs --actuator hydraulic',
        ),
        (
            'hil.sh',
            ['--mode', 'position', '--profile', 'actuator_identification'],
            '--mode position: --profile actuator_identification',
        ),
        (
            'sim.sh',
            ['--profile', 'actuator_identification', '--duration', '0'],
            '--duration 0: --profile actuator_identification ends by itself',
        ),
        (
            'hil.sh',
            ['--profile', 'actuator_identification', '--duration', '0.0'],
            '--duration 0.0: --profile actuator_identification ends by itself',
        ),
        ('sim.sh', ['--actuator', 'torque'], "--actuator: 'torque' is not hydraulic"),
        ('sim.sh', ['--payload', '300'], "--payload: '300' is not a mass in 0..227 kg"),
        ('hil.sh', ['--payload', '-5'], "--payload: '-5' is not a mass"),
        (
            'hil.sh',
            ['--mode', 'position', '--actuator', 'ideal'],
            'the ideal torque source has no position servo',
        ),
        ('topside.sh', ['--actuator', 'ideal'], "topside has no arm (it is rov.sh's sim_plant"),
        ('sim.sh', ['--rate', '10'], "--rate: '10' is not a loop rate in 100..250 Hz"),
        ('hil.sh', ['--rate', 'fast'], "--rate: 'fast' is not a loop rate in 100..250 Hz"),
        ('hil.sh', ['--cycle-rate', '50'], "--cycle-rate: '50' is not a loop rate in 100..250 Hz"),
        ('rov.sh', ['--cycle-rate', '1000'], "--cycle-rate: '1000' is not a loop rate in 100.."),
    ],
)
def test_bad_arguments_are_refused_before_any_node_starts(procs, tmp_path, script, args, reason):
    rc, log = _run(procs, [str(SCRIPTS / script), *args, '--out', str(tmp_path / 'out')])
    assert rc != 0, log
    assert reason in log, log
    assert 'started ' not in log, log


def test_a_params_file_that_sets_one_loop_nodes_rate_is_refused(procs, tmp_path):
    # --rate 150 gives every loop node 150 Hz; the user's file sets dls_ik back to 100 Hz.
    user = tmp_path / 'user.yaml'
    user.write_text('/**/dls_ik:\n  ros__parameters:\n    rate: 100.0\n')
    args = ['--rate', '150', '--params-file', str(user), '--out', str(tmp_path / 'out')]
    rc, log = _run(procs, [str(SCRIPTS / 'sim.sh'), *args])
    assert rc != 0, log
    assert 'the loop nodes disagree on the loop rate' in log, log
    assert 'dls_ik rate 100 (100 Hz)' in log and 'smc_controller control_period' in log, log
    assert 'started ' not in log, log
    written = (tmp_path / 'out' / 'params.yaml').read_text()
    assert 'control_period: 0.006666667' in written, written


def test_a_program_the_actuator_player_refuses_ends_the_run_with_its_reason(procs, tmp_path):
    """A keep-out ball at the tool of the arm's start: the move to pose 0 is refused at once.

    The plan itself (pose 0, the wrist's window) clears the ball, so the node starts and refuses
    at its start; the script says why within seconds, without waiting for a "started" line.
    """
    from raptor_description.config import load_config
    from raptor_dynamics.model import RaptorModel

    cfg = load_config()
    tool = RaptorModel.from_config(cfg).fk(cfg.initial_configuration)[:3, 3]
    ball = tmp_path / 'ball.yaml'
    ball.write_text(
        'keep_out:\n  - {name: ball, type: sphere, frame: raptor_base, radius: 0.1,\n'
        f'     pose: {{xyz: [{tool[0]}, {tool[1]}, {tool[2]}], rpy: [0.0, 0.0, 0.0]}}}}\n'
    )
    user = tmp_path / 'player.yaml'
    user.write_text(
        '/**/actuator_player:\n  ros__parameters:\n'
        f'    keep_out_file: {ball}\n    poses: [0.0, 0.5, -0.9, 0.5, 0.0, 0.0]\n    joints: [5]\n'
    )
    args = ['--profile', 'actuator_identification', '--duration', '30.5', '--no-report']
    args += ['--no-live-view', '--params-file', str(user), '--out', str(tmp_path / 'out')]
    rc, log = _run(procs, [str(SCRIPTS / 'sim.sh'), *args], timeout=100.0)
    assert rc != 0, log
    reason = (
        'profile actuator_identification aborted: the move from the arm to pose 0 passes within '
        '0.05 m of a keep-out volume'
    )
    assert reason in log, log
    assert 'did not start publishing' not in log, log


def test_setup_help_prints_usage_without_setting_up(procs):
    rc, log = _run(procs, [str(SCRIPTS / 'setup.sh'), '--help'])
    assert rc == 0 and 'Usage: raptor_bringup_scripts/setup.sh [--force]' in log, log
    assert '[1/6]' not in log and 'up to date' not in log, log
