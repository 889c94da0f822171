"""``python -m reproduce.status``: each run's state from its files (record, lock, checkpoint,
progress), on a hand-made record folder."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import pytest

from reproduce.grid import status


def _touch(path, text="{}"):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as fh:
        fh.write(text)


def _lock(path, pid):
    _touch(path, json.dumps({"host": socket.gethostname(), "pid": pid, "time": 0}))


def test_each_run_gets_its_state(tmp_path):
    records, cache = tmp_path / "runs", tmp_path / "cache"  # checkpoints outside the tree
    base = records / "go2-walk" / "PBMORL" / "Go2-v0"
    kept = cache / "go2-walk" / "PBMORL" / "Go2-v0"
    _touch(str(base / "high_s0_a.json"))  # finished
    _lock(str(base / "moderate_s0_a.json.lock"), os.getpid())  # a live holder: running
    _touch(str(kept / "moderate_s0_a.ckpt"), "x" * 2_000_000)
    _touch(str(kept / "moderate_s0_a.ckpt.progress"), json.dumps(
        {"done": 3, "total": 4, "time": 7200.0, "first_done": 1, "first_time": 0.0}))
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    _lock(str(base / "stationary_s0_a.json.lock"), int(dead.stdout))  # its process is gone
    _touch(str(kept / "stationary_s0_a.ckpt"))  # interrupted: resumes from here
    _touch(str(kept / "stationary_s0_a.ckpt.json"), json.dumps({"commit": "ab" * 20}))
    # cut off in another clone's session: only its checkpoint is left, in the cache
    _touch(str(kept / "high_s1_a.ckpt"))
    _touch(str(kept / "high_s1_a.ckpt.json"), json.dumps({"commit": "cd" * 20 + "+dirty"}))
    _lock(str(records / "smoke" / "RA" / "MO-Swimmer-v2" / "none_s1_b.json.lock"),
          int(dead.stdout))  # no checkpoint: starts afresh
    _touch(str(base / "low_s0_a.ckpt"))  # beside a record: not where checkpoints live
    runs = {r.name.rsplit(os.sep, 1)[1]: r for r in status.scan(str(records), str(cache))}
    assert {k: r.state for k, r in runs.items()} == {
        "high_s0_a": "finished", "moderate_s0_a": "running",
        "stationary_s0_a": "interrupted", "high_s1_a": "interrupted",
        "none_s1_b": "stale lock"}
    text = status.report(list(runs.values()))
    assert "stationary_s0_a: progress unknown; checkpoint 0 MB, saved 0 min ago; resumes " \
           "with the code of commit abababababab (e.g. in `git worktree add DIR " \
           "abababababab`)" in text
    assert "high_s1_a: progress unknown; checkpoint 0 MB, saved 0 min ago; resumes with " \
           "the code of commit cdcdcdcdcdcd and its uncommitted changes" in text
    del runs["high_s1_a"]
    assert runs["moderate_s0_a"].fraction == 0.75
    assert runs["moderate_s0_a"].checkpoint_bytes == 2_000_000
    text = status.report(list(runs.values()))
    assert "go2-walk: 1 finished, 1 running, 1 interrupted" in text
    assert runs["moderate_s0_a"].left_s == 3600.0  # 2 units in 2 h: the last one in 1 h
    assert ("running     PBMORL/Go2-v0/moderate_s0_a: 75% done; ~1.0 h left at its speed so far; "
            "checkpoint 2 MB") in text
    assert "smoke: 1 stale lock" in text
    assert "smoke" not in status.report(list(runs.values()), ["go2-walk"])


def test_a_missing_folder_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        status.main(["--runs", str(tmp_path / "nope")])
    assert exit_info.value.code == 2
    assert "no such folder" in capsys.readouterr().err
