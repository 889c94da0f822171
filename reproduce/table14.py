"""Table 14 of the paper (Go2): `python -m reproduce.table14 [--budget smoke|small|paper]
[--seeds K] [--executor local|ray] [--workers N] [--no-run]` (see
:mod:`reproduce.go2.go2_tables`)."""

from reproduce.entry import table

EXPERIMENT, main = table("table14", __name__)
