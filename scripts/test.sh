#!/usr/bin/env bash
# Set up (scripts/setup.sh), lint, run the fast test suite, then the smoke replication: Table 6
# end to end at the smoke budget from fresh records (a temporary folder, so the committed
# results/ stay untouched) and a check that its outputs are well formed. Extra arguments go to
# pytest, e.g. `bash scripts/test.sh -m slow` for the long checks.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python -m ruff check .
.venv/bin/python -m pytest -q "$@"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
.venv/bin/python -m reproduce.table6 --budget smoke --runs "$tmp/runs" --out "$tmp/smoke" \
  --no-progress > "$tmp/table6.log"
tail -n 8 "$tmp/table6.log"
.venv/bin/python -m reproduce.check_outputs --out "$tmp/smoke" --compare results/smoke table6
