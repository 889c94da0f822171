"""Figure 14 (the impact of the seeding phase's duration).

`python -m reproduce.fig14 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.fig14`.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt

from reproduce.cli import Context
from reproduce.fig_common import fig_main
from reproduce.fig_metrics import metric_bars


def draw(ctx: Context) -> plt.Figure:
    return metric_bars(ctx)


GRID = "fig14"  # the experiment whose runs the figure draws (reproduce.all reads it)


def main(argv: Sequence[str] | None = None) -> int:
    return fig_main("fig14", GRID, "Figure 14", draw, argv)


if __name__ == "__main__":
    raise SystemExit(main())
