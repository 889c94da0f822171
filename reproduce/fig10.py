"""Figure 10 (PBMORL's ε* and ε̄ with 10, 20 and 40 queries).

`python -m reproduce.fig10 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.table9`.
"""

from reproduce.entry import figure

GRID, draw, main = figure("fig10", __name__)
