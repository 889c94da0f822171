"""The runner: a grid of runs, each stored once as a validated record, on a local pool or Ray.

A run is a :class:`~reproduce.grid.store.RunSpec`; its record (path, validation, atomic writes,
locks) is :class:`~reproduce.grid.store.RecordStore`'s, see :mod:`reproduce.grid.store`. Both, and
:data:`~reproduce.grid.store.RECORD_ROOT`, are re-exported here.

- **Cache.** A spec with a valid record is loaded, not rerun; one with an invalid record is rerun.
- **Locks.** A spec whose lock a live process (or another host) holds is respected: with
  ``locked="wait"`` (default) the grid runs everything else, then waits until that record
  appears (loaded) or the lock goes away (run here); with ``locked="skip"`` the spec is skipped
  and its result is None.
- **Stops.** ``"ok"`` and ``"diverged"`` (a non-finite loss: a final result) are stored. An
  interrupted run (Ctrl-C, or SIGTERM as ``kill`` and cluster schedulers send it) is not: a
  checkpointed run goes on to its next save point and saves there (a second signal, or a
  minute without one, stops it at once), the grid stops, locks are released, workers are
  ended (none outlives the driver: they also get SIGTERM when their parent process dies), and
  :class:`GridStopped` (a :class:`KeyboardInterrupt`, naming the signal) is raised; a rerun
  resumes with the runs still missing.
- **Executors** (:mod:`reproduce.grid.pool`). ``"local"``: a process pool (forkserver, else
  spawn) of ``workers`` processes; ``workers=1`` runs in this process. ``"ray"``: the same
  :func:`execute` as Ray tasks (one CPU each) on ``address`` (None: a local cluster, or the one
  ``ray.init`` already joined); needs the ``distributed`` extra, and the suite installed on every
  node. Only the driver writes records.
  Every run uses ``threads`` (1) torch and BLAS threads, and a config with a ``moppo`` part gets
  ``torch_threads`` = ``threads`` unless set, so records do not depend on the executor.
- **Order.** Runs start longest first (most training env steps; ties in the grid's order), so
  the long population runs do not come last on a worker (Graham's LPT rule, as ``--plan``
  schedules them); results are returned in the grid's order.
- **Progress.** A bar over the grid: runs done/total, training env steps done/total (the specs'
  budgets) and the time left, estimated from the env steps run so far, with each run in flight
  and how far it is (its bar's count, from a progress file beside its checkpoint in the cache
  folder; :mod:`reproduce.grid.grid_progress`).
"""

from __future__ import annotations

import contextlib
import copy
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import envs
from envs.batched import default_threads
from pbmorl.core.checkpoint import Checkpoint, stops_at_save_point
from pbmorl.core.interface import RunResult, RunStoppedError
from pbmorl.core.progress import progress_reported_to
from reproduce.grid import registry
from reproduce.grid.checkpoint_cache import write_note
from reproduce.grid.grid_progress import GridProgress, ProgressFile, progress_path
from reproduce.grid.machine import machine_info
from reproduce.grid.pool import (
    CHECK_S,
    GridStopped,
    InProcess,
    RunInterrupted,
    StopSignals,
    make_executor,
)
from reproduce.grid.store import RECORD_ROOT, RecordStore, RunSpec

__all__ = ["RECORD_ROOT", "RunSpec", "RunInterrupted", "GridError", "GridStopped", "RecordStore",
           "execute", "run_grid"]


class GridError(RuntimeError):
    """Some runs of a grid failed; the others were stored. ``failures`` lists (spec, error)."""

    def __init__(self, failures: list[tuple[RunSpec, BaseException]]) -> None:
        first_spec, first = failures[0]
        super().__init__(f"{len(failures)} run(s) failed; first: {first_spec.label()}: "
                         f"{type(first).__name__}: {first}")
        self.failures = failures


# ---------------------------------------------------------------------------- one run
def effective_config(spec: RunSpec, threads: int = 1) -> dict[str, Any]:
    """The config a run gets: ``spec.config`` with ``moppo.torch_threads`` = ``threads`` where the
    algorithm's config has a ``moppo`` part and the spec does not set it."""
    config = copy.deepcopy(spec.config)
    if registry.algorithm_class(spec.algorithm).uses_moppo():
        moppo = config.setdefault("moppo", {})
        if isinstance(moppo, dict):
            moppo.setdefault("torch_threads", threads)
    return config


CHECKPOINT_EVERY_S = 300.0  # seconds between a run's checkpoints ("every few minutes")
CHECKPOINT_ENV = "PBMORL_CHECKPOINT_EVERY_S"  # overrides it (0: after every unit of work)


def execute(spec: RunSpec, threads: int = 1, checkpoint: str | None = None,
            checkpoint_every_s: float | None = None, whole_machine: bool = False) -> RunResult:
    """Run ``spec`` here with ``threads`` torch/BLAS threads (restored afterwards), no progress.

    With ``whole_machine`` the run also trains its MOPPO slots' updates in two threads where this
    process may use two CPUs or more (:mod:`pbmorl.core.moppo.execution`; the same record); its
    physics already steps on every CPU this process may use.

    With ``checkpoint`` (a file path; the grid gives each run one in its checkpoint folder) an
    algorithm that declares ``checkpoints`` saves its state there every ``checkpoint_every_s``
    seconds (default :data:`CHECKPOINT_EVERY_S`, or the :data:`CHECKPOINT_ENV` variable) and a
    run that finds one resumes from it (:mod:`pbmorl.core.checkpoint`); a stop asked for while it
    trains (SIGTERM, Ctrl-C: :class:`reproduce.grid.pool.StopSignals`) waits for its next save
    point and saves there (:func:`pbmorl.core.checkpoint.stops_at_save_point`).

    Returns the result (status ``"ok"`` or ``"diverged"``) with the spec and the machine
    (:func:`reproduce.grid.machine.machine_info`) in ``extra``.

    Raises:
        RunInterrupted: the run was interrupted (Ctrl-C, the DM stopped).
    """
    import torch
    from threadpoolctl import threadpool_limits

    from pbmorl.core.moppo.execution import updating_in_threads, whole_machine_update_threads

    registry.check_run(spec.algorithm, spec.task_id, spec.preference)
    cls = registry.algorithm_class(spec.algorithm)
    task = envs.task_spec(spec.task_id)
    dm = registry.decision_maker(spec.preference, task.n_obj, task.kind)
    config = effective_config(spec, threads)
    kwargs: dict[str, Any] = {}
    if checkpoint is not None and cls.checkpoints:
        every = (float(os.environ.get(CHECKPOINT_ENV, CHECKPOINT_EVERY_S))
                 if checkpoint_every_s is None else checkpoint_every_s)
        kwargs["checkpoint"] = _checkpoint(spec, checkpoint, every)
    before = torch.get_num_threads()
    update = whole_machine_update_threads() if whole_machine else 1
    try:
        torch.set_num_threads(threads)
        with threadpool_limits(limits=threads), updating_in_threads(update):
            with _live_progress(checkpoint), stops_at_save_point(kwargs.get("checkpoint")):
                result = cls().run(spec.task_id, spec.run_budget, spec.seed,
                                   decision_maker=dm, config=config, progress=False, **kwargs)
    except RunStoppedError as err:
        if err.result.status != "diverged":
            raise RunInterrupted(f"{spec.label()}: {err}") from None
        result = err.result
    finally:
        torch.set_num_threads(before)
    result.extra["run_spec"] = spec.to_dict()
    result.extra["run_spec_hash"] = spec.spec_hash
    # records differ across CPU kinds; how the run used this machine (no number depends on it)
    result.extra["machine"] = {**machine_info(),
                               "threads": {"physics": default_threads(), "update": update}}
    return result


def _live_progress(checkpoint: str | None) -> Any:
    """Where a grid's run reports its bar's count (:mod:`reproduce.grid.grid_progress`): a progress
    file beside its checkpoint; nothing for a run without one."""
    if checkpoint is None:
        return contextlib.nullcontext()
    return progress_reported_to(ProgressFile(progress_path(checkpoint)))


def _checkpoint(spec: RunSpec, path: str, every_s: float) -> Checkpoint:
    """The run's checkpoint at ``path``, named by its spec; says so when it resumes and where
    its first save went."""
    def announce(message: str) -> None:
        print(f"{spec.label()}: {message}", file=sys.stderr, flush=True)

    def saved(count: int) -> None:
        if count == 1:
            announce(f"checkpoint saved to {path} (every {every_s:g} s; an interrupted run "
                     "resumes from it)")

    return Checkpoint(path, {"spec": spec.to_dict(), "hash": spec.spec_hash}, every_s,
                      announce=announce, on_save=saved)


# ---------------------------------------------------------------------------- the grid
def run_grid(specs: Sequence[RunSpec], root: str | os.PathLike = RECORD_ROOT,
             executor: str = "local", workers: int | None = None, address: str | None = None,
             progress: bool = True, locked: str = "wait",
             poll_s: float = 2.0, counts: dict[str, int] | None = None,
             checkpoints: str | os.PathLike | None = None,
             admit: Callable[[RunSpec], bool] | None = None,
             whole_machine: bool = False) -> list[RunResult | None]:
    """Run every spec not yet stored under ``root``; return the results in spec order.

    Args:
        specs: the grid (duplicates run once).
        root: the record folder.
        executor: ``"local"`` or ``"ray"`` (see the module docstring); a script using the pool
            needs the ``if __name__ == "__main__":`` guard (spawn/forkserver).
        workers: processes / concurrent Ray tasks (None: the usable CPUs / the cluster's CPUs).
        address: the Ray cluster (``ray.init(address=...)``); None starts a local one.
        progress: show the grid's progress bar.
        locked: ``"wait"`` or ``"skip"`` for specs a live process holds the lock of.
        poll_s: seconds between checks on such specs.
        counts: if given, filled with ``loaded`` (runs loaded from valid records, including
            ones another driver finished meanwhile) and ``trained`` (runs run here).
        checkpoints: the folder of the runs' in-run checkpoints (None: ``PBMORL_CHECKPOINTS``,
            else the user's cache folder; :mod:`reproduce.grid.checkpoint_cache`).
        admit: asked for each missing run when a worker is free to start it: False leaves it
            for a later part of the grid (its result is None; ``counts["deferred"]``), e.g.
            a run whose estimate no longer fits before a deadline (``--within``).
        whole_machine: one run at a time in this process on every CPU it may use (physics
            threads, and MOPPO's update in two threads; :func:`execute`): for runs too long for
            one core. Needs ``executor="local"`` and ``workers`` None or 1; the same records.

    Returns:
        One result per spec (None for a spec skipped under ``locked="skip"``).

    Raises:
        GridStopped: the grid was interrupted by SIGINT or SIGTERM (a KeyboardInterrupt;
            finished runs are stored, locks released, workers ended; resume by rerun).
        GridError: some runs raised (the others are stored).
    """
    if locked not in ("wait", "skip"):
        raise ValueError(f"locked must be 'wait' or 'skip', got {locked!r}")
    if whole_machine:
        make_executor(executor, workers, address, execute, whole_machine=True)  # its errors first
    unique = list(dict.fromkeys(specs))
    for s in unique:
        registry.check_run(s.algorithm, s.task_id, s.preference)
    store = RecordStore(root, checkpoints)
    results: dict[RunSpec, RunResult] = {}
    for s in unique:
        r = store.load(s)
        if r is not None:
            results[s] = r
            store.tidy(s)
    bar = GridProgress(unique, results, progress)
    # longest first (training env steps; ties in grid order): a shorter makespan over the
    # workers than the grid's own order, where the long population runs would come last
    todo = sorted((s for s in unique if s not in results), key=lambda s: -s.total_env_steps)
    failures: list[tuple[RunSpec, BaseException]] = []
    deferred: list[RunSpec] = []
    try:
        if todo:
            _run_todo(todo, store, results, failures, bar, executor, workers, address,
                      locked, poll_s, _Admission(admit, deferred), whole_machine)
    finally:
        bar.bar.close()
        if counts is not None:
            counts.update(loaded=bar.loaded, trained=bar.trained, deferred=len(deferred))
    if failures:
        raise GridError(failures)
    return [results.get(s) for s in specs]


class _Admission:
    """Whether a missing run may start now (``admit``; None: always); the runs refused are
    appended to ``deferred``."""

    def __init__(self, admit: Callable[[RunSpec], bool] | None, deferred: list[RunSpec]) -> None:
        self.admit, self.deferred = admit, deferred

    def __call__(self, spec: RunSpec) -> bool:
        if self.admit is None or self.admit(spec):
            return True
        self.deferred.append(spec)
        return False


def _run_todo(todo: list[RunSpec], store: RecordStore, results: dict, failures: list,
              bar: GridProgress, executor: str, workers: int | None, address: str | None,
              locked: str, poll_s: float, admit: _Admission, whole_machine: bool = False
              ) -> None:
    """Run ``todo`` on a new executor, ending its workers however the grid stops."""
    ex = make_executor(executor, workers, address, execute, whole_machine)
    interrupted = True
    try:
        with StopSignals(immediate=type(ex) is InProcess) as stop:
            _schedule(todo, store, ex, results, failures, bar, locked, poll_s, stop.check,
                      admit)
        interrupted = False
    except GridStopped:
        raise
    except (RunInterrupted, KeyboardInterrupt) as err:
        # a run stopped by Ctrl-C in this process (workers=1) comes back as RunInterrupted
        raise GridStopped(StopSignals.last or "SIGINT") from err
    finally:
        ex.close(interrupted)


def _schedule(todo: list[RunSpec], store: RecordStore, ex: Any, results: dict, failures: list,
              bar: GridProgress, locked: str, poll_s: float,
              check: Any = lambda: None, admit: Callable[[RunSpec], bool] = lambda _: True
              ) -> None:
    """Keep ``ex``'s slots busy with ``todo`` (longest first) until every run is stored, failed,
    deferred or, under ``locked="skip"``, held elsewhere."""
    pending, waiting = deque(todo), []
    inflight: dict[Any, RunSpec] = {}
    try:
        while pending or inflight or waiting:
            check()
            while pending and len(inflight) < ex.slots:
                s = pending.popleft()
                if _settled(s, store, results, bar) or not admit(s):  # not admitted: left
                    continue                                          # for a later part
                if not store.lock(s):
                    if locked == "wait":
                        waiting.append(s)
                elif _settled(s, store, results, bar):  # finished just before the lock
                    store.unlock(s)
                else:
                    _submit(s, store, ex, inflight, bar)
            bar.poll({s: progress_path(store.checkpoint_path(s)) for s in inflight.values()})
            if inflight:
                _collect(ex, inflight, store, results, failures, bar,
                         min(poll_s, CHECK_S) if waiting else CHECK_S)
            still = []
            for s in waiting:
                if not _settled(s, store, results, bar):
                    (still if store.held(s) else pending).append(s)
            waiting = still
            if waiting and not pending and not inflight:
                time.sleep(poll_s)
    finally:
        for s in inflight.values():
            store.unlock(s)


def _settled(s: RunSpec, store: RecordStore, results: dict, bar: GridProgress) -> bool:
    """Whether another process finished ``s`` meanwhile (its record loaded into ``results``)."""
    if (r := store.load(s, warn=False)) is None:
        return False
    results[s] = r
    bar.done(s, ran=False)
    return True


def _submit(s: RunSpec, store: RecordStore, ex: Any, inflight: dict, bar: GridProgress
            ) -> None:
    """Start the locked run ``s`` on ``ex`` (its checkpoint note first); unlock it on failure.
    The bar follows the run's progress file meanwhile (an in-process run returns only at its
    end)."""
    try:
        if registry.algorithm_class(s.algorithm).checkpoints:
            write_note(store.checkpoint_path(s), s, store.root)
        live = {t: progress_path(store.checkpoint_path(t)) for t in [*inflight.values(), s]}
        # only an in-process run blocks here; a pool's submit returns at once
        with bar.watching(live) if type(ex) is InProcess else contextlib.nullcontext():
            inflight[ex.submit(s, store.checkpoint_path(s))] = s
    except BaseException:
        store.unlock(s)
        raise


def _collect(ex: Any, inflight: dict, store: RecordStore, results: dict, failures: list,
             bar: GridProgress, timeout_s: float) -> None:
    """Wait up to ``timeout_s`` for runs in flight; store each finished one, note each failure."""
    for h in ex.wait(list(inflight), timeout_s):
        s = inflight[h]  # still in flight (its lock released on a stop) until saved
        try:
            r = ex.result(h)
        except RunInterrupted:
            raise
        except Exception as err:
            failures.append((s, err))
        else:
            store.save(s, r)
            results[s] = r
            bar.done(s)
        store.unlock(s)
        del inflight[h]
