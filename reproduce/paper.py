"""``python -m reproduce.paper``: the paper's values, where users call it; the code is
:mod:`reproduce.report.paper`.

``reproduce.paper.paper_values`` is re-exported here: the committed
``results/paper/README.md`` names it."""

from reproduce.report.paper import main, paper_values

__all__ = ["main", "paper_values"]

if __name__ == "__main__":
    raise SystemExit(main())
