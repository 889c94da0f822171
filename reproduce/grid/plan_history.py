"""The wall times of finished records that ``--plan`` and ``--within`` estimate from
(:func:`reproduce.grid.plan_estimate.estimate_s`): only records made on this CPU (vendor, family
and model, as each record's ``extra["machine"]`` names it) and finished (``status`` ok).

Where the records of a pending run's other seeds (the same spec but
for the seed) are present and were made on this CPU (vendor, family and model, as each record's
``extra["machine"]`` names it), the run is estimated from their wall times instead: the shortest
(``low``) and the longest (``high``). The speed check measures MOPPO with untrained policies,
whose episodes end early and reset often, and the probe's factor carries the smoke budget's fixed
costs; both can put a long run far from what it takes (a paper-budget PBMORL run on MO-Hopper-v2,
planned at 3.6–4.9 h on an idle Zen 3 core, took 1.43 h on a Zen 4 core beside another run: it
averaged 9,342 training env steps/s where the speed check, on that core, measured MOPPO with
K = 6 at 5,436), while a sibling's wall time was measured under the same code path at the same
budget. It still varies with the load beside the run (records made
two at a time on two cores run slower than one alone) and is not used for ``--whole-machine``
plans, since a record does not say how many cores it ran on.

A run with no sibling records is the speed check's estimate times
:func:`reproduce.grid.plan_estimate.calibration`: the median of measured ÷ estimated over the
plan's finished runs of the same algorithm, budget and protocol on this CPU (its task's where
any, else its other tasks'), for the same reasons. Other columns' runs do not calibrate it: the
speed check's error is mostly the algorithm's (its probe's factor at the smoke budget), so that
one column's ratio says little about another's on the same task.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from typing import Protocol

from reproduce.grid.store import RecordStore, RunSpec

__all__ = ["this_cpu", "record_history", "finished_walls"]


class PlannedRun(Protocol):
    """What is read of a :class:`reproduce.grid.plan.PlannedRun` here."""

    spec: RunSpec
    done: bool


def this_cpu() -> tuple[str, str, str]:
    """(vendor, family, model) of this machine's CPU, as records name theirs."""
    from reproduce.grid.machine import cpu_fields

    try:
        with open("/proc/cpuinfo") as fh:
            info = cpu_fields(fh.read())
    except OSError:
        info = {}
    return _cpu_key(info)


def _cpu_key(machine: dict) -> tuple[str, str, str]:
    return (str(machine.get("vendor_id", "")), str(machine.get("cpu family", "")),
            str(machine.get("model", "")))


def record_history(runs: Sequence[PlannedRun], root: str, cpu: tuple[str, str, str] | None = None,
                   max_seed: int = 10) -> dict[RunSpec, tuple[float, ...]]:
    """Per pending run with any: the wall times (s, sorted) of the finished (``status`` ok)
    records of its other seeds below ``max_seed`` under ``root`` that were made on ``cpu``
    (default :func:`this_cpu`; an unknown CPU matches nothing)."""
    cpu = this_cpu() if cpu is None else cpu
    if not any(cpu):
        return {}
    store, walls, out = RecordStore(root), {}, {}
    for r in runs:
        if r.done:
            continue
        times = []
        for seed in range(max_seed):
            if seed == r.spec.seed:
                continue
            path = store.path(dataclasses.replace(r.spec, seed=seed))
            if path not in walls:
                walls[path] = _wall_on(path, cpu)
            if walls[path] is not None:
                times.append(walls[path])
        if times:
            out[r.spec] = tuple(sorted(times))
    return out


def _wall_on(path: str, cpu: tuple[str, str, str]) -> float | None:
    """A record's wall time (s) if it exists, finished and was made on ``cpu``; else None."""
    try:
        with open(path) as fh:
            record = json.load(fh)
    except (OSError, ValueError):
        return None
    if record.get("status") != "ok" or _cpu_key(record.get("extra", {}).get("machine", {})) != cpu:
        return None
    wall = record.get("wall_time_s")
    return float(wall) if isinstance(wall, int | float) and wall > 0 else None


def finished_walls(runs: Sequence[PlannedRun], root: str,
                   cpu: tuple[str, str, str] | None = None) -> dict[RunSpec, float]:
    """The wall time (s) of each of the plan's finished runs whose record under ``root`` was made
    on ``cpu`` (default :func:`this_cpu`)."""
    cpu = this_cpu() if cpu is None else cpu
    if not any(cpu):
        return {}
    store, out = RecordStore(root), {}
    for r in runs:
        if r.done:
            wall = _wall_on(store.path(r.spec), cpu)
            if wall is not None:
                out[r.spec] = wall
    return out
