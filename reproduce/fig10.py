"""Figure 10 (PBMORL's ε* and ε̄ with 10, 20 and 40 queries).

`python -m reproduce.fig10 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.table9`.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt

from reproduce.cli import Context
from reproduce.fig_common import fig_main
from reproduce.fig_metrics import metric_bars


def draw(ctx: Context) -> plt.Figure:
    return metric_bars(ctx, columns=["PBMORL(40 queries)", "PBMORL(20 queries)",
                                     "PBMORL(10 queries)"])


GRID = "table9"  # the experiment whose runs the figure draws (reproduce.all reads it)


def main(argv: Sequence[str] | None = None) -> int:
    return fig_main("fig10", GRID, "Figure 10", draw, argv)


if __name__ == "__main__":
    raise SystemExit(main())
