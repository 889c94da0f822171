"""``python -m reproduce.watch``: a stored policy's video, where users call it; the code is
:mod:`reproduce.runs.watch`."""

from reproduce.runs.watch import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
