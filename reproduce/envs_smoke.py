"""``python -m reproduce.envs_smoke``: the environments' smoke check, where users call it; the code
is :mod:`reproduce.bench.envs_smoke`."""

from reproduce.bench.envs_smoke import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
