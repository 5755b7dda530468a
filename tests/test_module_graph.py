"""The modules' import graph: the lab apart from the runtime, the driver apart from the simulator.

- No runtime module imports an experiment (`<pkg>/<pkg>/experiments/`, the thesis studies).
- The real arm's driver (`driver_core`, `rs485_driver_node`) loads nothing of raptor_dynamics.
- The modules' imports of this repo form no cycle, counting the imports inside functions (a
  cycle hidden behind a function-local import is still a cycle).
- Pure cores and thin nodes: only a node module (`*_node.py`) or a module of a package's `ros/`
  subpackage (`<pkg>/<pkg>/ros/`) imports rclpy (docs/design.md). The examples, benchmarks and
  tests, ROS clients by nature, are outside the packages' modules and free to. Nor does any
  other module load rclpy through the repo's modules it imports (one named exception).
"""

import ast
from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.parent.name for p in ROOT.glob('raptor_*/package.xml'))


def _modules() -> dict[str, Path]:
    """Return module name -> file, for every module of the repo's packages."""
    modules = {}
    for package in PACKAGES:
        for f in sorted((ROOT / package / package).rglob('*.py')):
            parts = f.relative_to(ROOT / package).with_suffix('').parts
            modules['.'.join(parts[:-1] if parts[-1] == '__init__' else parts)] = f
    return modules


def _imports(path: Path, known: set[str]) -> set[str]:
    """Return the repo's modules that `path` imports anywhere in it (a package: its __init__)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module] + [f'{node.module}.{a.name}' for a in node.names]
        else:
            continue
        found.update(n for n in names if n in known)
    return found


def _imports_rclpy(path: Path) -> bool:
    """Whether `path` imports rclpy anywhere in it (in a function, under TYPE_CHECKING too)."""
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            if any(a.name.split('.')[0] == 'rclpy' for a in node.names):
                return True
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split('.')[0] == 'rclpy':
                return True
    return False


def rclpy_allowed(module: str) -> bool:
    """Whether `module` (dotted name) may import rclpy: a node module or in `<pkg>.ros`."""
    parts = module.split('.')
    return parts[-1].endswith('_node') or (len(parts) > 1 and parts[1] == 'ros')


def test_only_nodes_and_ros_subpackages_import_rclpy():
    offenders = sorted(
        name
        for name, path in _modules().items()
        if not rclpy_allowed(name) and _imports_rclpy(path)
    )
    assert not offenders, (
        f'{offenders} import rclpy: move the ROS side into a *_node.py module or the '
        "package's ros/ subpackage, keep the rest pure"
    )


def test_no_pure_module_loads_rclpy_through_the_repos_imports():
    modules = _modules()
    graph = {name: _imports(path, set(modules)) - {name} for name, path in modules.items()}
    rclpy_side = {n for n, p in modules.items() if _imports_rclpy(p)}

    def reached(name: str) -> set[str]:
        seen, todo = set(), [name]
        while todo:
            for nxt in graph[todo.pop()] - seen:
                seen.add(nxt)
                todo.append(nxt)
        return seen

    offenders = {
        name: sorted(reached(name) & rclpy_side) for name in modules if not rclpy_allowed(name)
    }
    offenders = {k: v for k, v in offenders.items() if v}
    assert not offenders, offenders


def test_the_rclpy_rule_sees_what_it_should(tmp_path):
    local = tmp_path / 'local.py'
    local.write_text('def f():\n    from rclpy.node import Node\n    return Node\n')
    typed = tmp_path / 'typed.py'
    typed.write_text('from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import rclpy.qos\n')
    pure = tmp_path / 'pure.py'
    pure.write_text('"""rclpy is not imported here."""\nimport rclpy_like\n')
    assert _imports_rclpy(local) and _imports_rclpy(typed) and not _imports_rclpy(pure)
    assert rclpy_allowed('raptor_ik.dls_ik_node') and rclpy_allowed('raptor_ik.ros.dls_ik_frames')
    assert rclpy_allowed('raptor_ik.ros') and not rclpy_allowed('raptor_ik.rate_ik')
    assert not rclpy_allowed('raptor_bringup_scripts.live.ros_helpers')


def test_no_runtime_module_imports_an_experiment():
    modules = _modules()
    offenders = {
        name: sorted(m for m in _imports(path, set(modules)) if '.experiments' in m)
        for name, path in modules.items()
        if '.experiments' not in name
    }
    assert not {k: v for k, v in offenders.items() if v}, offenders


@pytest.mark.parametrize(
    'module', ['raptor_driver.driver_core', 'raptor_driver.rs485_driver_node']
)
def test_the_driver_does_not_load_the_simulator(module):
    code = (
        f'import sys, {module}\n'
        "print(sorted(m for m in sys.modules if m.startswith('raptor_dynamics')))"
    )
    out = subprocess.run(
        [sys.executable, '-c', code], capture_output=True, text=True, timeout=60, check=True
    )
    assert out.stdout.strip() == '[]', f'{module} loads {out.stdout.strip()}'


def test_the_imports_form_no_cycle():
    modules = _modules()
    graph = {name: _imports(path, set(modules)) - {name} for name, path in modules.items()}
    state: dict[str, int] = {}  # 1: on the path, 2: done
    cycles = []

    def visit(name: str, path: list[str]) -> None:
        state[name] = 1
        for nxt in sorted(graph[name]):
            if state.get(nxt) == 1:
                cycles.append(path[path.index(nxt) :] + [nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[name] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert not cycles, '\n'.join(' -> '.join(c) for c in cycles)
