"""The runner's checkpoints: a grid killed outright (SIGKILL) mid-run resumes the run from its
checkpoint, and the record equals an uninterrupted run's; the checkpoint goes with the record."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from resume_helpers import (
    TINY,
    resume_matches,
    start_grid,
    swimmer_spec,
    wait_for_file,
)

from reproduce.grid.runner import run_grid
from reproduce.grid.store import RecordStore, RunSpec

ROOT = Path(__file__).resolve().parents[1]
SPEC = swimmer_spec(40)
# the Go2 with a profile DM (it wants each query's context and chooses a policy at the end)
GO2 = RunSpec("PBMORL", "Go2-v0", "high", 0, "smoke", 64 * 2 * 12,
              {"moppo": {**TINY, "eval_episodes": 1}, "n_queries": 4, "iterations_per_round": 1})



@pytest.mark.parametrize("spec", [SPEC, GO2], ids=["swimmer", "go2-profile-dm"])
def test_a_grid_killed_mid_run_resumes_from_the_checkpoint(tmp_path, capfd, spec):
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    run_grid([spec], whole, workers=1, progress=False)
    store = RecordStore(cut)
    ckpt = store.checkpoint_path(spec)
    proc = start_grid(spec, cut, "0")
    try:
        wait_for_file(ckpt, proc)
        time.sleep(0.5)  # a few rounds further
        assert proc.poll() is None, "the run ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert os.path.exists(ckpt) and not os.path.exists(store.path(spec))
    record = resume_matches(spec, cut, whole, capfd)
    assert not os.path.exists(ckpt)  # removed with the record written
    if spec.task_id == "Go2-v0":  # the resumed run reports its DM's choice
        assert record["extra"]["chosen"]["profile"] == "high"
