#!/usr/bin/env bash
# Create .venv and install the suite with its test tools. Idempotent; safe to rerun.
# torch is installed first, pinned to the CPU build 2.13.0 that pip takes from local disk,
# so that the package's torch requirement is already satisfied and nothing larger is fetched.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --disable-pip-version-check "torch==2.13.0"
.venv/bin/python -m pip install -q --disable-pip-version-check -e ".[test]"
