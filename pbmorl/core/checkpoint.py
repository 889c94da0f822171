"""In-run checkpoints: a run's whole state, saved atomically every few minutes, resumed after a
kill.

A checkpointed run keeps everything it needs to go on in one state object (the MOPPO trainer
with its parameters, normalisers, Adam state, RNG streams and simulator states; the recorder with
its points, EP and queries; the algorithm's own parts, e.g. PBMORL's GP data, query log and
stored population; the simulated decision maker), and its loop position. At the end of a unit of
work (an iteration, a PBMORL round) the run calls :meth:`Checkpoint.maybe_save`, which pickles
the state when ``every_s`` seconds have passed since the last save. A run started with a
checkpoint file present resumes from it, and its final record equals an uninterrupted run's
(wall times aside; ``tests/test_checkpoint.py`` kills runs at chosen iterations).

A checkpoint is refused (and the run starts afresh, with a warning) when it was written for
another run (algorithm, task, seed, budget, config) or by other code: the identity includes a
fingerprint of the suite's source files, so a resumed record never mixes two code versions.

**A stop that saves first.** While a run trains under :func:`stops_at_save_point` (the grid's
runner puts every checkpointed run there), :func:`request_stop` asks it to stop at its next save
point: :meth:`Checkpoint.maybe_save` then saves at once, due or not, and raises
:class:`KeyboardInterrupt`, so a run stopped by SIGTERM or Ctrl-C loses none of its work (the
runner's signal handling, :class:`reproduce.grid.pool.StopSignals`, asks for it on the first
signal and stops at once on the second or after a grace period).

Checkpoints are pickles: load only your own (the runner keeps them in a cache folder outside the
work tree, :mod:`reproduce.grid.checkpoint_cache`, and removes each one when its record is written).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path
from typing import Any

from pbmorl.core.atomic import atomic_write

__all__ = ["Checkpoint", "CHECKPOINT_FORMAT", "code_fingerprint", "stops_at_save_point",
           "request_stop", "stop_requested", "clear_stop_request"]

CHECKPOINT_FORMAT = "pbmorl-checkpoint-v1"
_PACKAGES = ("pbmorl", "baselines", "envs")  # the code a run executes


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """SHA-256 over the suite's run-time source files (``pbmorl``, ``baselines``, ``envs``)."""
    root = Path(__file__).resolve().parents[2]
    digest = hashlib.sha256()
    for package in _PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


class _StopAtSave:
    """This process's stop request (signals are process-wide): the checkpoint of the run that
    may stop at its next save point (``live``) and the reason a stop was asked for."""

    live: Checkpoint | None = None
    requested: str | None = None


@contextmanager
def stops_at_save_point(checkpoint: Checkpoint | None) -> Iterator[None]:
    """For its span, :func:`request_stop` makes ``checkpoint``'s next :meth:`~Checkpoint.maybe_save`
    save and stop the run (None: a run without a checkpoint, which :func:`request_stop` declines).
    A request left over is cleared at the end."""
    before = _StopAtSave.live
    _StopAtSave.live = checkpoint
    try:
        yield
    finally:
        _StopAtSave.live = before
        _StopAtSave.requested = None


def request_stop(reason: str) -> bool:
    """Ask the run training under :func:`stops_at_save_point` to save a checkpoint at its next
    save point and stop there (a :class:`KeyboardInterrupt` naming ``reason``). Returns False,
    asking nothing, where no checkpointed run is training in this process."""
    if _StopAtSave.live is None:
        return False
    _StopAtSave.requested = _StopAtSave.requested or reason
    return True


def stop_requested() -> str | None:
    """The reason of a pending :func:`request_stop`, or None."""
    return _StopAtSave.requested


def clear_stop_request() -> None:
    """Withdraw a pending :func:`request_stop`."""
    _StopAtSave.requested = None


class Checkpoint:
    """One run's checkpoint file.

    Args:
        path: where the pickle lives (its folder is created on the first save).
        identity: plain data naming the run (algorithm, task, seed, budget, config); a file
            written for another identity, or by other code, is not loaded.
        every_s: seconds between saves (0: after every unit of work, for tests).
        announce: called with a line when :meth:`load` resumes (e.g. print it).
        on_save: called after each save with the number of saves so far (e.g. to say where the
            first one went).
    """

    def __init__(self, path: str | os.PathLike, identity: Any, every_s: float = 300.0,
                 announce: Callable[[str], None] | None = None,
                 on_save: Callable[[int], None] | None = None) -> None:
        if every_s < 0:
            raise ValueError(f"every_s must be >= 0, got {every_s}")
        self.path = os.fspath(path)
        self.identity = {"run": identity, "code": code_fingerprint()}
        self.every_s = float(every_s)
        self._last = time.monotonic()
        self.saves = 0
        self.announce = announce
        self.on_save = on_save

    def load(self) -> Any | None:
        """The saved state, or None (no file, or one of another run or code version)."""
        if not os.path.exists(self.path):
            return None
        try:
            with open(self.path, "rb") as fh:
                payload = pickle.load(fh)
        except Exception as err:  # an unreadable file: start afresh, keep the run going
            warnings.warn(f"checkpoint {self.path} unreadable ({err}); starting afresh",
                          RuntimeWarning, stacklevel=2)
            return None
        if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
            warnings.warn(f"{self.path} is not a {CHECKPOINT_FORMAT} file; starting afresh",
                          RuntimeWarning, stacklevel=2)
            return None
        if payload.get("identity") != self.identity:
            warnings.warn(f"checkpoint {self.path} belongs to another run or code version; "
                          "starting afresh", RuntimeWarning, stacklevel=2)
            return None
        if self.announce is not None:
            self.announce(f"resuming from its checkpoint {self.path}")
        return payload["state"]

    def due(self) -> bool:
        """Whether ``every_s`` seconds have passed since the last save (or the start)."""
        return time.monotonic() - self._last >= self.every_s

    def save(self, state: Any) -> None:
        """Pickle ``state`` atomically (the old checkpoint stays until the new one is whole)."""
        payload = {"format": CHECKPOINT_FORMAT, "identity": self.identity, "state": state}
        atomic_write(self.path, lambda fh: pickle.dump(payload, fh, protocol=5), binary=True)
        self._last = time.monotonic()
        self.saves += 1
        if self.on_save is not None:
            self.on_save(self.saves)

    def maybe_save(self, state: Any) -> bool:
        """Save when :meth:`due`; returns whether it saved.

        Raises:
            KeyboardInterrupt: a stop was requested for this run (:func:`request_stop`); the
                state was saved first."""
        if _StopAtSave.requested is not None and _StopAtSave.live is self:
            self.save(state)
            raise KeyboardInterrupt(f"{_StopAtSave.requested}: stopped at a save point, "
                                    f"checkpoint saved to {self.path}")
        if not self.due():
            return False
        self.save(state)
        return True

    def remove(self) -> None:
        """Delete the file (the run's record is written)."""
        if os.path.exists(self.path):
            os.unlink(self.path)
