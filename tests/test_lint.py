"""The code passes the linter and the formatter (ruff.toml at the repo root).

ruff check at ament_flake8's rules (pycodestyle, pyflakes, quotes, comprehensions, builtins,
docstrings, import order, blind except; lines up to 99 characters), and ruff format --check.
"""

from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]
RUFF = Path(sys.executable).parent / 'ruff'


def _ruff(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(RUFF), *args], cwd=ROOT, capture_output=True, text=True, timeout=120
    )


def test_ruff_finds_nothing():
    out = _ruff('check', '--no-cache', '.')
    assert out.returncode == 0, out.stdout + out.stderr


def test_code_is_ruff_formatted():
    out = _ruff('format', '--check', '--no-cache', '.')
    assert out.returncode == 0, out.stdout + out.stderr
