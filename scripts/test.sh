#!/usr/bin/env bash
# Set up (scripts/setup.sh), lint, run the fast test suite, then the main job as a newcomer runs
# it: `bash scripts/main.sh` trains the smoke Table 6 into the git-ignored local/ folder; its
# outputs are checked for form, compared with the committed results/smoke/ (informational), and
# the git status must be what it was before (the main job leaves the tree as it found it).
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -m slow` for the long checks.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python -m ruff check .
.venv/bin/python -m pytest -q "$@"
rm -rf local/runs local/smoke
status_before="$(git status --porcelain 2>/dev/null || true)"
bash scripts/main.sh --budget smoke --runs local/runs --out local/smoke --no-progress \
  > local-main.log 2>&1 || { tail -n 30 local-main.log; exit 1; }
mkdir -p local && mv local-main.log local/main.log
grep -E "^[0-9]+ runs: [0-9]+ trained, [0-9]+ loaded from records$" local/main.log
tail -n 8 local/main.log
.venv/bin/python -m reproduce.check_outputs --out local/smoke --compare results/smoke table6
status_after="$(git status --porcelain 2>/dev/null || true)"
if [ "$status_before" != "$status_after" ]; then
  echo "problem: the main job changed the working tree:"
  diff <(echo "$status_before") <(echo "$status_after") || true
  exit 1
fi
echo "main job: the working tree is as it was"
