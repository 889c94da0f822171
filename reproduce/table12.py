"""Table 12 of the paper: `python -m reproduce.table12 [--budget smoke|small|paper] [--seeds K]
[--executor local|ray] [--workers N] [--only TASK ...]` (see :mod:`reproduce.cli`)."""

from __future__ import annotations

from collections.abc import Sequence

from reproduce.cli import table_main
from reproduce.experiments import get_experiment

EXPERIMENT = get_experiment("table12")


def main(argv: Sequence[str] | None = None) -> int:
    return table_main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
