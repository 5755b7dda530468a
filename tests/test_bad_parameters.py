"""A bad parameter is one line and exit 2; a misspelt one is warned about by name.

Through a real node executable (sim_plant): a value out of range, a choice that does not exist,
an integer for a number, a params file that does not parse. Every node's main goes through
`run_node` / `run_nodes`, which carries these rules (checked on the source). A given name the node
does not have (`-p`, a params file) is warned about at start with the closest declared name.
"""

import ast
from pathlib import Path
import signal
import subprocess
import sys

import pytest

from raptor_description.ros.params import ParameterError, ParamSpec

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent


def _run_sim_plant(procs, *ros_args: str) -> tuple[int, str]:
    proc = procs.start(['sim_plant', '--ros-args', *ros_args])
    return proc.wait(timeout=60), procs.log(proc)


@pytest.mark.parametrize(
    'ros_args, line',
    [
        (
            ['-p', 'publish_rate:=-5.0'],
            'sim_plant: parameter publish_rate: -5.0 refused; allowed: a number in [1.0, 2000.0]',
        ),
        (
            ['-p', 'actuator:=magic'],
            "sim_plant: parameter actuator: 'magic' refused; "
            'allowed: one of ideal, linear_valve, hydraulic',
        ),
        (
            ['-p', 'publish_rate:=50'],
            'sim_plant: parameter publish_rate: 50 refused (integer given: write 50.0); '
            'allowed: a number in [1.0, 2000.0]',
        ),
    ],
    ids=['out-of-range', 'unknown-choice', 'integer-for-a-number'],
)
def test_a_bad_value_is_one_line_and_exit_2(procs, ros_args, line):
    rc, log = _run_sim_plant(procs, *ros_args)
    assert rc == 2, log
    assert log.strip() == line


def test_a_params_file_that_does_not_parse_is_one_line_and_exit_2(procs, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    publish_rate: [1\n')
    rc, log = _run_sim_plant(procs, '--params-file', str(bad))
    assert rc == 2, log
    assert len(log.strip().splitlines()) == 1, log
    assert log.startswith(
        f"sim_plant: bad parameters: Couldn't parse params file: '--params-file {bad}'"
    )


def test_unknown_parameter_names_are_warned_about_by_name(procs, tmp_path):
    typo = tmp_path / 'typo.yaml'
    typo.write_text(
        '/**:\n  ros__parameters:\n    watchdog_timout: 0.2\n    publish_rate: 100.0\n'
    )
    proc = procs.start(
        ['sim_plant', '--ros-args', '-p', 'publsh_rate:=50.0', '--params-file', str(typo)]
    )
    end = 30.0
    while 'unknown parameters' not in procs.log(proc) and proc.poll() is None and end > 0:
        subprocess.run(['sleep', '0.2'], check=True)
        end -= 0.2
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=15) == 0, procs.log(proc)
    warning = [line for line in procs.log(proc).splitlines() if 'unknown parameters' in line]
    assert warning and warning[0].endswith(
        'unknown parameters ignored: publsh_rate (did you mean publish_rate?), '
        'watchdog_timout (did you mean watchdog_timeout?)'
    ), procs.log(proc)


def test_every_node_main_goes_through_run_node():
    """Every console script of a `*_node.py` module runs its node through the shared main."""
    mains = []
    for setup in sorted(ROOT.glob('raptor_*/setup.py')):
        for node in ast.walk(ast.parse(setup.read_text())):
            if isinstance(node, ast.Constant) and str(node.value).count(':main') == 1:
                module = str(node.value).split('=')[1].split(':')[0].strip()
                if module.endswith('_node'):
                    mains.append(setup.parent / (module.replace('.', '/') + '.py'))
    assert len(mains) >= 15, mains
    runners = {'run_node', 'run_nodes', 'run_serial_io_node'}
    for path in mains:
        tree = ast.parse(path.read_text())
        main = next(f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == 'main')
        called = {
            c.func.id
            for c in ast.walk(main)
            if isinstance(c, ast.Call) and isinstance(c.func, ast.Name)
        }
        assert called & runners, f'{path}: main() does not call run_node / run_nodes'


def test_allowed_values_are_said_in_words():
    assert ParamSpec('rate', 100.0, 'Hz.', min=1.0, max=500.0).allowed() == (
        'a number in [1.0, 500.0]'
    )
    assert ParamSpec('mode', 'a', '.', choices=('a', 'b')).allowed() == 'one of a, b'
    assert ParamSpec('gains', [1.0] * 6, '.', min=0.0).allowed() == 'a list of 6 numbers >= 0.0'
    assert ParamSpec('on', True, '.').allowed() == 'true or false'
    spec = ParamSpec('k', 2, '.', min=1, check=lambda v: 'k: must be even' if v % 2 else None)
    assert str(ParameterError(spec, 3, 'k: must be even')) == (
        'parameter k: 3 refused (must be even); allowed: an integer >= 1'
    )


def test_the_plant_refuses_what_sim_plant_and_arm_emulator_refuse():
    """PlantConfig owns the simulated arm's settings: both nodes' parameters are its fields."""
    from raptor_description.config import load_config
    from raptor_description.settings import settings_of
    from raptor_driver.arm_emulator_node import SPECS as EMULATOR
    from raptor_dynamics.actuated_plant import build_plant, PlantConfig
    from raptor_dynamics.sim_plant_params import SPECS as SIM_PLANT

    for node, specs, actuator in (
        (SIM_PLANT, 'sim_plant', 'ideal'),
        (EMULATOR, 'arm', 'hydraulic'),
    ):
        by_name = {s.name: s for s in node}
        for name, setting in settings_of(PlantConfig).items():
            if name not in by_name:
                continue  # arm_emulator: no actuator gain, always end stops
            spec = by_name[name]
            default = actuator if name == 'actuator' else getattr(PlantConfig(), name)
            assert (spec.default, spec.min, spec.max, spec.choices, spec.read_only) == (
                default,
                setting.min,
                setting.max,
                setting.choices,
                True,
            ), (node, name)
        assert by_name['initial_configuration'].validate([0.0, 0.0, 0.0, 0.0, 9.0, 0.0]), node
    for bad in ({'integration_dt': 0.02}, {'actuator_gain': 3.0}, {'actuator': 'magic'}):
        ((name, value),) = bad.items()
        assert {s.name: s for s in SIM_PLANT}[name].validate(value)
        with pytest.raises(ValueError, match=name):
            build_plant(PlantConfig(**bad), load_config())
