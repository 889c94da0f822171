"""Figure 12 (PBMORL's fronts under deterministic and fuzzy preferences).

One panel per task and objective i: the EP of PBMORL (seed 0) when the DM prefers f_i alone and
when it is fuzzy, 0.7 on f_i and 0.3 on the other objective(s) (App. D.5).

`python -m reproduce.fig12 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

import envs
from reproduce.entry import figure
from reproduce.grid.cli import Context
from reproduce.report.figures import plot_front_sets


def draw(ctx: Context, seed: int = 0) -> plt.Figure:
    col = ctx.exp.columns[0]
    tasks = [t for t in ctx.exp.tasks if not ctx.only or t in ctx.only]
    panels = [(t, i) for t in tasks for i in range(envs.task_spec(t).n_obj)]
    ncols = min(4, len(panels))
    rows = int(np.ceil(len(panels) / ncols))
    fig = plt.figure(figsize=(3.2 * ncols, 2.9 * rows))
    for k, (task, i) in enumerate(panels):
        spec = envs.task_spec(task)
        ax = fig.add_subplot(rows, ncols, k + 1, projection="3d" if spec.n_obj == 3 else None)
        sets = []
        for pref, label in ((f"f{i + 1}", f"prefers f{i + 1}"),
                            (f"fz{i + 1}", f"fuzzy, 0.7 on f{i + 1}")):
            r = ctx.results.get(ctx.exp.spec(task, col, pref, seed, ctx.budget))
            if r is not None:
                sets.append((label, r.ep_objectives))
        plot_front_sets(ax, sets, spec.objective_names, f"{task}, objective f{i + 1}")
        ax.legend(fontsize=6)
    fig.suptitle(f"PBMORL with deterministic and fuzzy preferences (seed {seed}; budget "
                 f"{ctx.budget.name})", fontsize=9)
    fig.tight_layout()
    return fig


GRID, draw, main = figure("fig12", __name__, draw)
