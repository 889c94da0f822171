"""``python -m reproduce.benchmark``: the speed benchmarks, where users call it; the code is
:mod:`reproduce.bench.benchmark`."""

from reproduce.bench.benchmark import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
