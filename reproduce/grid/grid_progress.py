"""The grid's progress bar, with the live progress of the runs in flight.

:class:`GridProgress` shows runs done/total, training env steps done/total (the specs' budgets)
and the time left. Runs last hours at the larger budgets, so the bar does not wait for them to
finish: each run in a worker process writes its progress bar's count to a small file beside its
checkpoint (:class:`ProgressFile`, through :func:`pbmorl.core.progress.progress_reported_to`),
and the driver reads those files every :data:`READ_EVERY_S` seconds. A run at fraction f of its
units counts f of its env steps as done; the time left is estimated from the env steps run in
this process's lifetime only (a resumed run's earlier part is not counted as speed).
"""

from __future__ import annotations

import contextlib
import json
import threading
import time
from collections.abc import Iterable, Iterator, Sequence

from tqdm import tqdm

from pbmorl.core.atomic import atomic_write_text
from reproduce.grid.store import RunSpec

__all__ = ["GridProgress", "ProgressFile", "read_fraction", "seconds_left", "progress_path",
           "READ_EVERY_S", "WRITE_EVERY_S"]

READ_EVERY_S = 10.0  # seconds between the driver's reads of the runs' progress files
WRITE_EVERY_S = 5.0  # the least seconds between two writes of one run's progress file


def progress_path(checkpoint: str) -> str:
    """The progress file of the run whose checkpoint is ``checkpoint``."""
    return checkpoint + ".progress"


def fmt_steps(n: float) -> str:
    """``n`` env steps, short: 1.50M, 12.0k, 512."""
    return f"{n / 1e6:.2f}M" if n >= 1e6 else f"{n / 1e3:.1f}k" if n >= 1e3 else f"{n:.0f}"


class ProgressFile:
    """A :data:`~pbmorl.core.progress.ProgressSink` writing ``{"done", "total", "time",
    "first_done", "first_time"}`` (units of the run's bar, Unix times; ``first_*``: the first
    report of this process, so a reader can tell its speed) to ``path``, atomically, at most
    every ``every_s`` seconds (and at the last unit)."""

    def __init__(self, path: str, every_s: float = WRITE_EVERY_S) -> None:
        self.path, self.every_s, self._last = path, every_s, -float("inf")
        self._first: tuple[int, float] | None = None

    def __call__(self, done: int, total: int) -> None:
        if self._first is None:
            self._first = (done, time.time())
        now = time.monotonic()
        if now - self._last < self.every_s and done < total:
            return
        self._last = now
        atomic_write_text(self.path, json.dumps({
            "done": done, "total": total, "time": time.time(),
            "first_done": self._first[0], "first_time": self._first[1]}))


def seconds_left(path: str) -> float | None:
    """The run's time left by its progress file: its units left at the speed this process has
    gone since its first report; None without a file or before any unit was done."""
    try:
        with open(path) as fh:
            d = json.load(fh)
        done, total = float(d["done"]), float(d["total"])
        rate = (done - float(d["first_done"])) / (float(d["time"]) - float(d["first_time"]))
    except (OSError, ValueError, KeyError, TypeError, ZeroDivisionError):
        return None
    return (total - done) / rate if rate > 0 else None


def read_fraction(path: str) -> float | None:
    """The fraction of its units a run's progress file says are done (in [0, 1]), or None when
    there is no readable file."""
    try:
        with open(path) as fh:
            data = json.load(fh)
        done, total = float(data["done"]), float(data["total"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return min(max(done / total, 0.0), 1.0) if total > 0 else None


class GridProgress:
    """Runs done/total, env steps done/total (finished runs and the in-flight runs' fractions)
    and the time left (from the env steps run since this bar started)."""

    def __init__(self, specs: Sequence[RunSpec], finished: Iterable[RunSpec], on: bool) -> None:
        finished = list(finished)
        self.total = sum(s.total_env_steps for s in specs)
        self.steps = sum(s.total_env_steps for s in finished)
        self.ran, self.t0 = 0, time.perf_counter()
        self.loaded, self.trained = len(finished), 0  # runs loaded from records, run here
        self.live: dict[RunSpec, tuple[float, float]] = {}  # in flight: (first seen, now)
        self._read_at = -float("inf")
        self.bar = tqdm(total=len(specs), initial=len(finished), unit="run", desc="grid",
                        disable=not on, dynamic_ncols=True)
        self._post()

    def done(self, spec: RunSpec, ran: bool = True) -> None:
        start = self.live.pop(spec, (0.0, 0.0))[0]
        self.steps += spec.total_env_steps
        self.ran += spec.total_env_steps * (1.0 - start) if ran else 0
        self.trained += int(ran)
        self.loaded += int(not ran)
        self._post(refresh=False)
        self.bar.update(1)

    def poll(self, inflight: dict[RunSpec, str]) -> None:
        """Read the progress files (spec → path) of the runs in flight, every
        :data:`READ_EVERY_S` seconds, and show them."""
        now = time.monotonic()
        if now - self._read_at < READ_EVERY_S:
            return
        self._read_at = now
        self._read(inflight)

    @contextlib.contextmanager
    def watching(self, inflight: dict[RunSpec, str]) -> Iterator[None]:
        """Poll ``inflight``'s progress files from a background thread while the body runs: a
        run executed in this process (``workers=1``) blocks the scheduler's own polls for
        hours, and the bar would stand still until it ends."""
        stop = threading.Event()

        def watch() -> None:
            while not stop.wait(READ_EVERY_S):
                self._read(inflight)

        thread = threading.Thread(target=watch, name="grid-progress", daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join()

    def _read(self, inflight: dict[RunSpec, str]) -> None:
        for spec, path in inflight.items():
            f = read_fraction(path)
            if f is not None:
                first = self.live.get(spec, (f, f))[0]
                self.live[spec] = (first, f)
        self._post()

    def _post(self, refresh: bool = True) -> None:
        partial = sum(s.total_env_steps * f for s, (_, f) in self.live.items())
        # a file left by an earlier process may stand a little ahead of the checkpoint it resumes
        ran = self.ran + sum(s.total_env_steps * max(f - f0, 0.0)
                             for s, (f0, f) in self.live.items())
        left = "?"
        if ran > 0:
            s = (time.perf_counter() - self.t0) / ran * (self.total - self.steps - partial)
            left = f"{int(s // 3600)}:{int(s % 3600 // 60):02d}:{int(s % 60):02d}"
        running = ", ".join(f"{s.label()} {f:.0%}" for s, (_, f) in self.live.items())
        self.bar.set_postfix_str(
            f"env steps {fmt_steps(self.steps + partial)}/{fmt_steps(self.total)}, left ~{left}"
            + (f"; running: {running}" if running else ""), refresh=refresh)
