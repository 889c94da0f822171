"""``python -m reproduce.peers_check``: the peers' check, where users call it; the code is
:mod:`reproduce.bench.peers_check`."""

from reproduce.bench.peers_check import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
