"""Figure 12 (PBMORL's fronts under deterministic and fuzzy preferences).

`python -m reproduce.fig12 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.fig12`.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt

from reproduce.cli import Context
from reproduce.fig_common import fig_main
from reproduce.figures import front_panels


def draw(ctx: Context) -> plt.Figure:
    return front_panels(ctx, ncols=4)


def main(argv: Sequence[str] | None = None) -> int:
    return fig_main("fig12", "fig12", "Figure 12", draw, argv)


if __name__ == "__main__":
    raise SystemExit(main())
