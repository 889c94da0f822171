#!/usr/bin/env bash
# Set up (scripts/setup.sh) and run the suite's main job, Table 6 of the paper:
# `python -m reproduce.table6`, by default at the smoke budget (minutes here). Arguments replace
# the default, e.g. `bash scripts/main.sh --budget small` (hours on 2 cores; resumable).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
if [ "$#" -eq 0 ]; then
  set -- --budget smoke
fi
.venv/bin/python -m reproduce.table6 "$@"
