"""Process handling shared by the test suite, benchmarks and scenario runners (no rclpy).

- `claim_domain_id()`: a free ROS_DOMAIN_ID in 1..100, held for the life of this
  process with a lock file in /tmp (`/tmp/raptor_ros_domain_<id>.lock`, the same files
  `lib/graph.sh` locks), so that parallel runs on one machine never share a graph.
- `stop_process_group(proc, timeout)`: SIGINT to the process group of a process
  started with `start_new_session=True`, SIGKILL if it is still running `timeout`
  seconds later.
- `allow_interrupts()`: SIGINT and SIGQUIT back to their defaults when this process started
  with them ignored, so that the processes it starts can be stopped with SIGINT.
"""

from __future__ import annotations

import fcntl
import os
import random
import signal
import subprocess
from typing import IO

#: Lock files of the claimed domain ids, held open until this process exits.
_HELD: list[IO[str]] = []


def claim_domain_id() -> int:
    """Lock /tmp/raptor_ros_domain_<id>.lock for a free id in 1..100 and return the id."""
    for domain in random.sample(range(1, 101), 100):
        f = open(f'/tmp/raptor_ros_domain_{domain}.lock', 'w')
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _HELD.append(f)
        return domain
    raise RuntimeError('no free ROS_DOMAIN_ID in 1..100 (100 runs at once?)')


def allow_interrupts() -> None:
    """Un-ignore SIGINT and SIGQUIT, for this process and the ones it starts.

    A non-interactive shell starts its background jobs (`cmd &`) with both ignored, and an
    ignored signal stays ignored across exec: a script started from such a process cannot
    trap the SIGINT that stops it (bash refuses traps on signals ignored at its start).
    """
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if signal.getsignal(signal.SIGQUIT) == signal.SIG_IGN:
        signal.signal(signal.SIGQUIT, signal.SIG_DFL)


def stop_process_group(
    proc: subprocess.Popen, timeout: float, kill_timeout: float | None = None
) -> int:
    """SIGINT proc's process group, SIGKILL after `timeout` s; its exit code.

    `kill_timeout` [s] bounds the wait after SIGKILL (default: `timeout`).
    """
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return proc.wait(timeout=timeout if kill_timeout is None else kill_timeout)
