"""Where in-run checkpoints live: a cache folder outside the work tree (issue 31).

A grid's run saves its state every few minutes (:mod:`pbmorl.core.checkpoint`) so that a run
cut off (Ctrl-C, the end of a session, a kill) resumes where it was. The checkpoints live in a
cache folder, not beside the records: a work tree is often laid anew (a fresh clone, a worktree
of another commit), while the machine and its cache folder are kept. The folder is, first found:

1. the grid's ``--checkpoints DIR`` (``checkpoints=`` of :func:`reproduce.grid.runner.run_grid`);
2. the environment variable ``PBMORL_CHECKPOINTS``;
3. ``$XDG_CACHE_HOME/pbmorl-suite/checkpoints``, else ``~/.cache/pbmorl-suite/checkpoints``.

Inside it a run's checkpoint is named like its record, by the run alone (budget folder,
algorithm, task, preference, seed, config hash; :func:`checkpoint_file`), not by the record
folder: the same grid run from another clone or worktree resumes it. Beside each checkpoint
``<name>.ckpt.json`` says what it is without unpickling it (:func:`write_note`): the run spec,
the record folder, and the git commit of the code that started it. A checkpoint written by other
code is refused (:mod:`pbmorl.core.checkpoint` fingerprints the source), so a run cut off at the
end of a session resumes in the next from a worktree of that commit (``git worktree add DIR
<commit>``; ``python -m reproduce.status`` prints it). On a Ray cluster set ``PBMORL_CHECKPOINTS``
to storage every node shares. Checkpoints are pickles of this suite's own runs: never commit or
share them.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from functools import lru_cache
from pathlib import Path
from typing import Any

from pbmorl.core.atomic import atomic_write
from reproduce.grid.budgets import folder_name

__all__ = ["CHECKPOINTS_ENV", "checkpoint_root", "checkpoint_file", "note_path", "write_note",
           "read_note", "source_commit"]

CHECKPOINTS_ENV = "PBMORL_CHECKPOINTS"
_ROOT = Path(__file__).resolve().parents[2]  # the checkout (or installed tree) of this suite


def checkpoint_root(explicit: str | os.PathLike | None = None) -> str:
    """The checkpoint folder (module docstring: ``explicit``, the variable, the XDG cache),
    as an absolute path; it is not created here."""
    if explicit is not None and os.fspath(explicit) != "":
        return os.path.abspath(os.path.expanduser(os.fspath(explicit)))
    env = os.environ.get(CHECKPOINTS_ENV, "")
    if env:
        return os.path.abspath(os.path.expanduser(env))
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(os.path.abspath(cache), "pbmorl-suite", "checkpoints")


def checkpoint_file(root: str, spec: Any) -> str:
    """The checkpoint of the run ``spec`` (a :class:`reproduce.grid.store.RunSpec`) under ``root``:
    ``<root>/<budget folder>/<algorithm>/<task>/<preference>_s<seed>_<config hash>.ckpt``."""
    return os.path.join(root, folder_name(spec.budget, spec.protocol), spec.algorithm,
                        spec.task_id, f"{spec.preference}_s{spec.seed}_{spec.config_hash}.ckpt")


def note_path(checkpoint: str) -> str:
    """The note beside a checkpoint (``X.ckpt`` → ``X.ckpt.json``)."""
    return checkpoint + ".json"


@lru_cache(maxsize=1)
def source_commit() -> str | None:
    """The git commit of this suite's checkout with ``+dirty`` where its run-time code (pbmorl,
    baselines, envs) differs from it; None outside a git checkout."""
    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", "-C", str(_ROOT), *args], capture_output=True,
                                 text=True, timeout=20, check=True)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip()

    commit = git("rev-parse", "HEAD")
    if not commit:
        return None
    dirty = git("status", "--porcelain", "--", "pbmorl", "baselines", "envs")
    return commit + ("+dirty" if dirty else "")


def write_note(checkpoint: str, spec: Any, records: str) -> None:
    """Write the note of ``checkpoint`` (spec, record folder, commit, time), atomically."""
    note = {"spec": spec.to_dict(), "label": spec.label(), "records": os.path.abspath(records),
            "commit": source_commit(), "written": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    atomic_write(note_path(checkpoint), lambda fh: fh.write(json.dumps(note, indent=1)))


def read_note(checkpoint: str) -> dict[str, Any] | None:
    """The note of ``checkpoint``, or None where it is missing or unreadable."""
    try:
        with open(note_path(checkpoint)) as fh:
            note = json.load(fh)
    except (OSError, ValueError):
        return None
    return note if isinstance(note, dict) else None
