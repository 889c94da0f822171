"""``python -m reproduce.verdict``: the README's verdict, where users call it; the code is
:mod:`reproduce.report.verdict`."""

from reproduce.report.verdict import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
