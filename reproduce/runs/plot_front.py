"""Plot the Pareto fronts (output sets) of stored run records:

    python -m reproduce.plot_front RUN.json [RUN.json ...] [--out FILE.png] [--all-points]

One panel per task, at most ``MAX_COLUMNS`` panels a row, axes named by objective and unit.
Records are grouped by algorithm and DM preference: one colour and marker per group, the EPs of
its seeds merged into one set, one legend entry per group ("PBMORL f1 (5 seeds)"); the legend,
inside the panel, has at most ``MAX_LEGEND`` entries: beyond that the groups it has no room for
are drawn in grey under one last entry saying how many they are. With ``--all-points`` every
evaluated policy is drawn faintly behind, with its own legend entry. Writes FILE.png and
FILE.pdf (default ``local/fronts/fronts.png``: ``local/`` is git-ignored) and prints their
paths. A record the grid would refuse (torn, or content not matching its checksum) is refused
with the grid's message (:mod:`reproduce.grid.record_check`).
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

import envs
from pbmorl.core.interface import RunResult
from pbmorl.interactive.app import objective_units
from reproduce.grid.record_check import record_problem, refusal
from reproduce.report.figures import load_records, plot_front_sets, save_as

__all__ = ["main", "front_figure", "group_key", "MAX_LEGEND", "MAX_COLUMNS", "DEFAULT_OUT"]

MAX_LEGEND = 10  # legend entries per panel at most
MAX_COLUMNS = 3  # panels per row at most
DEFAULT_OUT = os.path.join("local", "fronts", "fronts.png")  # local/ is git-ignored
ALL_POINTS = "every evaluated policy"


def group_key(r: RunResult) -> str:
    """The legend group of a record: its algorithm and DM preference, e.g. ``"PBMORL f1"``."""
    pref = (r.extra.get("run_spec") or {}).get("preference", "")
    return f"{r.algorithm} {pref}".strip()


def _groups(runs: Sequence[RunResult]) -> dict[str, list[RunResult]]:
    out: dict[str, list[RunResult]] = {}
    for r in runs:
        out.setdefault(group_key(r), []).append(r)
    return out


def _panel(ax: plt.Axes, task: str, runs: Sequence[RunResult], all_points: bool) -> None:
    """One task's panel: each group's merged EPs, the groups beyond the legend's room in grey
    under one entry, every evaluated policy faintly behind (``all_points``)."""
    spec = envs.task_spec(task)
    if all_points:
        P = np.array([p.objectives for r in runs for p in r.points], dtype=float)
        if len(P):
            ax.scatter(*P.T, s=4, alpha=0.15, color="0.5", label=ALL_POINTS)
    sets, styles = [], {}
    groups = list(_groups(runs).items())
    room = MAX_LEGEND - int(all_points)
    shown = groups if len(groups) <= room else groups[:room - 1]
    for k, (key, members) in enumerate(shown):
        n = len(members)
        label = f"{key} ({n} seeds)" if n > 1 else f"{key} (seed {members[0].seed})"
        styles[label] = k
        sets.append((label, _merged(members, spec.n_obj)))
    names = [f"{name} {unit}" for name, unit in zip(spec.objective_names,
                                                      objective_units(task), strict=True)]
    plot_front_sets(ax, sets, names, task, styles)
    rest = groups[len(shown):]
    if rest:
        F = np.concatenate([_merged(members, spec.n_obj) for _, members in rest])
        ax.scatter(*F.T, marker=".", color="0.35", s=10, alpha=0.6,
                   label=f"… {len(rest)} more groups (grey)")
    ax.legend(fontsize=6, loc="best", framealpha=0.7)


def _merged(members: Sequence[RunResult], m: int) -> np.ndarray:
    """The EPs of a group's records stacked, (n, m)."""
    return np.concatenate([np.asarray(r.ep_objectives, dtype=float).reshape(-1, m)
                           for r in members])


def front_figure(results: Sequence[RunResult], all_points: bool = False) -> plt.Figure:
    """One panel per task (first-appearance order, ``MAX_COLUMNS`` a row) with each group's
    merged EPs, (n, m) each, in the objectives' raw units; 3-D panels for three objectives."""
    if not results:
        raise ValueError("no records to plot")
    by_task: dict[str, list[RunResult]] = {}
    for r in results:
        by_task.setdefault(r.task_id, []).append(r)
    ncols = min(MAX_COLUMNS, len(by_task))
    nrows = math.ceil(len(by_task) / ncols)
    fig = plt.figure(figsize=(4.0 * ncols, 3.4 * nrows))
    for i, (task, runs) in enumerate(by_task.items()):
        ax = fig.add_subplot(nrows, ncols, i + 1,
                             projection="3d" if envs.task_spec(task).n_obj == 3 else None)
        _panel(ax, task, runs, all_points)
    fig.tight_layout()
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.plot_front", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="run records (JSON) to plot")
    parser.add_argument("--out", default=DEFAULT_OUT,
                        help=f"output file (.png; a .pdf too; default {DEFAULT_OUT})")
    parser.add_argument("--all-points", action="store_true",
                        help="also draw every evaluated policy of each run")
    args = parser.parse_args(argv)
    for path in args.runs:
        reason = record_problem(path)
        if reason is not None:
            parser.error(refusal(path, reason))
    results = load_records(parser, args.runs)
    fig = front_figure(results, args.all_points)
    save_as(fig, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
