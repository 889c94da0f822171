"""How MOPPO trainers use the machine: a process-wide setting, not part of any run's config.

A run on the whole machine (``--whole-machine`` of the table and figure commands) trains one run
at a time in the grid's own process: its physics steps on every usable CPU (the simulator's
default, :func:`envs.batched.default_threads`) and its PPO minibatches run as two groups of slots
in two threads (:class:`pbmorl.core.moppo.update._GroupStep`). Neither changes a number: batched
physics equals a loop over single ``MjData`` (``tests/test_batched.py``), a grouped update gives
the same parameters to the bit (``tests/test_moppo_profile.py``), and whole runs give the same
records (``tests/test_whole_machine.py``). So records and checkpoints do not name this setting;
the record's ``machine`` entry says how it ran.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["update_threads", "updating_in_threads", "whole_machine_update_threads"]

_update_threads = 1


def update_threads() -> int:
    """The update threads a MOPPO trainer built now starts with (1 unless set)."""
    return _update_threads


def whole_machine_update_threads() -> int:
    """The update threads of a run on the whole machine: 2 where this process may use two CPUs
    or more, else 1."""
    from envs.batched import default_threads

    return 2 if default_threads() >= 2 else 1


@contextmanager
def updating_in_threads(threads: int) -> Iterator[None]:
    """Trainers built inside the block run their PPO update in ``threads`` threads (1 or 2;
    a trainer of one slot stays on one). Restores the previous setting afterwards."""
    global _update_threads
    if threads not in (1, 2):
        raise ValueError(f"update threads must be 1 or 2, got {threads!r}")
    before, _update_threads = _update_threads, threads
    try:
        yield
    finally:
        _update_threads = before
