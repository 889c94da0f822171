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

``budget`` takes the MOPPO settings of a budget level for the task instead of PGMORL's (``go2-8m``:
the legged-robot PPO of 256 copies × 24 steps a slot), and ``eval_every`` evaluates after every
``eval_every``-th iteration only, as PBMORL's ``evaluation="round"`` does with rounds of 10
(issue 33). Each repeat also measures the physics limit for the run's copies on every usable CPU
(MuJoCo's threaded C rollout, :func:`reproduce.bench.physics.physics_limit`, one rollout's steps
a copy and episodes as long as the run's mean), in the same process order, so the row says how
far from the simulator's limit the whole machine trains.
"""

from __future__ import annotations

import os
import statistics
from typing import Any

from envs.batched import default_threads

__all__ = ["bench_whole"]


def _pinned(cpu: int | None, task: str, K: int, iterations: int, threads: int,
            num_steps: int | None, update_threads: int, moppo: dict[str, Any] | None,
            eval_every: int) -> dict:
    """:func:`reproduce.bench.bench_moppo._train_ours` in this (fresh) process, on CPU ``cpu`` only
    (None: every CPU it may use)."""
    from reproduce.bench.bench_moppo import _train_ours

    if cpu is not None and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu})
    return _train_ours(task, K, iterations, threads, 1, num_steps, update_threads, moppo,
                       eval_every)


def bench_whole(tasks: list[str], iterations: int = 3, repeats: int = 3, K: int = 6,
                num_steps: int | None = None, budget: str | None = None,
                eval_every: int = 1) -> list[dict]:
    """One record per task (module docstring)."""
    from reproduce.bench.bench_moppo import _in_fresh_process, _limit
    from reproduce.grid.budgets import get_budget, setting_of

    cpus = default_threads()
    first = min(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    records = []
    for task in tasks:
        moppo = (dict(get_budget(budget).moppo.get(setting_of(task), {}))
                 if budget is not None else None)
        one, whole, limits = [], [], []
        for _ in range(repeats):
            one.append(_in_fresh_process(_pinned, first, task, K, iterations, 1, num_steps, 1,
                                         moppo, eval_every))
            whole.append(_in_fresh_process(_pinned, None, task, K, iterations, cpus,
                                           num_steps, 2 if cpus >= 2 and K >= 2 else 1,
                                           moppo, eval_every))
            run = whole[-1]  # the limit over one rollout's length (at most 200 steps a copy)
            per_copy = min(200, run["env_steps"] // (iterations * run["copies"]))
            limits.append(_in_fresh_process(_limit, task, run["copies"], per_copy, cpus,
                                            run["mean_episode_steps"]))
        rate_one = [r["env_steps"] / r["seconds"] for r in one]
        rate_whole = [r["env_steps"] / r["seconds"] for r in whole]
        ratios = [w / o for w, o in zip(rate_whole, rate_one, strict=True)]
        records.append({
            "task": task, "label": f"{K} tasks, whole machine vs one core", "K": K,
            "copies": one[0]["copies"], "iterations": iterations, "repeats": repeats,
            "cpus": cpus, "train_env_steps": one[0]["env_steps"],
            "budget": budget, "eval_every": eval_every,
            "eval_env_steps": one[0]["eval_env_steps"],
            "one_core_env_steps_per_s": round(statistics.median(rate_one), 1),
            "whole_machine_env_steps_per_s": round(statistics.median(rate_whole), 1),
            "ratio": round(statistics.median(ratios), 3),
            "ratios": [round(x, 3) for x in ratios],
            "physics_limit_steps_per_s": round(statistics.median(limits), 1),
            "whole_machine_vs_limit": round(statistics.median(
                w / lim for w, lim in zip(rate_whole, limits, strict=True)), 3),
            "profile_one_core": {k: round(statistics.median(r["profile"][k] for r in one), 3)
                                 for k in one[0]["profile"]},
            "profile_whole_machine": {k: round(statistics.median(r["profile"][k]
                                                                 for r in whole), 3)
                                      for k in whole[0]["profile"]}})
    return records
