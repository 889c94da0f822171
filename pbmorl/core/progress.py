"""Progress bars of runs, and where they report besides the terminal.

Every algorithm's bar is :func:`progress_bar`'s. Inside :func:`progress_reported_to` each bar the
process makes also passes (units done, units in all) to a sink on every update, whether or not it
is shown: the grid runner gives each run in a worker process a sink that writes a small progress
file, which the driver's grid bar reads (:mod:`reproduce.grid.grid_progress`). A process runs one
run at a time, so one sink per process suffices.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from tqdm import tqdm

__all__ = ["ProgressSink", "progress_bar", "progress_reported_to"]

ProgressSink = Callable[[int, int], None]
"""Called with (units done, units in all) after each update of a bar."""

_sink: ProgressSink | None = None


class _ReportingBar(tqdm):
    """A tqdm bar that also passes its count to a sink (counted here: a disabled tqdm does not)."""

    def __init__(self, *args: Any, sink: ProgressSink, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._sink, self._done, self._units = sink, 0, int(kwargs.get("total") or 0)

    def update(self, n: float | None = 1) -> bool | None:
        shown = super().update(n)
        self._done += int(n or 0)
        self._sink(self._done, self._units)
        return shown


def progress_bar(total: int, desc: str, enabled: bool, unit: str = "it") -> tqdm:
    """A tqdm bar of ``total`` units (silent when not ``enabled``; reporting to the process's
    sink, if one is set); close it with :func:`~pbmorl.core.run.stops_keep_partial` or
    ``bar.close()``."""
    if _sink is None:
        return tqdm(total=total, desc=desc, disable=not enabled, unit=unit)
    return _ReportingBar(total=total, desc=desc, disable=not enabled, unit=unit, sink=_sink)


@contextmanager
def progress_reported_to(sink: ProgressSink) -> Iterator[None]:
    """Within the body, every :func:`progress_bar` also reports to ``sink``."""
    global _sink
    before, _sink = _sink, sink
    try:
        yield
    finally:
        _sink = before
