"""The graph-wide quantities (config/graph.yaml) as each loop node's own parameter.

    python -m raptor_bringup_scripts.graph_config params [--graph F] [--rate HZ] [--emulated-line]
        [--rate-option NAME]
    python -m raptor_bringup_scripts.graph_config check FILE...

`params` prints NODE KEY VALUE triplets on one line (for lib/params_yaml.py): every loop node's
rate parameter in its unit, smc_controller's loop_delay, and with --emulated-line rs485_driver's
response_timeout for hil.sh's simulated line. A rate outside 100..250 Hz is refused (exit 2),
the error naming the script's option (--rate-option, default --rate).
`check` reads ROS parameters files in the order a node reads them (a later file overrides) and
exits 1 naming the loop parameters that disagree on the loop rate.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import math
from pathlib import Path
import sys
from typing import Any, Iterable, Mapping

import yaml

from raptor_description.yaml_numbers import number, positive

GRAPH_FILE = Path(__file__).resolve().parents[1] / 'config' / 'graph.yaml'
#: [Hz] the loop rates the scripts accept: from the arm's 100 Hz RS-485 cycle (the rate the
#: controller's gains and the nodes' timeouts are designed around) to what the Python loops hold
#: on two shared cores
RATE_RANGE = (100.0, 250.0)
#: Relative difference under which two loop parameters count as the same rate.
_SAME_RATE = 1e-6


@dataclass(frozen=True)
class LoopParameter:
    """One node's parameter that holds the loop rate: in Hz, or as its period in s."""

    node: str
    key: str
    unit: str  # 'Hz' or 's'

    def value(self, rate: float) -> float:
        """Return the parameter's value for a loop rate [Hz]."""
        return float(rate) if self.unit == 'Hz' else round(1.0 / rate, 9)

    def rate(self, value: float) -> float:
        """Return the loop rate [Hz] a value of the parameter means."""
        return float(value) if self.unit == 'Hz' else 1.0 / float(value)


LOOP_PARAMETERS = (
    LoopParameter('dls_ik', 'rate', 'Hz'),
    LoopParameter('pose_mover', 'rate', 'Hz'),
    LoopParameter('trajectory_controller', 'rate', 'Hz'),
    LoopParameter('smc_controller', 'control_period', 's'),
    LoopParameter('sim_plant', 'publish_rate', 'Hz'),
    LoopParameter('rs485_driver', 'cycle_rate', 'Hz'),
)


@dataclass(frozen=True)
class Graph:
    """config/graph.yaml: loop rate [Hz], loop delay [s], hil.sh's response fraction."""

    loop_rate: float
    loop_delay: float
    emulated_response: float


def _number(doc: Mapping[str, Any], key: str, lo: float, hi: float, where: str) -> float:
    v = number(doc.get(key), f'{where}: {key}')
    if not lo <= v <= hi:
        raise ValueError(f'{where}: {key} {v} is outside {lo:g}..{hi:g}')
    return float(v)


def check_rate(rate: float | str, option: str = '--rate') -> float:
    """Return the rate [Hz] (a number or its text) when it is in RATE_RANGE, else ValueError.

    `option`: the script option the rate came from, named in the error.
    """
    lo, hi = RATE_RANGE
    try:
        r = float(rate)
    except ValueError:
        r = math.nan
    if not lo <= r <= hi:
        raise ValueError(f"{option}: '{rate}' is not a loop rate in {lo:g}..{hi:g} Hz")
    return r


def load_graph(path: Path = GRAPH_FILE) -> Graph:
    """Read and check graph.yaml."""
    with open(path, encoding='utf-8') as f:
        doc = yaml.safe_load(f)
    if not isinstance(doc, dict):
        raise ValueError(f'{path}: not a mapping')
    return Graph(
        loop_rate=_number(doc, 'loop_rate', *RATE_RANGE, str(path)),
        loop_delay=_number(doc, 'loop_delay', 0.0, 1.0, str(path)),
        emulated_response=_number(doc, 'emulated_response', 0.05, 1.0, str(path)),
    )


def node_params(
    graph: Graph,
    rate: float | str | None = None,
    emulated_line: bool = False,
    rate_option: str = '--rate',
) -> list[tuple[str, str, float]]:
    """Return the (node, key, value) parameters of the graph at `rate` (default graph.yaml's).

    `rate_option`: the script option `rate` came from (named when it is refused).
    """
    r = graph.loop_rate if rate is None else check_rate(rate, rate_option)
    out = [(p.node, p.key, p.value(r)) for p in LOOP_PARAMETERS]
    out.append(('smc_controller', 'loop_delay', graph.loop_delay))
    if emulated_line:
        out.append(('rs485_driver', 'response_timeout', round(graph.emulated_response / r, 9)))
    return out


def _node_of(key: str) -> str:
    return key.rstrip('/').rsplit('/', 1)[-1]


def _node_entries(doc: Any, path: str = '') -> Iterable[tuple[str, Mapping[str, Any]]]:
    """(node path, ros__parameters) of a parameters file, namespaces nested or in the key."""
    if not isinstance(doc, Mapping):
        return
    for key, entry in doc.items():
        here = f'{path}/{key}'.replace('//', '/')
        if not isinstance(entry, Mapping):
            continue
        params = entry.get('ros__parameters')
        if isinstance(params, Mapping):
            yield here, params
        yield from _node_entries({k: v for k, v in entry.items() if k != 'ros__parameters'}, here)


def loop_values(docs: Iterable[Mapping[str, Any]]) -> dict[LoopParameter, float]:
    """Return each loop parameter's value [its unit] set by the files (later files override).

    ValueError names a loop parameter whose value is not a positive number.
    """
    out: dict[LoopParameter, float] = {}
    for doc in docs:
        for key, params in _node_entries(doc):
            node = _node_of(key)
            for p in LOOP_PARAMETERS:
                if node in (p.node, '**', '*') and p.key in params:
                    out[p] = positive(params[p.key], f'{key} {p.key}')
    return out


def disagreement(values: Mapping[LoopParameter, float]) -> str | None:
    """Return which loop parameters disagree on the loop rate, or None when they agree."""
    rates = {p: p.rate(v) for p, v in values.items()}
    if not rates:
        return None
    ref = next(iter(rates.values()))
    if all(abs(r - ref) <= _SAME_RATE * ref for r in rates.values()):
        return None
    said = ', '.join(f'{p.node} {p.key} {values[p]:g} ({rates[p]:g} Hz)' for p in rates)
    return f'the loop nodes disagree on the loop rate: {said}'


def _main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog='python -m raptor_bringup_scripts.graph_config')
    sub = ap.add_subparsers(dest='command', required=True)
    p = sub.add_parser('params', help="print the loop nodes' parameters as NODE KEY VALUE")
    p.add_argument('--graph', type=Path, default=GRAPH_FILE)
    p.add_argument('--rate', help='[Hz] the loop rate (default: the graph file)')
    p.add_argument('--emulated-line', action='store_true', help="hil.sh's response_timeout")
    p.add_argument('--rate-option', default='--rate', help='the option named in a rate error')
    c = sub.add_parser('check', help='exit 1 when the loop nodes of the files disagree')
    c.add_argument('files', nargs='+', type=Path)
    a = ap.parse_args(argv)
    try:
        if a.command == 'params':
            params = node_params(load_graph(a.graph), a.rate, a.emulated_line, a.rate_option)
            print(' '.join(f'{node} {key} {value!r}' for node, key, value in params))
            return 0
        docs = []
        for path in a.files:
            with open(path, encoding='utf-8') as f:
                docs.append(yaml.safe_load(f))
        values = loop_values(docs)
    except (OSError, ValueError, yaml.YAMLError) as e:
        print(e, file=sys.stderr)
        return 2
    problem = disagreement(values)
    if problem:
        print(f'{problem} (files: {" ".join(map(str, a.files))})', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(_main(sys.argv[1:]))
