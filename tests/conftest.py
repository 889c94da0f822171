"""Shared test helpers."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

# Keep BLAS single-threaded in tests: results must not depend on it, and 2 cores are shared.
os.environ.setdefault("OMP_NUM_THREADS", "1")
# Runs' checkpoints go to a folder of this test session, never the user's cache
# (reproduce.grid.checkpoint_cache); subprocesses inherit it.
_CHECKPOINTS = tempfile.mkdtemp(prefix="pbmorl-test-checkpoints-")
os.environ["PBMORL_CHECKPOINTS"] = _CHECKPOINTS
atexit.register(shutil.rmtree, _CHECKPOINTS, True)

import envs  # noqa: E402,F401  (registers the gymnasium ids)
