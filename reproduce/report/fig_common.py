"""The ``main`` of a figure module: run (or load) an experiment's grid, then draw."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import matplotlib.pyplot as plt

from reproduce.grid.cli import Context, run_experiment
from reproduce.grid.experiments import get_experiment
from reproduce.report.figures import save
from reproduce.report.table_files import retire_partial

__all__ = ["fig_main"]


def fig_main(name: str, grid: str, what: str, draw: Callable[[Context], plt.Figure],
             argv: Sequence[str] | None = None, tasks: Sequence[str] | None = None) -> int:
    """Run ``grid``'s experiment (shared with its table) and save ``draw(ctx)`` as ``name``.

    ``tasks``: the only tasks of the grid the figure draws (Fig. 3's selection); the grid is
    restricted to them and ``--only`` offers only them (any other is an argparse error naming
    them), under the figure's own name.
    """
    exp = get_experiment(grid)
    if tasks is not None:
        exp = dataclasses.replace(exp, name=name, tasks=tuple(t for t in exp.tasks if t in tasks))
    ctx = run_experiment(exp, argv, f"{what} (prog: reproduce.{name})")
    if ctx.planned:
        return 0
    fig = draw(ctx)
    b = ctx.budget
    fig.text(0.01, 0.005, ctx.command.replace(f"reproduce.{grid}", f"reproduce.{name}")
             + f"  |  budget {b.name}, protocol {b.protocol}, B = "
             + ", ".join(f"{k} {v:,}" for k, v in b.env_steps.items()),
             fontsize=5, color="gray")
    save(fig, ctx.out, name)
    if ctx.complete:
        retire_partial(ctx.out, name)
    return 0
