"""Table 12 of the paper: `python -m reproduce.table12 [--budget smoke|small|paper] [--seeds K]
[--executor local|ray] [--workers N] [--only TASK ...]` (see :mod:`reproduce.grid.cli`)."""

from reproduce.entry import table

EXPERIMENT, main = table("table12", __name__)
