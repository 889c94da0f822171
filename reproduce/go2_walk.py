"""``python -m reproduce.go2_walk``: the Go2's walking check, where users call it; the code is
:mod:`reproduce.go2.go2_walk`."""

from reproduce.go2.go2_walk import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
