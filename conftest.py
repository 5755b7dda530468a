"""Test-wide isolation and process handling for every package's tests.

- One ROS_DOMAIN_ID per test run, claimed with a file lock so that parallel
  runs on one machine never share a domain; discovery limited to localhost.
- Fixture `ros`: an rclpy node in the test process plus `start()` for node
  processes; every process is stopped at teardown (SIGINT, then SIGKILL),
  also when the test fails, and its log is printed on failure.
"""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys
import time
from typing import Callable, Iterator

import pytest

# Single-threaded OpenBLAS: the suite's small dense problems (identification, excitation) are
# 10-30x slower with threads spinning against each other and the nodes on two shared cores.
# Set before any test module imports numpy; node processes inherit it.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

from raptor_bringup_scripts.process_group import (
    allow_interrupts,
    claim_domain_id,
    stop_process_group,
    use_localhost_graph_env,
    with_env,
)


def pytest_configure(config: pytest.Config) -> None:
    """Isolate this run's ROS graph before anything imports rclpy; let Ctrl-C reach scripts."""
    allow_interrupts()  # the Ctrl-C tests send SIGINT to sim.sh and rov.sh
    if 'RAPTOR_TEST_DOMAIN_ID' not in os.environ:
        os.environ['RAPTOR_TEST_DOMAIN_ID'] = str(claim_domain_id())
    os.environ['ROS_DOMAIN_ID'] = os.environ['RAPTOR_TEST_DOMAIN_ID']
    use_localhost_graph_env()  # the graph scripts' own settings
    os.environ.setdefault('PYTHONUNBUFFERED', '1')
    os.environ.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')


def venv_bin(name: str) -> str:
    """Path of a console script installed beside the running interpreter."""
    path = Path(sys.executable).parent / name
    if not path.exists():
        raise FileNotFoundError(f'{path} not found: run raptor_bringup_scripts/setup.sh')
    return str(path)


class ProcessSet:
    """Processes started by one test; all are stopped by `stop_all`."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.procs: list[tuple[str, subprocess.Popen, Path]] = []

    def start(
        self,
        args: list[str],
        name: str | None = None,
        env: dict[str, str | None] | None = None,
        cwd: str | Path | None = None,
    ) -> subprocess.Popen:
        """Start `args` (first item a console-script name or a path) in its own session.

        `env` is added to this process's environment; a None value removes the variable.
        """
        exe = args[0] if os.path.sep in args[0] else venv_bin(args[0])
        name = name or Path(args[0]).name
        log = self.log_dir / f'{name}-{len(self.procs)}.log'
        full_env = with_env(env)
        with open(log, 'wb') as out:
            proc = subprocess.Popen(
                [exe, *args[1:]],
                stdout=out,
                stderr=subprocess.STDOUT,
                env=full_env,
                cwd=cwd,
                start_new_session=True,
            )
        self.procs.append((name, proc, log))
        return proc

    def log(self, proc: subprocess.Popen) -> str:
        """Everything the process has printed so far."""
        for _, p, log in self.procs:
            if p is proc:
                return log.read_text(errors='replace')
        raise KeyError(proc)

    def stop(self, proc: subprocess.Popen, timeout: float = 5.0) -> int:
        """SIGINT the process group, SIGKILL after `timeout` s; returns the exit code."""
        return stop_process_group(proc, timeout)

    def stop_all(self) -> None:
        """Stop every process this set started (reverse order)."""
        for _, proc, _ in reversed(self.procs):
            try:
                self.stop(proc)
            except (subprocess.TimeoutExpired, ProcessLookupError):
                pass

    def dump_logs(self) -> None:
        """Print the tail of every log (shown by pytest for a failed test)."""
        for name, proc, log in self.procs:
            text = log.read_text(errors='replace') if log.exists() else ''
            print(f'----- {name} (pid {proc.pid}, exit {proc.poll()}) -----\n{text[-4000:]}')


class RosTestGraph(ProcessSet):
    """A ProcessSet plus an rclpy node in the test process for probing topics."""

    def __init__(self, log_dir: Path) -> None:
        super().__init__(log_dir)
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f'pytest_probe_{os.getpid()}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        """Process callbacks for `seconds` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def spin_until(
        self, predicate: Callable[[], bool], timeout: float, what: str = 'condition'
    ) -> None:
        """Spin until `predicate()` is true; fail the test after `timeout` s."""
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                pytest.fail(f'timed out after {timeout} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.01)

    def status_values(self, name_suffix: str) -> list[dict[str, str]]:
        """Collect the key-value pairs of the statuses whose name ends with `name_suffix`.

        Subscribes /diagnostics; the list returned grows as they arrive, one dict a status.
        """
        from diagnostic_msgs.msg import DiagnosticArray

        got: list[dict[str, str]] = []
        self.node.create_subscription(
            DiagnosticArray,
            '/diagnostics',
            lambda m: got.extend(
                {kv.key: kv.value for kv in s.values}
                for s in m.status
                if s.name.endswith(name_suffix)
            ),
            50,
        )
        return got

    def shutdown(self) -> None:
        """Destroy the probe node, every other node the test added to the executor, the context.

        A test that failed before removing a node of its own (a second writer) must not leave its
        publishers in the graph: a failed test's traceback keeps the node, and with it the
        context's participant, alive for the rest of the session.
        """
        nodes = list(self.executor.get_nodes())
        self.executor.shutdown()
        for node in nodes:
            node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[None]:
    """Remember whether the test body failed, for log dumps at teardown."""
    outcome = yield
    rep = outcome.get_result()
    setattr(item, f'rep_{rep.when}', rep)


@pytest.fixture
def procs(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[ProcessSet]:
    """Give processes without an in-test ROS node; all stopped at teardown."""
    ps = ProcessSet(tmp_path)
    try:
        yield ps
    finally:
        ps.stop_all()
        rep = getattr(request.node, 'rep_call', None)
        if rep is None or rep.failed:
            ps.dump_logs()


@pytest.fixture
def ros(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[RosTestGraph]:
    """Give an isolated ROS graph for one test: probe node + started processes."""
    graph = RosTestGraph(tmp_path)
    try:
        yield graph
    finally:
        graph.stop_all()
        graph.shutdown()
        rep = getattr(request.node, 'rep_call', None)
        if rep is None or rep.failed:
            graph.dump_logs()
