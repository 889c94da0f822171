"""Where a grid's runs go: in this process, a local process pool or Ray tasks (the executors
:func:`reproduce.grid.runner.run_grid` schedules on), the pool workers' setup (their CPU shares,
one BLAS thread, SIGTERM when the parent dies) and the signals that stop a grid.

Every executor runs a spec through the ``run`` it is given (the runner's
:func:`~reproduce.grid.runner.execute`), so this module does not import the runner. Its
:class:`RunInterrupted` and :class:`GridStopped` are re-exported by :mod:`reproduce.grid.runner`.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as wait_futures
from typing import Any

from envs.batched import default_threads
from pbmorl.core.checkpoint import clear_stop_request, request_stop, stop_requested
from pbmorl.core.interface import RunResult
from reproduce.grid.store import RunSpec

__all__ = ["RunInterrupted", "GridStopped", "StopSignals", "CHECK_S", "STOP_GRACE_S",
           "STOP_GRACE_ENV", "stop_grace_s", "THREAD_ENV", "cpu_share",
           "init_worker", "InProcess", "LocalPool", "RayPool", "make_executor"]

Run = Callable[..., RunResult]  # run(spec, checkpoint=path): one run here, its result


class RunInterrupted(RuntimeError):
    """A run was interrupted (its partial result is not stored); picklable, unlike
    :class:`~pbmorl.core.interface.RunStoppedError`."""


class GridStopped(KeyboardInterrupt):
    """The grid was stopped by a signal (``signal_name``: ``"SIGINT"`` or ``"SIGTERM"``);
    finished records are kept and locks released."""

    def __init__(self, signal_name: str = "SIGINT") -> None:
        super().__init__(signal_name)
        self.signal_name = signal_name


THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def cpu_share(cpus: Sequence[int], workers: int, index: int) -> list[int]:
    """The CPUs of worker ``index`` of ``workers`` over ``cpus``: contiguous equal shares (the
    first ``len(cpus) % workers`` shares one CPU larger); all of them when workers outnumber
    CPUs."""
    cpus = sorted(cpus)
    if workers > len(cpus):
        return cpus
    size, extra = divmod(len(cpus), workers)
    i = index % workers
    start = i * size + min(i, extra)
    return cpus[start:start + size + (i < extra)]


def _worker_stop(_signum: int, _frame: Any) -> None:
    """A pool worker's SIGTERM (the driver ending its pool, or the parent's death): a
    checkpointed run here stops at its next save point with its checkpoint saved
    (:func:`pbmorl.core.checkpoint.request_stop`; the runner returns it as
    :class:`RunInterrupted`), or ends after :func:`stop_grace_s` seconds; a worker with no such
    run, or a second SIGTERM, ends at once."""
    if stop_requested() is None and _stop_at_save_point("SIGTERM", _worker_end) is not None:
        return
    _worker_end()


def _stop_at_save_point(name: str, overdue: Callable[..., None]) -> tuple[float, Any] | None:
    """Ask the checkpointed run here to stop at its next save point
    (:func:`pbmorl.core.checkpoint.request_stop`) and arm SIGALRM to call ``overdue`` after
    :func:`stop_grace_s` seconds; returns (the grace, SIGALRM's previous handler), or None,
    arming nothing, where no such run trains or there is no SIGALRM (Windows)."""
    import signal
    if not hasattr(signal, "SIGALRM") or not request_stop(name):
        return None
    grace = stop_grace_s()
    previous = signal.signal(signal.SIGALRM, overdue)
    signal.setitimer(signal.ITIMER_REAL, grace)
    return grace, previous


def _worker_end(*_: Any) -> None:
    """End this worker as SIGTERM's default action does."""
    import signal
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.kill(os.getpid(), signal.SIGTERM)


def init_worker(counter: Any = None, workers: int = 0) -> None:
    """Pool worker setup: Ctrl-C is the driver's to handle (it ends the workers with SIGTERM,
    which lets a checkpointed run save at its next save point first: :func:`_worker_stop`); on
    Linux a worker also gets SIGTERM when its parent (the pool's server process) dies, so a
    driver killed outright leaves no worker computing on for long. With ``counter`` (a shared
    int) the worker keeps to its share of the CPUs (:func:`cpu_share`), so its physics threads
    (one per CPU it may use, ``envs.batched.default_threads``) do not contend with the other
    workers': two Go2 PBMORL runs side by side, each with 2 physics threads on 2 cores, trained
    at 0.72 of the rate their one-core speed check predicts. Physics threads do not change
    records (tested)."""
    import signal
    if counter is not None and hasattr(os, "sched_setaffinity"):
        with counter.get_lock():
            index, counter.value = counter.value, counter.value + 1
        os.sched_setaffinity(0, cpu_share(os.sched_getaffinity(0), workers, index))
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_stop)
    os.environ.update(THREAD_ENV)
    try:
        import ctypes
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: the driver's stop still ends the workers
        pass


STOP_GRACE_S = 60.0  # seconds a stopping run may take to reach its next save point
STOP_GRACE_ENV = "PBMORL_STOP_GRACE_S"  # overrides it


def stop_grace_s() -> float:
    """:data:`STOP_GRACE_S`, or the :data:`STOP_GRACE_ENV` variable's value (seconds, > 0)."""
    value = float(os.environ.get(STOP_GRACE_ENV, STOP_GRACE_S))
    if not value > 0:
        raise ValueError(f"{STOP_GRACE_ENV} must be a number of seconds > 0, got {value!r}")
    return value


class StopSignals:
    """In the main thread, turn SIGTERM and SIGINT into a stop of the grid for its span, restoring
    the previous handlers afterwards.

    With ``immediate`` (runs in this process) the handler stops the running run: on the first
    signal, where a checkpointed run trains (:func:`pbmorl.core.checkpoint.request_stop`), at its
    next save point with a checkpoint saved, so its work since the last periodic save is kept;
    :class:`GridStopped` is raised at once on a second signal, after :func:`stop_grace_s` seconds
    without a save point (SIGALRM), or where no checkpointed run trains. Otherwise the handler
    only records the request and the scheduler raises at its next check (at most ``CHECK_S``
    later), so a stop never lands inside the pool's own bookkeeping (a worker half started would
    outlive it)."""

    last: str | None = None  # the last signal turned into a stop (a run may catch the raise)

    def __init__(self, immediate: bool) -> None:
        self.immediate = immediate
        self.requested: str | None = None

    def __enter__(self) -> StopSignals:
        import signal
        import threading
        StopSignals.last = None
        self.saved: dict[int, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGINT):
                self.saved[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, _frame: Any) -> None:
        import signal
        name = signal.Signals(signum).name
        first = self.requested is None
        StopSignals.last = self.requested = self.requested or name
        if not self.immediate:
            return
        armed = _stop_at_save_point(name, self._overdue) if first else None
        if armed is not None:
            grace, previous = armed
            self.saved.setdefault(signal.SIGALRM, previous)
            print(f"{name}: the run stops at its next save point, its checkpoint saved (within "
                  f"{grace:g} s; {name} again stops it now)", file=sys.stderr, flush=True)
            return
        raise GridStopped(name)

    def _overdue(self, _signum: int, _frame: Any) -> None:
        """The grace period ran out before a save point: stop now."""
        raise GridStopped(self.requested or "SIGTERM")

    def check(self) -> None:
        """Raise :class:`GridStopped` if a stop was requested."""
        if self.requested:
            raise GridStopped(self.requested)

    def __exit__(self, *_: Any) -> None:
        import signal
        if signal.SIGALRM in self.saved:
            signal.setitimer(signal.ITIMER_REAL, 0)
        clear_stop_request()
        for sig, handler in self.saved.items():
            signal.signal(sig, handler)


CHECK_S = 0.5  # seconds between the scheduler's checks for a requested stop


class InProcess:
    """Runs each submitted spec at once, here (``workers=1``), through ``run``."""

    slots = 1

    def __init__(self, run: Run, whole_machine: bool = False) -> None:
        self.run, self.whole_machine = run, whole_machine

    def submit(self, spec: RunSpec, checkpoint: str | None = None) -> Future:
        future: Future = Future()
        try:
            future.set_result(self.run(spec, checkpoint=checkpoint,
                                       whole_machine=self.whole_machine))
        except Exception as err:  # RunInterrupted and KeyboardInterrupt propagate
            if isinstance(err, RunInterrupted):
                raise
            future.set_exception(err)
        return future

    def wait(self, handles: list, timeout: float | None) -> list:
        return list(wait_futures(handles, timeout=timeout, return_when=FIRST_COMPLETED).done)

    def result(self, handle: Future) -> RunResult:
        return handle.result()

    def close(self, interrupted: bool) -> None:
        return None


class LocalPool(InProcess):
    """A process pool of ``workers`` (forkserver, else spawn), each keeping to its CPU share."""

    def __init__(self, workers: int, run: Run) -> None:
        self.run = run
        methods = mp.get_all_start_methods()
        ctx = mp.get_context("forkserver" if "forkserver" in methods else "spawn")
        if "forkserver" in methods:
            ctx.set_forkserver_preload(["reproduce.grid.runner"])  # run's module, preloaded
        self.slots = workers
        self.pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=init_worker,
                                        initargs=(ctx.Value("i", 0), workers))

    def submit(self, spec: RunSpec, checkpoint: str | None = None) -> Future:
        return self.pool.submit(self.run, spec, checkpoint=checkpoint)

    def close(self, interrupted: bool) -> None:
        if interrupted:
            for proc in list(getattr(self.pool, "_processes", {}).values()):
                proc.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)


def ray_execute(run: Run, spec: RunSpec, checkpoint: str | None = None) -> RunResult:
    """A Ray task: ``run(spec)`` with one thread per BLAS library."""
    os.environ.update(THREAD_ENV)
    return run(spec, checkpoint=checkpoint)


class RayPool:
    """Ray tasks of one CPU each on ``address`` (None: a local cluster, or the one joined)."""

    def __init__(self, workers: int | None, address: str | None, run: Run) -> None:
        self.run = run
        try:
            import ray
        except ImportError as err:
            raise ImportError("executor 'ray' needs Ray: pip install 'pbmorl-suite[distributed]' "
                              "(the distributed extra)") from err
        self.ray, self.owned = ray, not ray.is_initialized()
        if self.owned:
            ray.init(address=address, include_dashboard=False, log_to_driver=False,
                     num_cpus=workers if address is None else None,
                     runtime_env={"env_vars": dict(THREAD_ENV)})
        self.task = ray.remote(num_cpus=1, max_retries=0)(ray_execute)
        self.slots = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        self.refs: set = set()

    def submit(self, spec: RunSpec, checkpoint: str | None = None) -> Any:
        ref = self.task.remote(self.run, spec, checkpoint)
        self.refs.add(ref)
        return ref

    def wait(self, handles: list, timeout: float | None) -> list:
        return self.ray.wait(handles, num_returns=1, timeout=timeout)[0]

    def result(self, handle: Any) -> RunResult:
        self.refs.discard(handle)
        return self.ray.get(handle)

    def close(self, interrupted: bool) -> None:
        for ref in self.refs if interrupted else ():
            self.ray.cancel(ref, force=True)
        if self.owned:
            self.ray.shutdown()


def make_executor(kind: str, workers: int | None, address: str | None, run: Run,
                  whole_machine: bool = False) -> Any:
    """The executor ``kind`` names (``"local"``: in this process for one worker, else a pool;
    ``"ray"``), running each spec through ``run``; with ``whole_machine``, in this process with
    ``run(..., whole_machine=True)`` (``kind`` must be local and ``workers`` None or 1)."""
    if whole_machine:  # one run at a time, here, on every CPU this process may use
        if kind != "local" or (workers or 1) != 1:
            raise ValueError("a grid on the whole machine runs one run at a time in this "
                             f"process: executor 'local' and workers 1, got {kind!r} and "
                             f"{workers!r}")
        return InProcess(run, whole_machine=True)
    if kind == "ray":
        return RayPool(workers, address, run)
    if kind != "local":
        raise ValueError(f"executor must be 'local' or 'ray', got {kind!r}")
    n = workers or default_threads()
    return InProcess(run) if n == 1 else LocalPool(n, run)
