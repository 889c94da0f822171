"""``python -m reproduce.check_outputs``: the outputs' check, where users call it; the code is
:mod:`reproduce.report.check_outputs`."""

from reproduce.report.check_outputs import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
