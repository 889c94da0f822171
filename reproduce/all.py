"""Every table and figure in one command (shared runs are run once and reused):

    python -m reproduce.all [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
                            [--workers N] [--address ADDR] [--skip NAME ...]

Runs ``reproduce.table2`` … ``table12``, the Go2's ``table1``, ``table5``, ``table13`` …
``table15`` and the figures in an order that lets each reuse the records of the ones before it,
with the same options, and stops at the first failure. ``--only TASK …`` restricts every module to
those of the tasks it has; a module with none of them is skipped.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Sequence
from types import ModuleType

__all__ = ["MODULES", "main", "module_tasks"]

MODULES = ("table6", "table2", "table7", "table8", "table9", "table10", "table11", "table12",
           "fig3", "fig6", "fig7", "fig8", "fig10", "fig11", "fig12", "fig13", "fig14",
           "table1", "table5", "table13", "table14", "table15", "fig2", "fig9")


def module_tasks(module: ModuleType) -> tuple[str, ...]:
    """The task ids a table or figure module runs on (its ``TASKS``, its ``GRID`` experiment's,
    or its ``EXPERIMENT``'s)."""
    from reproduce.grid.experiments import get_experiment
    if hasattr(module, "TASKS"):
        return tuple(module.TASKS)
    exp = get_experiment(module.GRID) if hasattr(module, "GRID") else module.EXPERIMENT
    return tuple(exp.tasks) if hasattr(exp, "tasks") else (exp.task_id,)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.all", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--skip", nargs="+", default=[], choices=MODULES, metavar="NAME")
    parser.add_argument("--only", nargs="+", default=None, metavar="TASK")
    args, rest = parser.parse_known_args(argv)
    for name in MODULES:
        if name in args.skip:
            continue
        module = importlib.import_module(f"reproduce.{name}")
        words = list(rest)
        if args.only:
            mine = [t for t in args.only if t in module_tasks(module)]
            if not mine:
                print(f"=== reproduce.{name}: skipped (none of its tasks in --only)", flush=True)
                continue
            words += ["--only", *mine]
        print(f"=== reproduce.{name} {' '.join(words)}", flush=True)
        code = module.main(words)
        if code:
            return int(code)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
