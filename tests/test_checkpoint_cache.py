"""Checkpoints live outside the work tree (reproduce.grid.checkpoint_cache, issue 31): where the
folder is, how a run's checkpoint is named, and that a run cut off in one work tree resumes in
another (a fresh clone or worktree at the same commit) from the kept checkpoint."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

from resume_helpers import start_grid, swimmer_spec, wait_for_file

from reproduce.grid.checkpoint_cache import (
    CHECKPOINTS_ENV,
    checkpoint_root,
    read_note,
    source_commit,
)
from reproduce.grid.runner import CHECKPOINT_ENV, run_grid
from reproduce.grid.store import RecordStore, RunSpec

ROOT = Path(__file__).resolve().parents[1]
SPEC = swimmer_spec(40)


def test_the_folder_is_the_flag_else_the_variable_else_the_xdg_cache(monkeypatch, tmp_path):
    monkeypatch.setenv(CHECKPOINTS_ENV, str(tmp_path / "env"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert checkpoint_root(tmp_path / "flag") == str(tmp_path / "flag")
    assert checkpoint_root() == str(tmp_path / "env")
    monkeypatch.delenv(CHECKPOINTS_ENV)
    assert checkpoint_root() == str(tmp_path / "xdg" / "pbmorl-suite" / "checkpoints")
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert checkpoint_root() == str(tmp_path / "home" / ".cache" / "pbmorl-suite" / "checkpoints")


def test_a_checkpoint_is_named_by_the_run_not_the_record_folder(tmp_path):
    a = RecordStore(tmp_path / "clone-a" / "results" / "runs", tmp_path / "cache")
    b = RecordStore(tmp_path / "clone-b" / "results" / "runs", tmp_path / "cache")
    path = a.checkpoint_path(SPEC)
    assert path == b.checkpoint_path(SPEC)
    assert path.startswith(str(tmp_path / "cache") + os.sep)
    assert path.endswith(os.path.join("smoke", "PBMORL", "MO-Swimmer-v2",
                                      f"f1_s0_{SPEC.config_hash}.ckpt"))
    other = RunSpec(**{**SPEC.to_dict(), "seed": 1})
    assert a.checkpoint_path(other) != path


def test_a_run_cut_off_in_one_work_tree_resumes_in_another(tmp_path, capfd, monkeypatch):
    cache = tmp_path / "cache"
    whole, first, second = tmp_path / "whole", tmp_path / "tree-1", tmp_path / "tree-2"
    run_grid([SPEC], whole, workers=1, progress=False, checkpoints=tmp_path / "other-cache")
    ckpt = RecordStore(first, cache).checkpoint_path(SPEC)
    proc = start_grid(SPEC, first, "0", checkpoints=cache)
    try:
        wait_for_file(ckpt, proc)
        time.sleep(0.5)
        assert proc.poll() is None, "the run ended before it could be cut off"
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    # nothing of the run is in the first work tree's record folder but its (stale) lock
    left = [f for _, _, files in os.walk(first) for f in files]
    assert all(f.endswith(".lock") for f in left), left
    note = read_note(ckpt)
    assert note is not None and note["spec"] == SPEC.to_dict()
    assert note["records"] == str(first) and note["commit"] == source_commit()
    monkeypatch.setenv(CHECKPOINT_ENV, "0")
    capfd.readouterr()
    run_grid([SPEC], second, workers=1, progress=False, checkpoints=cache)
    assert "resuming from its checkpoint" in capfd.readouterr().err

    def strip(root: Path) -> dict:
        record = json.loads(Path(RecordStore(root).path(SPEC)).read_text())
        record.pop("checksum")
        record.pop("wall_time_s", None)
        record["extra"].pop("wall_time_s", None)
        return record
    assert strip(second) == strip(whole)
    assert not os.path.exists(ckpt) and read_note(ckpt) is None  # gone with the record


def test_the_first_save_says_where_the_checkpoint_went(tmp_path, capfd, monkeypatch):
    monkeypatch.setenv(CHECKPOINT_ENV, "0")
    run_grid([SPEC], tmp_path / "runs", workers=1, progress=False, checkpoints=tmp_path / "c")
    err = capfd.readouterr().err
    path = RecordStore(tmp_path / "runs", tmp_path / "c").checkpoint_path(SPEC)
    assert err.count("checkpoint saved to") == 1 and path in err
