"""Table 1 of the paper (Go2): `python -m reproduce.table1 [--budget smoke|small|paper] [--seeds K]
[--executor local|ray] [--workers N] [--no-run]` (see :mod:`reproduce.go2_tables`)."""

from __future__ import annotations

from collections.abc import Sequence

from reproduce.go2_experiments import get_go2_experiment
from reproduce.go2_tables import go2_table_main

EXPERIMENT = get_go2_experiment("table1")


def main(argv: Sequence[str] | None = None) -> int:
    return go2_table_main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
