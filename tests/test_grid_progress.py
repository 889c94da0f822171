"""Live progress of a grid's runs: bars report to a process's sink, runs write progress files
beside their checkpoints, and the grid bar counts the in-flight runs' fractions."""

from __future__ import annotations

import json
import os
import threading
import time

import pytest

from pbmorl.core.progress import progress_bar, progress_reported_to
from pbmorl.core.run import resumed_bar
from reproduce.grid import grid_progress
from reproduce.grid.grid_progress import (
    GridProgress,
    ProgressFile,
    progress_path,
    read_fraction,
    seconds_left,
)
from reproduce.grid.runner import RecordStore, RunSpec, execute, run_grid

SWIM = {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 1,
        "torch_threads": 1}


def test_bars_report_to_the_sink_only_inside_the_context():
    seen: list[tuple[int, int]] = []
    with progress_reported_to(lambda d, t: seen.append((d, t))):
        bar = progress_bar(5, "x", enabled=False)
        bar.update()
        bar.update(2)
        bar.close()
        resumed_bar(10, "y", enabled=False, done=3).close()  # a resumed run starts at 3
    assert seen == [(1, 5), (3, 5), (3, 10)]
    after = progress_bar(5, "z", enabled=False)
    after.update()  # no sink any more: nothing reported
    assert seen == [(1, 5), (3, 5), (3, 10)]


def test_progress_file_is_throttled_but_writes_the_last_unit(tmp_path):
    path = str(tmp_path / "run.ckpt.progress")
    sink = ProgressFile(path, every_s=3600.0)
    sink(1, 4)
    assert read_fraction(path) == 0.25
    sink(2, 4)  # within the hour: skipped
    assert read_fraction(path) == 0.25
    sink(4, 4)  # the end is always written
    assert read_fraction(path) == 1.0
    assert read_fraction(str(tmp_path / "missing")) is None
    (tmp_path / "bad").write_text("{not json")
    assert read_fraction(str(tmp_path / "bad")) is None
    (tmp_path / "zero").write_text(json.dumps({"done": 0, "total": 0}))
    assert read_fraction(str(tmp_path / "zero")) is None


def _spec(seed: int, steps: int = 512) -> RunSpec:
    return RunSpec("MOMPO", "MO-Swimmer-v2", "f1", seed, "test", steps, {"moppo": SWIM})


def test_grid_bar_counts_the_fractions_of_runs_in_flight(tmp_path, monkeypatch):
    monkeypatch.setattr(grid_progress, "READ_EVERY_S", 0.0)
    a, b = _spec(0, 1000), _spec(1, 3000)
    bar = GridProgress([a, b], [], on=False)
    pa, pb = str(tmp_path / "a"), str(tmp_path / "b")
    ProgressFile(pa, every_s=0.0)(1, 4)  # a resumed run first seen at 25 %
    bar.poll({a: pa, b: pb})  # b has no file yet
    assert bar.live == {a: (0.25, 0.25)}
    ProgressFile(pa, every_s=0.0)(3, 4)
    ProgressFile(pb, every_s=0.0)(1, 3)
    bar.poll({a: pa, b: pb})
    assert bar.live == {a: (0.25, 0.75), b: (pytest.approx(1 / 3), pytest.approx(1 / 3))}
    bar.done(a)
    assert bar.steps == 1000 and bar.ran == 750  # only what ran in this process counts as speed
    assert set(bar.live) == {b}
    bar.bar.close()


def test_a_grid_run_writes_its_progress_file_and_the_store_removes_it(tmp_path):
    spec = _spec(2)
    store = RecordStore(str(tmp_path))
    ckpt = store.checkpoint_path(spec)
    os.makedirs(os.path.dirname(ckpt), exist_ok=True)
    result = execute(spec, checkpoint=ckpt)
    assert read_fraction(progress_path(ckpt)) == 1.0  # every unit of the run's bar done
    store.save(spec, result)
    assert not os.path.exists(progress_path(ckpt)) and not os.path.exists(ckpt)
    run_grid([_spec(3)], str(tmp_path), workers=1, progress=False)
    assert not [p for p in os.listdir(os.path.dirname(ckpt)) if p.endswith(".progress")]


def test_time_left_is_the_units_left_at_this_process_speed(tmp_path, monkeypatch):
    path = str(tmp_path / "run.ckpt.progress")
    clock = iter([1000.0, 1000.0, 1100.0, 1100.0])  # first report, its write; 100 s later
    monkeypatch.setattr(grid_progress.time, "time", lambda: next(clock))
    sink = ProgressFile(path, every_s=0.0)
    sink(20, 100)  # a resumed run: 20 units done before this process
    assert seconds_left(path) is None  # no unit done here yet
    sink(30, 100)  # 10 units in 100 s: 70 left take 700 s
    assert seconds_left(path) == pytest.approx(700.0)
    assert seconds_left(str(tmp_path / "missing")) is None


def test_the_bar_follows_a_run_that_blocks_the_scheduler(tmp_path, monkeypatch):
    """An in-process run (workers=1) returns only at its end: the watcher thread reads its
    progress file meanwhile, so the bar moves while the run is still going."""
    monkeypatch.setattr(grid_progress, "READ_EVERY_S", 0.01)
    a = _spec(0, 1000)
    bar = GridProgress([a], [], on=False)
    path = str(tmp_path / "a")
    sink = ProgressFile(path, every_s=0.0)
    with bar.watching({a: path}):  # the body stands for the blocking run
        sink(1, 4)
        deadline = time.monotonic() + 10.0
        while a not in bar.live and time.monotonic() < deadline:
            time.sleep(0.01)
        assert bar.live[a][1] == 0.25
        sink(3, 4)
        while bar.live[a][1] < 0.75 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert bar.live[a][1] == 0.75
    threads = [t.name for t in threading.enumerate()]
    assert "grid-progress" not in threads  # the watcher ends with the run
    bar.bar.close()
