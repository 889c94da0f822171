"""Table 10 of the paper: `python -m reproduce.table10 [--budget smoke|small|paper] [--seeds K]
[--executor local|ray] [--workers N] [--only TASK ...]` (see :mod:`reproduce.grid.cli`)."""

from reproduce.entry import table

EXPERIMENT, main = table("table10", __name__)
