#!/usr/bin/env bash
# Set up (scripts/setup.sh) and run the suite's main job. Until the replication tables exist this
# is the environments' smoke run; extra arguments go to it.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python -m reproduce.envs_smoke "$@"
