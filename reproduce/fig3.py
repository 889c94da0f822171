"""Figure 3 (selected fronts: PBMORL vs the a-priori and interactive peers).

`python -m reproduce.fig3 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.table6` on the four tasks the
figure shows (MO-Hopper-v2, MO-Humanoid-v2, MO-Walker2d-v2, MMSD-v1), the only ones ``--only``
accepts.
"""

from __future__ import annotations

import matplotlib.pyplot as plt

from reproduce.entry import figure
from reproduce.grid.cli import Context
from reproduce.report.figures import front_panels

SELECTED = [("MO-Hopper-v2", "f2"), ("MO-Humanoid-v2", "f1"), ("MO-Walker2d-v2", "f1"),
            ("MMSD-v1", "f2")]  # four panels of Fig. 6, as Fig. 3 selects


def draw(ctx: Context) -> plt.Figure:
    return front_panels(ctx, panels=[(t, p) for t, p in SELECTED
                                     if not ctx.only or t in ctx.only])


TASKS = [t for t, _ in SELECTED]  # the tasks it draws: the only ones --only accepts

GRID, draw, main = figure("fig3", __name__, draw, tasks=TASKS)
