"""Two hosts on one machine: Linux network namespaces joined by a veth pair (the tether).

Needs root and iproute2. `TetherNet(tag)` creates `raptor_top_<tag>` and
`raptor_rov_<tag>` (tag = pid and domain id, so parallel runs never share a
namespace), each with loopback and one end of the veth (10.231.0.1/30 topside,
10.231.0.2/30 ROV) and its own /etc/machine-id (through /etc/netns/<name>/, which
`ip netns exec` mounts over /etc): Fast DDS derives its host identity from the
machine id, and two participants that believe they share a host try loopback
and shared-memory paths that do not cross namespaces, so that discovery fails
at random. `close()` deletes both (the veth goes with them).
`netem()` applies `tc netem` on both ends when the kernel has it and reports
why not otherwise. No ROS here: processes are started through `prefix(side)`.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import re
import shutil
import subprocess
import time
import uuid
import zlib

from raptor_bringup_scripts.tether.tether_relay import TetherConditions

TOPSIDE = 'top'
ROV = 'rov'
_ADDR = {TOPSIDE: '10.231.0.1', ROV: '10.231.0.2'}
_NETNS_ETC = Path('/etc/netns')
#: Wait after the veth is up before DDS participants start on it [s].
SETTLE = 0.5
_NAME_RE = re.compile(r'^raptor_(top|rov)_(\d+)_[0-9A-Za-z]+$')


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check, timeout=10)


def netns_unavailable_reason() -> str | None:
    """Why namespaces and veth pairs cannot be made here, or None when they can."""
    if os.geteuid() != 0:
        return 'not root: network namespaces need CAP_SYS_ADMIN'
    probe = TetherNet(f'{os.getpid()}_probe')
    try:
        probe.open()
    except (OSError, subprocess.SubprocessError) as exc:
        detail = getattr(exc, 'stderr', '') or str(exc)
        return f'cannot create namespaces/veth: {detail.strip()}'
    finally:
        probe.close()
    return None


def remove_stale() -> list[str]:
    """Delete raptor_top_/raptor_rov_ namespaces left by runs whose pid is gone."""
    out = _ip('netns', 'list', check=False).stdout
    removed = []
    for line in out.splitlines():
        name = line.split()[0] if line.split() else ''
        m = _NAME_RE.match(name)
        if m and not os.path.exists(f'/proc/{m.group(2)}'):
            _ip('netns', 'del', name, check=False)
            shutil.rmtree(_NETNS_ETC / name, ignore_errors=True)
            removed.append(name)
    return removed


@dataclass(frozen=True)
class NetemResult:
    """Whether `tc netem` was applied, and the reason when it was not."""

    applied: bool
    reason: str = ''


class TetherNet:
    """Topside and ROV namespaces and the veth between them."""

    def __init__(self, tag: str) -> None:
        if not re.fullmatch(r'[0-9A-Za-z]+(_[0-9A-Za-z]+)?', tag):
            raise ValueError(f'tag {tag!r}: use letters, digits and at most one underscore')
        self.ns = {TOPSIDE: f'raptor_top_{tag}', ROV: f'raptor_rov_{tag}'}
        short = f'{zlib.crc32(tag.encode()):08x}'
        self.dev = {TOPSIDE: f'rtt{short}', ROV: f'rtr{short}'}  # <= 15 characters
        self.addr = dict(_ADDR)
        self._open = False

    def open(self) -> 'TetherNet':
        """Create both namespaces and the veth, addresses up; cleans up on failure."""
        try:
            for side in (TOPSIDE, ROV):
                _ip('netns', 'add', self.ns[side])
                self._open = True
                _ip('-n', self.ns[side], 'link', 'set', 'lo', 'up')
                etc = _NETNS_ETC / self.ns[side]
                etc.mkdir(parents=True, exist_ok=True)
                (etc / 'machine-id').write_text(uuid.uuid4().hex + '\n')
            _ip(
                'link',
                'add',
                self.dev[TOPSIDE],
                'netns',
                self.ns[TOPSIDE],
                'type',
                'veth',
                'peer',
                'name',
                self.dev[ROV],
                'netns',
                self.ns[ROV],
            )
            for side in (TOPSIDE, ROV):
                _ip(
                    '-n',
                    self.ns[side],
                    'addr',
                    'add',
                    f'{self.addr[side]}/30',
                    'dev',
                    self.dev[side],
                )
                _ip('-n', self.ns[side], 'link', 'set', self.dev[side], 'up')
            self._wait_up()
        except (OSError, subprocess.SubprocessError):
            self.close()
            raise
        return self

    def _wait_up(self, timeout: float = 5.0) -> None:
        """Wait until both ends are operationally up, then `SETTLE` s more.

        DDS participants started right after the veth comes up can miss each other for many seconds
        (docs/live_graph.md, "Two hosts on one machine").
        """
        end = time.monotonic() + timeout
        while not all(
            'state UP' in _ip('-n', self.ns[s], '-o', 'link', 'show', 'dev', self.dev[s]).stdout
            for s in (TOPSIDE, ROV)
        ):
            if time.monotonic() > end:
                raise subprocess.SubprocessError(
                    f'veth {self.dev[TOPSIDE]} not up after {timeout} s'
                )
            time.sleep(0.05)
        time.sleep(SETTLE)

    def __enter__(self) -> 'TetherNet':
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def prefix(self, side: str) -> list[str]:
        """Command prefix that runs a program on `side` ('top' or 'rov')."""
        return ['ip', 'netns', 'exec', self.ns[side]]

    def peer_addr(self, side: str) -> str:
        """Address of the other end of the tether, seen from `side`."""
        return self.addr[ROV if side == TOPSIDE else TOPSIDE]

    def set_link(self, up: bool) -> None:
        """Bring the tether up or down (both ends)."""
        for side in (TOPSIDE, ROV):
            _ip('-n', self.ns[side], 'link', 'set', self.dev[side], 'up' if up else 'down')

    def netem(self, conditions: TetherConditions) -> NetemResult:
        """Apply delay/jitter/loss with `tc netem` on both ends (each direction delayed once)."""
        args = ['delay', f'{conditions.delay * 1e3:g}ms']
        if conditions.jitter > 0.0:
            args.append(f'{conditions.jitter * 1e3:g}ms')
        args += ['loss', f'{conditions.loss * 100:g}%']
        for side in (TOPSIDE, ROV):
            try:
                r = subprocess.run(
                    [
                        'tc',
                        '-n',
                        self.ns[side],
                        'qdisc',
                        'replace',
                        'dev',
                        self.dev[side],
                        'root',
                        'netem',
                        *args,
                    ],
                    capture_output=True,
                    text=True,
                    timeout=10,
                )
            except OSError as exc:
                return NetemResult(False, f'tc not runnable: {exc}')
            if r.returncode != 0:
                return NetemResult(False, f'tc netem refused: {(r.stderr or r.stdout).strip()}')
        return NetemResult(True)

    def close(self) -> None:
        """Delete both namespaces (idempotent); the veth pair goes with them."""
        if not self._open:
            return
        for side in (TOPSIDE, ROV):
            _ip('netns', 'del', self.ns[side], check=False)
            shutil.rmtree(_NETNS_ETC / self.ns[side], ignore_errors=True)
        self._open = False

    def exists(self) -> bool:
        """Return True while either namespace is listed by `ip netns`."""
        listed = _ip('netns', 'list', check=False).stdout.split()
        return any(name in listed for name in self.ns.values())
