"""Shared test helpers."""

from __future__ import annotations

import os

# Keep BLAS single-threaded in tests: results must not depend on it, and 2 cores are shared.
os.environ.setdefault("OMP_NUM_THREADS", "1")

import envs  # noqa: E402,F401  (registers the gymnasium ids)
