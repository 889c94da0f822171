"""Every table and figure in one command (shared runs are run once and reused):

    python -m reproduce.all [--budget smoke|small|paper] [--seeds K] [--executor local|ray]
                            [--workers N] [--address ADDR] [--skip NAME ...]

Runs ``reproduce.table2`` … ``table12``, the Go2's ``table1``, ``table5``, ``table13`` …
``table15`` and the figures in an order that lets each reuse the records of the ones before it,
with the same options, and stops at the first failure. ``--only TASK …`` restricts every module to
those tasks (a Go2 module whose task is not listed is skipped).
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Sequence

__all__ = ["MODULES", "main"]

MODULES = ("table6", "table2", "table7", "table8", "table9", "table10", "table11", "table12",
           "fig3", "fig6", "fig7", "fig8", "fig10", "fig11", "fig12", "fig13", "fig14",
           "table1", "table5", "table13", "table14", "table15", "fig2", "fig9")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.all", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--skip", nargs="+", default=[], choices=MODULES, metavar="NAME")
    args, rest = parser.parse_known_args(argv)
    for name in MODULES:
        if name in args.skip:
            continue
        print(f"=== reproduce.{name} {' '.join(rest)}", flush=True)
        module = importlib.import_module(f"reproduce.{name}")
        code = module.main(list(rest))
        if code:
            return int(code)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
