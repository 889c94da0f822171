"""``python -m reproduce.pbmorl_vs_ra``: PBMORL against RA, where users call it; the code is
:mod:`reproduce.bench.pbmorl_vs_ra`."""

from reproduce.bench.pbmorl_vs_ra import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
