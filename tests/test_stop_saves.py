"""A stop that saves first: SIGTERM or Ctrl-C while a checkpointed run trains lets it reach its
next save point and save there (pbmorl.core.checkpoint.request_stop, reproduce.grid.pool's
StopSignals and pool workers), so a run stopped between two periodic saves loses nothing; a
second signal, or a grace period without a save point, stops it at once."""

from __future__ import annotations

import os
import pickle
import signal
import subprocess
import time
from pathlib import Path

import pytest
from resume_helpers import (
    resume_matches,
    start_grid,
    swimmer_spec,
    wait_for_file,
)

from pbmorl.core.checkpoint import (
    Checkpoint,
    request_stop,
    stop_requested,
    stops_at_save_point,
)
from reproduce.grid.grid_progress import progress_path
from reproduce.grid.pool import STOP_GRACE_ENV, GridStopped, StopSignals
from reproduce.grid.runner import run_grid
from reproduce.grid.store import RecordStore

ROOT = Path(__file__).resolve().parents[1]
SPEC = swimmer_spec(60)  # a save point every 2 iterations, long enough to be stopped



def _ckpt(tmp_path: Path) -> Checkpoint:
    return Checkpoint(tmp_path / "run.ckpt", {"run": "test"}, every_s=3600.0)  # never due


def test_the_first_signal_makes_the_next_save_point_save_and_stop(tmp_path):
    ckpt = _ckpt(tmp_path)
    before = signal.getsignal(signal.SIGTERM)
    with StopSignals(immediate=True), stops_at_save_point(ckpt):
        try:
            os.kill(os.getpid(), signal.SIGTERM)  # handled: the run goes on to its save point
            time.sleep(0.1)
        except GridStopped:
            pytest.fail("the first SIGTERM stopped a checkpointed run before its save point")
        assert stop_requested() == "SIGTERM"
        assert not os.path.exists(ckpt.path)
        with pytest.raises(KeyboardInterrupt, match="checkpoint saved"):
            ckpt.maybe_save({"position": 7})
    with open(ckpt.path, "rb") as fh:
        assert pickle.load(fh)["state"] == {"position": 7}
    assert stop_requested() is None  # cleared with the grid's span
    assert signal.getsignal(signal.SIGTERM) is before
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # the grace alarm is off


def test_a_second_signal_stops_at_once(tmp_path):
    with StopSignals(immediate=True), stops_at_save_point(_ckpt(tmp_path)):
        os.kill(os.getpid(), signal.SIGTERM)
        with pytest.raises(GridStopped):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1)


def test_without_a_checkpointed_run_the_signal_stops_at_once():
    with StopSignals(immediate=True), stops_at_save_point(None):
        assert not request_stop("SIGTERM")
        with pytest.raises(GridStopped):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)


def test_no_save_point_within_the_grace_period_stops_at_once(tmp_path, monkeypatch):
    monkeypatch.setenv(STOP_GRACE_ENV, "0.2")
    t0 = time.monotonic()
    with StopSignals(immediate=True), stops_at_save_point(_ckpt(tmp_path)):
        os.kill(os.getpid(), signal.SIGTERM)
        with pytest.raises(GridStopped, match="SIGTERM"):
            while time.monotonic() - t0 < 30:
                time.sleep(0.01)
    assert time.monotonic() - t0 < 10


def test_a_bad_grace_period_is_refused(tmp_path, monkeypatch):
    monkeypatch.setenv(STOP_GRACE_ENV, "0")
    with StopSignals(immediate=True), stops_at_save_point(_ckpt(tmp_path)):
        with pytest.raises(ValueError, match=STOP_GRACE_ENV):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)


@pytest.fixture(scope="module")
def whole(tmp_path_factory) -> Path:
    """The uninterrupted run's record folder."""
    root = tmp_path_factory.mktemp("whole")
    run_grid([SPEC], root, workers=1, progress=False)
    return root


@pytest.mark.parametrize("workers", [1, 2], ids=["in-process", "pool-worker"])
def test_a_grid_stopped_by_sigterm_saves_and_resumes_to_the_uninterrupted_record(
        tmp_path, capfd, whole, workers):
    cut = tmp_path / "cut"
    store = RecordStore(cut)
    ckpt = store.checkpoint_path(SPEC)
    # no periodic save in this run's span: a checkpoint can only come from the stop
    proc = start_grid(SPEC, cut, "3600", workers, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_file(progress_path(ckpt), proc)  # the run trains
        os.kill(proc.pid, signal.SIGTERM)  # the driver only, as `kill PID` does
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=60)
    assert proc.returncode != 0, err
    assert os.path.exists(ckpt), err  # saved at the stop, not by the schedule
    assert not os.path.exists(store.path(SPEC))
    with open(ckpt, "rb") as fh:
        assert pickle.load(fh)["state"].it > 0  # iterations past the start
    resume_matches(SPEC, cut, whole, capfd)
