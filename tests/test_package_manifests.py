"""Each package.xml declares what its code imports, by rosdep key, and nothing it does not use.

The imports of `<pkg>/<pkg>/*.py` must be the package's exec dependencies (`exec_depend` or
`depend`), and those of `<pkg>/test/*.py` beyond them its `test_depend`s. Standard-library modules
and the package itself are left out. Libraries that Debian packages carry go by their Debian rosdep
key (python3-numpy); those only on the package registry by the `-pip` rosdep convention
(python3-mcap-pip); Pinocchio and coal (hpp-fcl) by the ROS packages they are on a Jazzy install.
"""

import ast
from pathlib import Path
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = (
    'raptor_description',
    'raptor_dynamics',
    'raptor_ik',
    'raptor_control',
    'raptor_driver',
    'raptor_teleop',
    'raptor_bringup_scripts',
)
#: Top-level module -> rosdep key, for modules that are not ROS packages of the same name.
ROSDEP_KEYS = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'serial': 'python3-serial',
    'matplotlib': 'python3-matplotlib',
    'pytest': 'python3-pytest',
    'hypothesis': 'python3-hypothesis',
    'packaging': 'python3-packaging',
    'pinocchio': 'pinocchio',
    'coal': 'coal',
    'mcap': 'python3-mcap-pip',
    'mcap_ros2': 'python3-mcap-ros2-support-pip',
    'rosbags': 'python3-rosbags-pip',
    'foxglove': 'python3-foxglove-sdk-pip',
    'websockets': 'python3-websockets',
}
#: Test-only helper modules of this repo (conftest.py, a test folder's own modules), not packages.
LOCAL_TEST_MODULES = (
    {'conftest'}
    | {f.stem for f in ROOT.glob('*/test/*.py')}
    | {f.stem for f in ROOT.glob('tests/*.py')}
)


def _imports(files: list[Path]) -> set[str]:
    names = set()
    for f in files:
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                names.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split('.')[0])
    return names


def _keys(modules: set[str], package: str) -> set[str]:
    own = {package, '__future__'} | set(sys.stdlib_module_names) | LOCAL_TEST_MODULES
    return {ROSDEP_KEYS.get(m, m) for m in modules - own}


def _declared(package: str) -> tuple[set[str], set[str]]:
    root = ET.parse(ROOT / package / 'package.xml').getroot()
    exec_deps = {e.text.strip() for tag in ('depend', 'exec_depend') for e in root.findall(tag)}
    test_deps = {e.text.strip() for e in root.findall('test_depend')}
    return exec_deps, test_deps


@pytest.mark.parametrize('package', PACKAGES)
def test_manifest_declares_exactly_what_the_code_imports(package):
    runtime = _keys(_imports(sorted((ROOT / package / package).rglob('*.py'))), package)
    tests = _keys(_imports(sorted((ROOT / package / 'test').rglob('*.py'))), package) - runtime
    exec_deps, test_deps = _declared(package)
    assert runtime <= exec_deps, (
        f'{package}: imported but not declared: {sorted(runtime - exec_deps)}'
    )
    assert exec_deps <= runtime, (
        f'{package}: declared but not imported: {sorted(exec_deps - runtime)}'
    )
    assert tests <= test_deps | exec_deps, (
        f'{package} tests: undeclared: {sorted(tests - test_deps)}'
    )
    assert test_deps <= tests, (
        f'{package}: test_depend not imported by its tests: {sorted(test_deps - tests)}'
    )


def test_every_import_has_a_known_rosdep_key():
    modules = set()
    for package in PACKAGES:
        modules |= _imports(sorted((ROOT / package).rglob('*.py')))
    ros = {p.name for p in ROOT.iterdir() if (p / 'package.xml').is_file()}
    known = (
        set(ROSDEP_KEYS)
        | ros
        | set(sys.stdlib_module_names)
        | LOCAL_TEST_MODULES
        | {'__future__', 'setuptools', 'ament_index_python'}
    )
    ros_interfaces = {
        m for m in modules if m.endswith(('_msgs', '_srvs', '_interfaces')) or m in ('rclpy',)
    }
    assert not modules - known - ros_interfaces, sorted(modules - known - ros_interfaces)
