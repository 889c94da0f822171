"""``python -m reproduce.status``: a grid's status, where users call it; the code is
:mod:`reproduce.grid.status`."""

from reproduce.grid.status import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
