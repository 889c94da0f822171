"""How close ``--plan`` comes to a measured grid (issue 21, item 5):
``python -m reproduce.benchmark plan``.

It runs a table's grid twice over, in one process on this machine: first the plan (its speed
check and both estimates, :mod:`reproduce.grid.plan`), then the grid itself, into a temporary record
folder (nothing under ``results/`` is read or written), and reports the measured wall time beside
the estimates. The smoke budget's untrained policies fall early, so the ``low`` estimate (test
episodes as short as the speed check's) is the one to compare there.
"""

from __future__ import annotations

import importlib
import os
import tempfile
import time

from reproduce.grid.budgets import get_budget
from reproduce.grid.cli import plan_items
from reproduce.grid.experiments import EXPERIMENTS
from reproduce.grid.plan import plan_runs, schedule, speed_check
from reproduce.grid.plan_estimate import estimate_s

__all__ = ["bench_plan"]


def bench_plan(module: str, budget: str, workers: int) -> dict:
    """Plan, then run, ``reproduce.<module>``'s whole grid at ``budget`` over ``workers``.

    Returns:
        runs, workers, the speed check's seconds, ``estimate_low_s`` / ``estimate_high_s`` (the
        plan's wall time over ``workers``), ``measured_s`` (the grid's wall time, tables
        included) and ``measured_over_low``.

    Raises:
        ValueError: ``module`` is not a table or figure grid of :data:`EXPERIMENTS`.
    """
    if module not in EXPERIMENTS:
        raise ValueError(f"plan benchmark: {module!r} is not a grid module; choose from "
                         f"{', '.join(sorted(EXPERIMENTS))}")
    exp, level = EXPERIMENTS[module], get_budget(budget)
    entry = importlib.import_module(f"reproduce.{module}")
    with tempfile.TemporaryDirectory(prefix="bench_plan_") as tmp:
        runs_dir, out = os.path.join(tmp, "runs"), os.path.join(tmp, "out")
        planned = plan_runs(plan_items(exp, level, range(level.seeds), None), runs_dir)
        check = speed_check(planned)
        low = schedule([estimate_s(r, check, planned) for r in planned], workers)[0]
        high = schedule([estimate_s(r, check, planned, full_eval=True) for r in planned],
                        workers)[0]
        t0 = time.perf_counter()
        code = entry.main(["--budget", budget, "--runs", runs_dir, "--out", out,
                           "--workers", str(workers)])
        measured = time.perf_counter() - t0
    if code != 0:
        raise RuntimeError(f"reproduce.{module} --budget {budget} exited {code}")
    return {"module": module, "budget": budget, "runs": len(planned), "workers": workers,
            "speed_check_s": round(check.seconds, 1), "estimate_low_s": round(low, 1),
            "estimate_high_s": round(high, 1), "measured_s": round(measured, 1),
            "measured_over_low": round(measured / max(low, 1e-9), 3)}
