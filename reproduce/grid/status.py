"""What a record folder holds, and what is running: ``python -m reproduce.status``.

    python -m reproduce.status [--runs DIR] [--budget NAME ...]

For each budget folder under ``--runs`` (default ``results/runs``): how many records are
finished, and each run that is not: **running** (a live process holds its lock; its fraction
from the progress file its bar writes, :mod:`reproduce.grid.grid_progress`), **interrupted** (a
checkpoint and no live lock: rerunning its grid resumes it from there), or **stale lock** (a
lock whose process is gone and no checkpoint: it starts afresh). Checkpoints and progress files
are read from the checkpoint folder (``--checkpoints``, default ``$PBMORL_CHECKPOINTS`` or the
user's cache; :mod:`reproduce.grid.checkpoint_cache`), so a run cut off in another clone or session
shows here too, with the commit whose code resumes it. It reads file names, locks, notes and
progress files only; it never unpickles a checkpoint.

Records are read too: one the grid would refuse and rerun (torn, or edited so that its content
no longer matches its checksum) is counted and listed apart as **invalid**, with the grid's
reason (:mod:`reproduce.grid.record_check`).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

from reproduce.grid.checkpoint_cache import read_note
from reproduce.grid.grid_progress import progress_path, read_fraction, seconds_left
from reproduce.grid.record_check import record_problem
from reproduce.grid.store import RECORD_ROOT, RecordStore

__all__ = ["RunFiles", "scan", "report", "main"]


@dataclass(frozen=True)
class RunFiles:
    """One run's files under a record folder: ``name`` (budget/algorithm/task/stem), its state
    (``finished``, ``invalid``: see ``problem``, ``running``, ``interrupted`` or
    ``stale lock``), the fraction its progress
    file gives and (running) its seconds left at its speed so far, its checkpoint's age in
    seconds and size in bytes, and the git commit of the code that wrote it (from its note;
    each None where unknown)."""

    budget: str
    name: str
    state: str
    fraction: float | None = None
    left_s: float | None = None
    checkpoint_age_s: float | None = None
    checkpoint_bytes: int | None = None
    commit: str | None = None
    problem: str | None = None  # why an invalid record is refused


def _stems(folder_root: str, suffixes: tuple[str, ...]) -> set[str]:
    """Paths relative to ``folder_root`` of its files with one of ``suffixes``, less it."""
    out = set()
    for folder, _, files in os.walk(folder_root):
        for f in files:
            for suffix in suffixes:
                if f.endswith(suffix) and not f.startswith("."):
                    out.add(os.path.relpath(os.path.join(folder, f[: -len(suffix)]), folder_root))
    return out


def scan(root: str, checkpoints: str | None = None) -> list[RunFiles]:
    """Every run with a record or a lock under ``root``, or a checkpoint in the checkpoint
    folder (``checkpoints``; None: :func:`reproduce.grid.checkpoint_cache.checkpoint_root`), sorted
    by name."""
    store, out = RecordStore(root, checkpoints), []
    rels = _stems(root, (".json.lock", ".json"))
    if os.path.isdir(store.checkpoints):
        rels |= _stems(store.checkpoints, (".ckpt",))
    now = time.time()
    for rel in sorted(rels):
        stem = os.path.join(root, rel)
        budget = rel.split(os.sep, 1)[0]
        ckpt = os.path.join(store.checkpoints, rel + ".ckpt")
        age = size = None
        if os.path.exists(ckpt):
            age, size = now - os.path.getmtime(ckpt), os.path.getsize(ckpt)
        problem = None
        if os.path.exists(stem + ".json"):
            problem = record_problem(stem + ".json")  # the grid's checks, checksum included
            state = "finished" if problem is None else "invalid"
        elif store.lock_live(stem + ".json.lock"):
            state = "running"
        elif age is not None:
            state = "interrupted"
        elif os.path.exists(stem + ".json.lock"):
            state = "stale lock"
        else:
            continue
        progress = progress_path(ckpt)
        left = seconds_left(progress) if state == "running" else None
        note = read_note(ckpt) if age is not None else None
        out.append(RunFiles(budget, rel, state, read_fraction(progress), left, age, size,
                            (note or {}).get("commit"),
                            problem=problem))
    return out


def _age(s: float) -> str:
    return f"{s / 60:.0f} min ago" if s < 5400 else f"{s / 3600:.1f} h ago"


def report(runs: Sequence[RunFiles], budgets: Sequence[str] | None = None) -> str:
    """The status text: per budget folder, the counts, then each run not finished."""
    lines = []
    for budget in sorted({r.budget for r in runs}):
        if budgets and budget not in budgets:
            continue
        rs = [r for r in runs if r.budget == budget]
        counts = {s: sum(r.state == s for r in rs)
                  for s in ("finished", "invalid", "running", "interrupted", "stale lock")}
        lines.append(f"{budget}: " + ", ".join(f"{n} {s}" for s, n in counts.items() if n))
        for r in rs:
            if r.state == "finished":
                continue
            if r.state == "invalid":
                lines.append(f"  {'invalid':<11} {r.name.split(os.sep, 1)[1]}: {r.problem}; "
                             "its grid reruns it")
                continue
            bits = [f"{r.fraction:.0%} done" if r.fraction is not None else "progress unknown"]
            if r.left_s is not None:
                bits.append(f"~{r.left_s / 3600:.1f} h left at its speed so far")
            if r.checkpoint_age_s is not None:
                bits.append(f"checkpoint {r.checkpoint_bytes / 1e6:.0f} MB, saved "
                            f"{_age(r.checkpoint_age_s)}")
            if r.state == "interrupted" and r.commit:
                base = r.commit.split("+")[0][:12]
                bits.append(f"resumes with the code of commit {base}" + (
                    " and its uncommitted changes" if r.commit.endswith("+dirty")
                    else f" (e.g. in `git worktree add DIR {base}`)"))
            lines.append(f"  {r.state:<11} {r.name.split(os.sep, 1)[1]}: {'; '.join(bits)}")
    return "\n".join(lines) if lines else "no runs"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.status",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", default=RECORD_ROOT, help="the record folder")
    parser.add_argument("--checkpoints", default=None, metavar="DIR",
                        help="the checkpoint folder (default: $PBMORL_CHECKPOINTS, else "
                             "~/.cache/pbmorl-suite/checkpoints)")
    parser.add_argument("--budget", nargs="+", default=None, metavar="NAME",
                        help="only these budget folders (e.g. go2-walk small-equal-compute)")
    args = parser.parse_args(argv)
    if not os.path.isdir(args.runs):
        parser.error(f"--runs {args.runs}: no such folder")
    print(report(scan(args.runs, args.checkpoints), args.budget))
    return 0


if __name__ == "__main__":
    sys.exit(main())
