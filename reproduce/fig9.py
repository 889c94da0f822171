"""Fig. 9 of the paper (Go2): ``python -m reproduce.fig9 [--budget smoke|small|paper] [--no-run]``.

The non-dominated policy set of PBMORL's high-speed run (Table 1's, seed 0) at ten moments of
training (panels A–J, evenly spaced over its iterations): every policy evaluated so far in grey,
the EP at that moment in colour. As the run's own EP, it starts with the policies seeding ends
with (``extra["seeding_iterations"]``). The EP drawn is the non-dominated set of every policy
evaluated so far, before the authors' preference-based pruning (``extra["ep_pruned"]``), so its
last panel can hold more policies than the record's final, pruned EP (go2-4m: 13 against 7).
"""

from __future__ import annotations

import string

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pbmorl.core.archive import nondominated_mask  # noqa: E402
from reproduce.entry import go2_figure  # noqa: E402
from reproduce.go2.go2_experiments import get_go2_experiment  # noqa: E402
from reproduce.go2.go2_tables import Go2Context  # noqa: E402

EXPERIMENT = get_go2_experiment("fig9")
PANELS = 10


def draw(ctx: Go2Context) -> plt.Figure:
    row = ctx.exp.rows[0]
    result = ctx.results.get((row, ctx.seeds[0]))
    fig, axes = plt.subplots(2, PANELS // 2, figsize=(14, 5.6), sharex=True, sharey=True)
    if result is None:
        fig.text(0.5, 0.5, "no finished run", ha="center")
        return fig
    first = int(result.extra.get("seeding_iterations", 1)) - 1
    its = np.array([p.iteration for p in result.points])
    F = np.array([p.objectives for p in result.points])
    moments = np.unique(np.linspace(first, its.max(), PANELS).round().astype(int))
    for k, (ax, it) in enumerate(zip(axes.flat, moments, strict=False)):
        seen = F[its <= it]
        pool = F[(its >= first) & (its <= it)]
        ep = pool[nondominated_mask(pool)]
        steps = max(p.env_steps for p in result.points if p.iteration <= it)
        ax.scatter(seen[:, 0], seen[:, 1], s=6, color="0.75")
        ax.scatter(ep[:, 0], ep[:, 1], s=18, color="tab:red", edgecolor="black", linewidth=0.3)
        shown = f"{steps / 1e6:.2f}M" if steps >= 1e5 else f"{steps / 1e3:.1f}k"
        ax.set_title(f"{string.ascii_uppercase[k]}: {shown} steps, |EP| {len(ep)}", fontsize=8)
    for ax in list(axes.flat)[len(moments):]:  # fewer iterations than panels
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("speed objective")
    for ax in axes[:, 0]:
        ax.set_ylabel("energy objective")
    fig.suptitle(f"Go2, high-speed preference ({ctx.budget.name} budget): the EP over training",
                 fontsize=10)
    fig.tight_layout()
    return fig


main = go2_figure(EXPERIMENT, draw, __name__)
