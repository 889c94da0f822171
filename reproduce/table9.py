"""Table 9 of the paper: `python -m reproduce.table9 [--budget smoke|small|paper] [--seeds K]
[--executor local|ray] [--workers N] [--only TASK ...]` (see :mod:`reproduce.grid.cli`)."""

from reproduce.entry import table

EXPERIMENT, main = table("table9", __name__)
