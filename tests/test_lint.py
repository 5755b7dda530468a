"""The code passes the linter (ruff.toml at the repo root: pycodestyle, pyflakes, quotes, comprehensions,
builtins; lines up to 120 characters).
"""

from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing():
    ruff = Path(sys.executable).parent / 'ruff'
    out = subprocess.run(
        [str(ruff), 'check', '--no-cache', '.'],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stdout + out.stderr
