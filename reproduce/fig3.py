"""Figure 3 (selected fronts: PBMORL vs the a-priori and interactive peers).

`python -m reproduce.fig3 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.table6`.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt

from reproduce.cli import Context
from reproduce.fig_common import fig_main
from reproduce.figures import front_panels

SELECTED = [("MO-Hopper-v2", "f2"), ("MO-Humanoid-v2", "f1"), ("MO-Walker2d-v2", "f1"),
            ("MMSD-v1", "f2")]  # four panels of Fig. 6, as Fig. 3 selects


def draw(ctx: Context) -> plt.Figure:
    return front_panels(ctx, panels=[(t, p) for t, p in SELECTED
                                     if not ctx.only or t in ctx.only])


def main(argv: Sequence[str] | None = None) -> int:
    return fig_main("fig3", "table6", "Figure 3", draw, argv)


if __name__ == "__main__":
    raise SystemExit(main())
