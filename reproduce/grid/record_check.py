"""Whether a stored run record is intact, judged as the grid judges it, for the tools that read
records by path (``plot_front``, ``status``, ``watch``).

The grid (:meth:`reproduce.grid.store.RecordStore.load`) refuses a record that does not parse, has
another format, has no checksum or one its content does not match (edited by hand, torn), and
reruns it, warning ``invalid run record PATH: REASON; it will be rerun``. :func:`record_problem`
gives the same REASON for a record file, checking it against the run spec stored in it; a file
saved by :meth:`pbmorl.core.interface.RunResult.save` from Python (no checksum, no run spec) has
nothing to check and is accepted.
"""

from __future__ import annotations

import json
from typing import Any

from reproduce.grid.store import RecordStore, RunSpec, content_checksum

__all__ = ["record_problem", "refusal", "CHECKSUM_MISMATCH"]

CHECKSUM_MISMATCH = "content does not match its checksum (edited or corrupted)"


def _read(path: str) -> tuple[Any, str | None]:
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh), None
    except (OSError, ValueError) as err:
        return None, f"unreadable ({type(err).__name__}: {err})"


def record_problem(path: str) -> str | None:
    """Why the grid would refuse the record at ``path`` (:meth:`RecordStore.problem`'s words),
    or None: an intact record, or a plain ``RunResult.save`` file (no checksum to check)."""
    record, unreadable = _read(path)
    if unreadable is not None:
        return unreadable
    if not isinstance(record, dict):
        return RecordStore.problem(None, record)  # type: ignore[arg-type]
    extra = record.get("extra")
    try:
        spec = RunSpec.from_dict(extra["run_spec"])  # type: ignore[index]
    except (TypeError, ValueError, KeyError):  # not a grid's record
        if "checksum" not in record:
            return None  # RunResult.save from Python: nothing to check
        return None if record["checksum"] == content_checksum(record) else CHECKSUM_MISMATCH
    return RecordStore.problem(spec, record)


def refusal(path: str, reason: str) -> str:
    """The grid's warning for an invalid record, for a tool that refuses it instead of rerunning
    it."""
    return f"invalid run record {path}: {reason}; a grid would rerun it"
