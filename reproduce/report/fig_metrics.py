"""ε* and ε̄ per column as grouped bars (Fig. 10, Fig. 14), mean ± std over seeds."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

from reproduce.grid.cli import Context
from reproduce.report.tables import METRIC_NAMES, score

__all__ = ["metric_bars"]


def metric_bars(ctx: Context, columns: Sequence[str] | None = None, ncols: int = 4
                ) -> plt.Figure:
    """One panel per (task, preference): for each metric, a bar per column."""
    exp = dataclasses.replace(ctx.exp, metrics=("eps_star", "eps_bar"))
    per_seed = score(exp, ctx.budget, ctx.seeds, ctx.results, ctx.only)
    labels = [c.label for c in exp.columns if columns is None or c.label in columns]
    panels = list(dict.fromkeys(zip(per_seed.task, per_seed.preferred_objective, strict=True)))
    rows = max(1, int(np.ceil(len(panels) / ncols)))
    width = min(ncols, max(1, len(panels)))
    fig, axes = plt.subplots(rows, width, figsize=(3.2 * width, 2.6 * rows), squeeze=False)
    x = np.arange(len(exp.metrics))
    step = 0.8 / max(1, len(labels))
    for ax, (task, pref) in zip(axes.flat, panels, strict=False):
        block = per_seed[(per_seed.task == task) & (per_seed.preferred_objective == pref)]
        for j, lab in enumerate(labels):
            g = block[block.algorithm == lab].groupby("metric", sort=False)["value"]
            mean = [g.mean().get(m, np.nan) for m in exp.metrics]
            std = [g.std(ddof=1).get(m, np.nan) for m in exp.metrics]
            ax.bar(x + (j - (len(labels) - 1) / 2) * step, mean, step, yerr=np.nan_to_num(std),
                   label=lab, capsize=2)
        ax.set_xticks(x, [METRIC_NAMES[m] for m in exp.metrics])
        ax.set_title(f"{task}, DM prefers {pref}", fontsize=8)
        ax.tick_params(labelsize=6)
        lo = block.value.min()
        if np.isfinite(lo):
            ax.set_ylim(lo * 0.98, block.value.max() * 1.01 + 1e-9)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=6)
    fig.suptitle(f"{exp.name}: {exp.title} (mean ± std over seeds {ctx.seeds}; lower is "
                 f"better; budget {ctx.budget.name})", fontsize=9)
    fig.tight_layout()
    return fig
