#!/usr/bin/env bash
# Set up (scripts/setup.sh), lint, and run the fast test suite. Extra arguments go to pytest,
# e.g. `bash scripts/test.sh -m slow` for the long checks.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python -m ruff check .
.venv/bin/python -m pytest -q "$@"
