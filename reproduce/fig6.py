"""Figure 6 (fronts of PBMORL vs MORL-Adaptation, META-MORL, MOMPO, MORAL).

`python -m reproduce.fig6 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.table6`.
"""

from reproduce.entry import figure

GRID, draw, main = figure("fig6", __name__)
