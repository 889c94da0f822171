#!/usr/bin/env bash
# Set up (scripts/setup.sh) and run the suite's main job, Table 6 of the paper:
# `python -m reproduce.table6`. With no arguments it trains the smoke grid (minutes here) into the
# git-ignored folder local/ (records in local/runs, tables in local/smoke), so a fresh clone stays
# clean and the committed results/ are untouched. Arguments replace that default, e.g.
# `bash scripts/main.sh --budget small` (B = 5x10^5 env steps per policy, 5 seeds, 450 runs; 1.5 to
# 2 days on 2 cores: `--plan` estimated 33-48 h on 2 workers, 67-95 core-hours, on a Zen 3 machine
# on 2026-12-21; resumable; records under results/runs/small, tables under results/small).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
if [ "$#" -eq 0 ]; then
  set -- --budget smoke --runs local/runs --out local/smoke
fi
.venv/bin/python -m reproduce.table6 "$@"
