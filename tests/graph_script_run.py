"""Helpers of the system tests that run a graph script (sim.sh, hil.sh) and read its MCAP."""
import subprocess
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def run_graph_script(procs, script: Path, duration: float, out: Path, nodes: tuple[str, ...],
                     timeout: float = 180.0, extra: tuple[str, ...] = ()) -> str:
    """Run `script --duration D --out OUT [extra]` to its end; check exit 0 and that every node
    (process) started.

    Returns the script's log. The script exits 0 only if no node died and the run did its job.
    """
    proc = procs.start([str(script), '--duration', str(duration), '--out', str(out), *extra], name=script.name)
    try:
        rc = proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        raise AssertionError(f'{script.name} did not finish within {timeout} s') from None
    log = procs.log(proc)
    assert rc == 0, log
    for node in nodes:
        assert f'started {node} ' in log, f'{node} was not started:\n{log}'
        assert (out / 'logs' / f'{node}.log').is_file()
    return log


def last_status_values(mcap: Path, name_suffix: str) -> dict[str, str]:
    """The values of the last /diagnostics status whose name ends with `name_suffix`."""
    values: dict[str, str] = {}
    with open(mcap, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, _, msg in reader.iter_decoded_messages(topics=['/diagnostics']):
            for status in msg.status:
                if status.name.endswith(name_suffix):
                    values = {kv.key: kv.value for kv in status.values}
    return values
