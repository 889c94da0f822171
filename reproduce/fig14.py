"""Figure 14 (the impact of the seeding phase's duration).

`python -m reproduce.fig14 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.fig14`.
"""

from reproduce.entry import figure

GRID, draw, main = figure("fig14", __name__)
