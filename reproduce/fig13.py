"""Figure 13 (fronts of PBMORL vs PBMORL-TCH).

`python -m reproduce.fig13 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.table12`.
"""

from reproduce.entry import figure

GRID, draw, main = figure("fig13", __name__)
