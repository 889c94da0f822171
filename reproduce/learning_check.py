"""``python -m reproduce.learning_check``: the learning check, where users call it; the code is
:mod:`reproduce.bench.learning_check`."""

from reproduce.bench.learning_check import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
