"""The idlest CPU this process may use, for a measurement pinned to one core.

The speed check of ``--plan`` and ``--within`` (:func:`reproduce.grid.plan.one_core`) runs on one
CPU, as a grid's worker does. Pinned to a fixed CPU it measured half the speed whenever another
busy process (a second grid started at the same time, or an unpinned run) shared that CPU while
the other stood idle, and ``--within`` then refused runs that fit. The CPU is therefore chosen
by its idle share over a short sample of the kernel's per-CPU counters (``/proc/stat``, proc(5):
the fields after ``cpuN`` are ticks in user, nice, system, idle, iowait, irq, softirq, steal, ...;
idle time is idle + iowait).
"""

from __future__ import annotations

import time
from collections.abc import Collection

__all__ = ["cpu_ticks", "idlest_cpu", "idle_shares"]

SAMPLE_S = 0.3  # seconds between the two readings of the counters


def cpu_ticks(stat_text: str) -> dict[int, tuple[int, int]]:
    """Per CPU number: (idle ticks, all ticks) from the text of ``/proc/stat``."""
    out: dict[int, tuple[int, int]] = {}
    for line in stat_text.splitlines():
        name, *fields = line.split()
        if not name.startswith("cpu") or name == "cpu" or not name[3:].isdigit():
            continue
        ticks = [int(f) for f in fields[:8]]  # guest times are already inside user and nice
        out[int(name[3:])] = (ticks[3] + (ticks[4] if len(ticks) > 4 else 0), sum(ticks))
    return out


def idle_shares(before: dict[int, tuple[int, int]], after: dict[int, tuple[int, int]]
                ) -> dict[int, float]:
    """Per CPU in both readings: the share of the ticks between them spent idle, in [0, 1]
    (1 where no tick passed)."""
    shares = {}
    for cpu in before.keys() & after.keys():
        idle, total = (a - b for a, b in zip(after[cpu], before[cpu], strict=True))
        shares[cpu] = idle / total if total > 0 else 1.0
    return shares


def idlest_cpu(allowed: Collection[int], sample_s: float = SAMPLE_S,
               path: str = "/proc/stat") -> int:
    """The CPU of ``allowed`` idlest over ``sample_s`` seconds (ties and unreadable counters:
    the lowest number)."""
    try:
        with open(path) as fh:
            before = cpu_ticks(fh.read())
        time.sleep(sample_s)
        with open(path) as fh:
            after = cpu_ticks(fh.read())
    except OSError:
        return min(allowed)
    shares = idle_shares(before, after)
    return max(sorted(allowed), key=lambda c: shares.get(c, -1.0))
