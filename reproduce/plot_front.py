"""``python -m reproduce.plot_front``: a run's front, where users call it; the code is
:mod:`reproduce.runs.plot_front`."""

from reproduce.runs.plot_front import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
