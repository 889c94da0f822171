"""Issue 19's grid safety, with real processes where it matters: SIGTERM and Ctrl-C stop a grid
with one line, no worker left and no lock left; partial grids never overwrite a whole grid's
outputs; a hand-edited record fails its checksum and is rerun; the run count line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import uuid

import numpy as np
import pytest

from pbmorl.core.interface import Budget, RunResult
from reproduce.grid.budgets import get_budget
from reproduce.grid.experiments import EXPERIMENTS
from reproduce.grid.store import RecordStore, content_checksum

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _marked_pids(marker: str) -> list[int]:
    """Processes whose environment carries ``marker`` (the grid's driver and its workers)."""
    pids = []
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/environ", "rb") as fh:
                if marker.encode() in fh.read():
                    pids.append(int(name))
        except OSError:
            continue
    return pids


def _start_grid(tmp_path, workers: int):
    marker = f"PBMORL_TEST_GRID={uuid.uuid4().hex}"
    env = {**os.environ, "PBMORL_TEST_GRID": marker.split("=")[1], "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "reproduce.table6", "--budget", "smoke", "--only",
           "MO-Swimmer-v2", "--workers", str(workers), "--runs", str(tmp_path / "runs"),
           "--out", str(tmp_path / "out"), "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    return proc, marker


def _wait_for_a_lock(tmp_path, proc, timeout=120.0) -> None:
    t0 = time.time()
    while time.time() - t0 < timeout:
        locks = list((tmp_path / "runs").rglob("*.lock")) if (tmp_path / "runs").exists() else []
        if locks:
            return
        if proc.poll() is not None:
            raise AssertionError(f"grid ended early: {proc.communicate()}")
        time.sleep(0.2)
    raise AssertionError("no run started")


@pytest.mark.parametrize(("sig", "workers", "code"), [(signal.SIGTERM, 2, 143),
                                                      (signal.SIGINT, 1, 130)])
def test_a_signal_stops_the_grid_cleanly(tmp_path, sig, workers, code):
    proc, marker = _start_grid(tmp_path, workers)
    _wait_for_a_lock(tmp_path, proc)
    time.sleep(1.0)  # let the workers get into their runs
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == code, (out, err)
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"stopped by {signal.Signals(sig).name}: ") and "resume with: " in last
    assert "Traceback" not in err and "leaked semaphore" not in err
    # no process of the grid outlives it, and no lock is left behind
    t0 = time.time()
    while _marked_pids(marker) and time.time() - t0 < 10:
        time.sleep(0.2)
    assert _marked_pids(marker) == []
    assert list((tmp_path / "runs").rglob("*.lock")) == []
    # every record kept is a finished, valid run
    for path in (tmp_path / "runs").rglob("*.json"):
        record = json.loads(path.read_text())
        assert record["status"] in ("ok", "diverged") and "checksum" in record


def _fake_records(root, specs) -> None:
    store = RecordStore(root)
    for s in specs:
        F = np.array([[9000.0 - 100 * s.seed, 10.0], [10.0, 9000.0]])
        r = RunResult(s.algorithm, s.task_id, s.seed, s.run_budget, {}, F, np.full_like(F, 0.5))
        r.extra.update({"run_spec": s.to_dict(), "run_spec_hash": s.spec_hash})
        store.save(s, r)


def test_partial_grid_never_overwrites_the_whole_grid_and_counts_runs(tmp_path, capsys):
    from reproduce import table6
    smoke = get_budget("smoke")
    specs = EXPERIMENTS["table6"].specs(smoke, [0], only=["MO-Swimmer-v2"])
    _fake_records(tmp_path / "runs", specs)
    out = tmp_path / "out"
    out.mkdir()
    (out / "table6.csv").write_text("the whole grid's table\n")
    code = table6.main(["--budget", "smoke", "--only", "MO-Swimmer-v2", "--runs",
                        str(tmp_path / "runs"), "--out", str(out), "--no-progress"])
    assert code == 0
    assert (out / "table6.csv").read_text() == "the whole grid's table\n"
    assert (out / "partial" / "table6.csv").exists()
    md = (out / "partial" / "table6.md").read_text()
    assert "**Partial grid**: --only MO-Swimmer-v2" in md
    assert f"records under `{tmp_path / 'runs'}/smoke/`" in md  # the folder actually used
    printed = capsys.readouterr().out
    assert f"{len(specs)} runs: 0 trained, {len(specs)} loaded from records" in printed


def test_a_hand_edited_record_fails_its_checksum_and_is_rerun(tmp_path):
    spec = EXPERIMENTS["table6"].specs(get_budget("smoke"), [0], only=["MO-Swimmer-v2"])[0]
    _fake_records(tmp_path, [spec])
    store = RecordStore(tmp_path)
    assert store.load(spec) is not None
    path = store.path(spec)
    with open(path) as fh:
        record = json.load(fh)
    assert record["checksum"] == content_checksum(record)
    record["ep_objectives"][0][0] = 9999.0  # a better result typed in by hand
    with open(path, "w") as fh:
        json.dump(record, fh)
    with pytest.warns(RuntimeWarning, match="does not match its checksum"):
        assert store.load(spec) is None
    del record["checksum"]
    with open(path, "w") as fh:
        json.dump(record, fh)
    with pytest.warns(RuntimeWarning, match="no content checksum"):
        assert store.load(spec) is None
    assert Budget(1) != spec.run_budget  # the spec's budget is the smoke B, paper protocol


def test_all_passes_each_module_only_its_own_tasks(tmp_path, capsys):
    from reproduce import all as all_mod
    code = all_mod.main(["--budget", "smoke", "--no-run", "--only", "MO-Swimmer-v2", "--runs",
                         str(tmp_path / "runs"), "--out", str(tmp_path / "out"), "--no-progress",
                         "--skip", "fig6", "fig7", "fig8", "fig10", "fig11", "fig12", "fig13",
                         "fig14"])
    printed = capsys.readouterr().out
    assert code == 0
    # Table 2 (Humanoid, MMSD), Fig. 3 and the Go2 modules have no Swimmer: skipped, not failed
    for name in ("table2", "fig3", "table1", "table13", "fig2"):
        assert f"=== reproduce.{name}: skipped (none of its tasks in --only)" in printed
    assert "=== reproduce.table6 --budget smoke" in printed and "--only MO-Swimmer-v2" in printed


def test_atomic_write_keeps_the_old_file_when_a_write_fails(tmp_path):
    from pbmorl.core.atomic import atomic_write
    path = tmp_path / "sub" / "record.json"
    atomic_write(path, lambda fh: fh.write("old"))
    assert path.read_text() == "old"

    def torn(fh):
        fh.write("half a rec")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(path, torn)
    assert path.read_text() == "old" and os.listdir(path.parent) == ["record.json"]
    atomic_write(path, lambda fh: fh.write(b"\x00new"), binary=True)
    assert path.read_bytes() == b"\x00new"
