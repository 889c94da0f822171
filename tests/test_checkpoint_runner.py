"""The runner's checkpoints: a grid killed outright (SIGKILL) mid-run resumes the run from its
checkpoint, and the record equals an uninterrupted run's; the checkpoint goes with the record."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from reproduce.grid.runner import CHECKPOINT_ENV, run_grid
from reproduce.grid.store import RecordStore, RunSpec

ROOT = Path(__file__).resolve().parents[1]
TINY = {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 2,
        "torch_threads": 1}
SPEC = RunSpec("PBMORL", "MO-Swimmer-v2", "f1", 0, "smoke", 64 * 2 * 40,
               {"moppo": TINY, "n_queries": 6, "iterations_per_round": 2})
# the Go2 with a profile DM (it wants each query's context and chooses a policy at the end)
GO2 = RunSpec("PBMORL", "Go2-v0", "high", 0, "smoke", 64 * 2 * 12,
              {"moppo": {**TINY, "eval_episodes": 1}, "n_queries": 4, "iterations_per_round": 1})


def _strip(path: str) -> dict:
    record = json.loads(Path(path).read_text())
    record.pop("checksum")

    def walk(x):
        if isinstance(x, dict):
            return {k: walk(v) for k, v in x.items() if k != "wall_time_s"}
        return [walk(v) for v in x] if isinstance(x, list) else x
    return walk(record)


@pytest.mark.parametrize("spec", [SPEC, GO2], ids=["swimmer", "go2-profile-dm"])
def test_a_grid_killed_mid_run_resumes_from_the_checkpoint(tmp_path, capfd, monkeypatch, spec):
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    run_grid([spec], whole, workers=1, progress=False)
    store = RecordStore(cut)
    ckpt = store.checkpoint_path(spec)
    code = ("import json, sys; from reproduce.grid.runner import run_grid; "
            "from reproduce.grid.store import RunSpec; "
            "run_grid([RunSpec.from_dict(json.loads(sys.argv[1]))], sys.argv[2], workers=1, "
            "progress=False)")
    env = {**os.environ, CHECKPOINT_ENV: "0", "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-c", code, json.dumps(spec.to_dict()), str(cut)],
                            env=env, cwd=ROOT, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while not os.path.exists(ckpt) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)  # a few rounds further
        assert proc.poll() is None, "the run ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert os.path.exists(ckpt) and not os.path.exists(store.path(spec))
    monkeypatch.setenv(CHECKPOINT_ENV, "0")
    capfd.readouterr()
    run_grid([spec], cut, workers=1, progress=False)
    assert "resuming from its checkpoint" in capfd.readouterr().err
    assert _strip(store.path(spec)) == _strip(RecordStore(whole).path(spec))
    assert not os.path.exists(ckpt)  # removed with the record written
    if spec.task_id == "Go2-v0":  # the resumed run reports its DM's choice
        assert _strip(store.path(spec))["extra"]["chosen"]["profile"] == "high"
