"""Figure 11 (the a-priori weight vs the region of interest PBMORL identified).

For each task and preference of Table 6's PBMORL runs (seed 0): the weights PBMORL's policies
trained on in its last round (translation's output, the ROI) beside the weight an a-priori method
receives (the preferred objective's unit vector floored at 0.05). Two objectives: the ROI is the
shaded interval of w₁; three: the weights on the (w₁, w₂) simplex.

`python -m reproduce.fig11 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.table6`.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

import envs
from pbmorl.core.decision import a_priori_weights
from reproduce.entry import figure
from reproduce.grid import registry
from reproduce.grid.cli import Context

__all__ = ["final_round_weights", "draw", "main"]


def final_round_weights(points: Sequence) -> np.ndarray:
    """(k, m) the weights of the policies evaluated in a run's last iteration."""
    last = max(p.iteration for p in points)
    return np.array([p.weight for p in points if p.iteration == last])


def draw(ctx: Context, seed: int = 0) -> plt.Figure:
    col = next(c for c in ctx.exp.columns if c.algorithm == "PBMORL")
    tasks = [t for t in ctx.exp.tasks if not ctx.only or t in ctx.only]
    panels = [(t, p) for t in tasks for p in ctx.exp.preferences(t)]
    ncols = min(4, len(panels))
    rows = int(np.ceil(len(panels) / ncols))
    fig, axes = plt.subplots(rows, ncols, figsize=(3.0 * ncols, 2.4 * rows), squeeze=False)
    for ax, (task, pref) in zip(axes.flat, panels, strict=False):
        m = envs.task_spec(task).n_obj
        run = ctx.results.get(ctx.exp.spec(task, col, pref, seed, ctx.budget))
        prior = a_priori_weights(registry.decision_maker(pref, m), m)
        ax.set_title(f"{task}, DM prefers {pref}", fontsize=8)
        ax.tick_params(labelsize=6)
        if run is None or not run.points:
            ax.text(0.5, 0.5, "no run", ha="center", transform=ax.transAxes)
            continue
        W = final_round_weights(run.points)
        if m == 2:
            ax.axvspan(W[:, 0].min(), W[:, 0].max(), color="0.8", label="PBMORL's ROI")
            ax.scatter(W[:, 0], np.zeros(len(W)), s=12, color="0.3", label="last-round weights")
            ax.axvline(prior[0], color="C3", label="a-priori weight")
            ax.set_xlim(0, 1)
            ax.set_yticks([])
            ax.set_xlabel("w₁ (w₂ = 1 − w₁)", fontsize=7)
        else:
            ax.plot([0, 1, 0, 0], [0, 0, 1, 0], color="0.6", lw=0.8)
            ax.scatter(W[:, 0], W[:, 1], s=12, color="0.3", label="last-round weights (ROI)")
            ax.scatter(*prior[:2], marker="*", s=80, color="C3", label="a-priori weight")
            ax.set_xlabel("w₁", fontsize=7)
            ax.set_ylabel("w₂", fontsize=7)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=5)
    fig.suptitle(f"A-priori weight vs PBMORL's ROI (seed {seed}; budget {ctx.budget.name})",
                 fontsize=9)
    fig.tight_layout()
    return fig


GRID, draw, main = figure("fig11", __name__, draw)
