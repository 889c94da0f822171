"""Figure 8 (fronts of PBMORL vs PD-MORL).

`python -m reproduce.fig8 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.table8`.
"""

from reproduce.entry import figure

GRID, draw, main = figure("fig8", __name__)
