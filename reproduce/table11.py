"""Table 11 of the paper: `python -m reproduce.table11 [--budget smoke|small|paper] [--seeds K]
[--executor local|ray] [--workers N] [--only TASK ...]` (see :mod:`reproduce.grid.cli`)."""

from reproduce.entry import table

EXPERIMENT, main = table("table11", __name__)
