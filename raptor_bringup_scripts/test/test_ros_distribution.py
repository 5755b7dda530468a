"""The environment the tests run in is ROS 2 Jazzy, from its ros-jazzy-* wheels, nothing else.

Every installed `ros-*` distribution must be pulled in, at its installed version, by the
`ros-jazzy-*` wheels that requirements.txt names (their Requires-Dist, followed recursively):
a ROS wheel of another distribution (Kilted's `ros-rclpy` 9.x, `ros-fastdds`, ...) is not, and
fails the test. A user who builds with colcon on a Jazzy install then runs the code paths
tested here.
"""

import importlib.metadata as md
from pathlib import Path

from packaging.requirements import Requirement
import rclpy

REQUIREMENTS = Path(__file__).resolve().parents[1] / 'requirements.txt'


def _key(name: str) -> str:
    return name.lower().replace('_', '-')


def _installed() -> dict[str, md.Distribution]:
    return {_key(d.name): d for d in md.distributions()}


def _jazzy_roots() -> list[str]:
    lines = (line.strip() for line in REQUIREMENTS.read_text().splitlines())
    return [_key(line) for line in lines if line.startswith('ros-')]


def _closure(
    roots: list[str], installed: dict[str, md.Distribution]
) -> tuple[set[str], list[str]]:
    """Return the ROS distributions reachable from `roots`, and each requirement a version misses.

    A requirement is missed when the installed version does not meet it.
    """
    seen, todo, unmet = set(), list(roots), []
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        dist = installed.get(name)
        if dist is None:
            unmet.append(f'{name} is not installed')
            continue
        for text in dist.requires or []:
            req = Requirement(text)
            if req.marker is not None and not req.marker.evaluate({'extra': ''}):
                continue
            dep = installed.get(_key(req.name))
            if dep is not None and not req.specifier.contains(dep.version, prereleases=True):
                unmet.append(f'{name} needs {req}, found {dep.version}')
            if _key(req.name).startswith('ros-'):
                todo.append(_key(req.name))
    return seen, unmet


def test_requirements_name_only_jazzy_ros_wheels():
    roots = _jazzy_roots()
    assert 'ros-jazzy-rclpy' in roots and 'ros-jazzy-rmw-fastrtps-cpp' in roots, roots
    assert all(r.startswith('ros-jazzy-') for r in roots), roots


def test_every_installed_ros_wheel_belongs_to_jazzy():
    installed = _installed()
    reachable, unmet = _closure(_jazzy_roots(), installed)
    foreign = sorted(
        f'{n}=={d.version}'
        for n, d in installed.items()
        if n.startswith('ros-') and n not in reachable
    )
    assert not unmet, unmet
    assert not foreign, (
        f'ROS wheels that no ros-jazzy-* wheel pulls in (another distribution?): {foreign}'
    )


def test_rclpy_is_the_jazzy_release():
    assert md.version('ros-jazzy-rclpy').split('.')[0] == '7'
    assert (
        Path(rclpy.__file__)
        .resolve()
        .is_relative_to(Path(md.distribution('ros-rclpy').locate_file('')).resolve())
    )
