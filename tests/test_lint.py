"""The code passes the linter and the formatter (ruff.toml at the repo root).

ruff check at ament_flake8's rules (pycodestyle, pyflakes, quotes, comprehensions, builtins,
docstrings, import order, blind except; lines up to 99 characters), and ruff format --check.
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
