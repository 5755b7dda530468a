#!/usr/bin/env bash
# The test command: set up when needed, then pytest over every package's test/
# and the system tests in tests/, each test bounded by pytest-timeout.
# Extra arguments go to pytest (e.g. tests/run.sh -k dynamics -x).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/raptor_bringup_scripts/setup.sh"
cd "$root"
exec "$root/.venv/bin/pytest" "$@"
