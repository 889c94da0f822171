"""Table 8 of the paper: `python -m reproduce.table8 [--budget smoke|small|paper] [--seeds K]
[--executor local|ray] [--workers N] [--only TASK ...]` (see :mod:`reproduce.grid.cli`)."""

from reproduce.entry import table

EXPERIMENT, main = table("table8", __name__)
