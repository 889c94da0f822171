"""Figure 13 (fronts of PBMORL vs PBMORL-TCH).

`python -m reproduce.fig13 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.table12`.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt

from reproduce.cli import Context
from reproduce.fig_common import fig_main
from reproduce.figures import front_panels


def draw(ctx: Context) -> plt.Figure:
    return front_panels(ctx)


GRID = "table12"  # the experiment whose runs the figure draws (reproduce.all reads it)


def main(argv: Sequence[str] | None = None) -> int:
    return fig_main("fig13", GRID, "Figure 13", draw, argv)


if __name__ == "__main__":
    raise SystemExit(main())
