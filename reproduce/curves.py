"""``python -m reproduce.curves``: a run's learning curves, where users call it; the code is
:mod:`reproduce.runs.curves`."""

from reproduce.runs.curves import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
