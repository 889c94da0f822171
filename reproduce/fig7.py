"""Figure 7 (fronts of PBMORL vs PGMORL, RA and MOIA).

`python -m reproduce.fig7 [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
[--workers N] [--only TASK ...]`; the runs are those of `reproduce.table7`.
"""

from reproduce.entry import figure

GRID, draw, main = figure("fig7", __name__)
