"""SIGINT reaches a graph script even when the starting process began with it ignored."""

from pathlib import Path
import subprocess
import sys

GRAPH_SH = Path(__file__).resolve().parents[1] / 'lib' / 'graph.sh'

# A bash script that traps SIGINT as graph.sh does, after the library's own check.
TRAPPING_SCRIPT = f"""
source {GRAPH_SH}
graph_warn_ignored_sigint
trap 'echo trapped; exit 130' INT
echo ready
while :; do sleep 0.1; done
"""

# The starter: ignores SIGINT (as bash does for `cmd &`), optionally allows it again, then
# starts the script and interrupts it.
STARTER = """
import os, signal, subprocess, sys
signal.signal(signal.SIGINT, signal.SIG_IGN)
if sys.argv[1] == 'allow':
    from raptor_bringup_scripts.process_group import allow_interrupts
    allow_interrupts()
proc = subprocess.Popen(['bash', '-c', sys.argv[2]], stdout=subprocess.PIPE,
                        stderr=subprocess.STDOUT, text=True, start_new_session=True)
head = ''
for line in proc.stdout:
    head += line
    if line.startswith('ready'):
        break
os.killpg(proc.pid, signal.SIGINT)
try:
    out, _ = proc.communicate(timeout=5)
    print(proc.returncode, head + out)
except subprocess.TimeoutExpired:
    os.killpg(proc.pid, signal.SIGKILL)
    out, _ = proc.communicate()
    print('hung', head + out)
"""


def run_starter(mode: str) -> str:
    done = subprocess.run(
        [sys.executable, '-c', STARTER, mode, TRAPPING_SCRIPT],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_a_script_started_with_sigint_ignored_says_so_and_cannot_be_interrupted():
    out = run_starter('ignore')
    assert out.startswith('hung'), out
    assert 'started with SIGINT ignored' in out and 'SIGTERM' in out, out


def test_allow_interrupts_lets_the_script_trap_sigint():
    out = run_starter('allow')
    assert out.startswith('130') and 'trapped' in out, out
    assert 'SIGINT ignored' not in out, out
