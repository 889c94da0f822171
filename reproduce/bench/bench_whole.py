"""One run on the whole machine against the same run on one core
(``python -m reproduce.benchmark whole``).

For each task, MOPPO with K slots (default 6, the first Das–Dennis weights: a population run's
layout) and PGMORL's settings trains a few iterations (rollouts, updates and the evaluation after
each, as :mod:`reproduce.bench.bench_moppo` times them) twice in fresh processes, interleaved over
``repeats``: pinned to one CPU with one physics thread and a one-thread update (how a grid
worker runs), and on every usable CPU with that many physics threads and the update as two
groups of slots in two threads (how ``--whole-machine`` runs; :mod:`pbmorl.core.moppo.execution`).
The row gives both rates (training env steps per second; medians), the median of the paired
ratios, and each side's phase profile. Both sides give the same numbers
(``tests/test_whole_machine.py``), so the ratio is the whole gain.
"""

from __future__ import annotations

import os
import statistics

from envs.batched import default_threads

__all__ = ["bench_whole"]


def _pinned(cpu: int | None, task: str, K: int, iterations: int, threads: int,
            num_steps: int | None, update_threads: int) -> dict:
    """:func:`reproduce.bench.bench_moppo._train_ours` in this (fresh) process, on CPU ``cpu`` only
    (None: every CPU it may use)."""
    from reproduce.bench.bench_moppo import _train_ours

    if cpu is not None and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu})
    return _train_ours(task, K, iterations, threads, 1, num_steps, update_threads)


def bench_whole(tasks: list[str], iterations: int = 3, repeats: int = 3, K: int = 6,
                num_steps: int | None = None) -> list[dict]:
    """One record per task (module docstring)."""
    from reproduce.bench.bench_moppo import _in_fresh_process

    cpus = default_threads()
    first = min(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    records = []
    for task in tasks:
        one, whole = [], []
        for _ in range(repeats):
            one.append(_in_fresh_process(_pinned, first, task, K, iterations, 1, num_steps, 1))
            whole.append(_in_fresh_process(_pinned, None, task, K, iterations, cpus,
                                           num_steps, 2 if cpus >= 2 and K >= 2 else 1))
        rate_one = [r["env_steps"] / r["seconds"] for r in one]
        rate_whole = [r["env_steps"] / r["seconds"] for r in whole]
        ratios = [w / o for w, o in zip(rate_whole, rate_one, strict=True)]
        records.append({
            "task": task, "label": f"{K} tasks, whole machine vs one core", "K": K,
            "copies": one[0]["copies"], "iterations": iterations, "repeats": repeats,
            "cpus": cpus, "train_env_steps": one[0]["env_steps"],
            "one_core_env_steps_per_s": round(statistics.median(rate_one), 1),
            "whole_machine_env_steps_per_s": round(statistics.median(rate_whole), 1),
            "ratio": round(statistics.median(ratios), 3),
            "ratios": [round(x, 3) for x in ratios],
            "profile_one_core": {k: round(statistics.median(r["profile"][k] for r in one), 3)
                                 for k in one[0]["profile"]},
            "profile_whole_machine": {k: round(statistics.median(r["profile"][k]
                                                                 for r in whole), 3)
                                      for k in whole[0]["profile"]}})
    return records
