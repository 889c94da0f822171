"""Shared by the tests of runs cut off and resumed through the grid's runner
(``test_checkpoint_runner``, ``test_checkpoint_cache``, ``test_stop_saves``): a tiny PBMORL run on
MO-Swimmer-v2 and a record file read without its wall times and checksum, so that a resumed run's
record can be compared with an uninterrupted one's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from reproduce.grid.runner import CHECKPOINT_ENV, run_grid
from reproduce.grid.store import RecordStore, RunSpec

TINY = {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 2,
        "torch_threads": 1}  # MOPPO at 128 env steps an iteration


def swimmer_spec(iterations: int) -> RunSpec:
    """PBMORL on MO-Swimmer-v2 (DM f1, seed 0, smoke) for ``iterations`` tiny MOPPO iterations,
    in rounds of 2 (a save point every 2 iterations after seeding), 6 queries."""
    return RunSpec("PBMORL", "MO-Swimmer-v2", "f1", 0, "smoke", 64 * 2 * iterations,
                   {"moppo": TINY, "n_queries": 6, "iterations_per_round": 2})


def record_without_times(path: str | Path) -> dict[str, Any]:
    """The record at ``path`` without its checksum and every ``wall_time_s``: what a resumed run
    shares with an uninterrupted one."""
    record = json.loads(Path(path).read_text())
    record.pop("checksum")

    def walk(x: Any) -> Any:
        if isinstance(x, dict):
            return {k: walk(v) for k, v in x.items() if k != "wall_time_s"}
        return [walk(v) for v in x] if isinstance(x, list) else x
    return walk(record)


ROOT = Path(__file__).resolve().parents[1]
_GRID = ("import json, sys; from reproduce.grid.runner import run_grid; "
         "from reproduce.grid.store import RunSpec; "
         "run_grid([RunSpec.from_dict(json.loads(sys.argv[1]))], sys.argv[2], "
         "workers=int(sys.argv[3]), progress=False, "
         "checkpoints=sys.argv[4] if len(sys.argv) > 4 else None)")


def start_grid(spec: RunSpec, records: Path, checkpoint_every_s: str, workers: int = 1,
               checkpoints: Path | None = None, **popen: Any) -> subprocess.Popen:
    """``run_grid([spec], records)`` in a new process (its own session, so a test can kill its
    group), with the runner's checkpoint period set to ``checkpoint_every_s`` seconds."""
    env = {**os.environ, CHECKPOINT_ENV: checkpoint_every_s, "PYTHONPATH": str(ROOT)}
    args = [json.dumps(spec.to_dict()), str(records), str(workers)]
    args += [str(checkpoints)] if checkpoints is not None else []
    return subprocess.Popen([sys.executable, "-c", _GRID, *args], env=env, cwd=ROOT,
                            start_new_session=True, **popen)


def wait_for_file(path: str | Path, proc: subprocess.Popen, timeout_s: float = 240.0) -> None:
    """Wait until ``path`` exists while ``proc`` runs (at most ``timeout_s``); fail the test if
    the process ended first."""
    deadline = time.monotonic() + timeout_s
    while not os.path.exists(path) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, f"the run ended before {path} appeared"


def resume_matches(spec: RunSpec, cut: Path, whole: Path, capfd: Any) -> dict[str, Any]:
    """Rerun the grid of ``spec`` over the cut-off records ``cut`` (checkpoint after every unit),
    check that it resumed and that its record equals the uninterrupted one under ``whole``;
    returns the resumed record (without times)."""
    capfd.readouterr()
    before, os.environ[CHECKPOINT_ENV] = os.environ.get(CHECKPOINT_ENV), "0"
    try:
        run_grid([spec], cut, workers=1, progress=False)
    finally:
        if before is None:
            del os.environ[CHECKPOINT_ENV]
        else:
            os.environ[CHECKPOINT_ENV] = before
    assert "resuming from its checkpoint" in capfd.readouterr().err
    record = record_without_times(RecordStore(cut).path(spec))
    assert record == record_without_times(RecordStore(whole).path(spec))
    return record
