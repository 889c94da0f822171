"""Plot the Pareto fronts (output sets) of stored run records:

    python -m reproduce.plot_front RUN.json [RUN.json ...] [--out FILE.png] [--all-points]

One panel per task, at most ``MAX_COLUMNS`` panels a row, axes named by objective and unit.
Records are grouped by algorithm and DM preference: one colour and marker per group, the EPs of
its seeds merged into one set, one legend entry per group ("PBMORL f1 (5 seeds)"); the legend,
inside the panel, has at most ``MAX_LEGEND`` entries: beyond that the groups it has no room for
are drawn in grey under one last entry saying how many they are. With ``--all-points`` every
evaluated policy is drawn faintly behind, with its own legend entry. ``--by-algorithm`` draws one
panel per task and algorithm instead (a table row's fronts, one panel per column), and
``--golden f1|f2|f3`` marks the golden value of that preferred objective (eq. 15: MuJoCo's
hyperplane as a dashed line, MMSD's golden point as a star) and rings each panel's ε*-setting
policy, the output member closest to it. Writes FILE.png and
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
from pbmorl.core.metrics import epsilon
from pbmorl.interactive.app import objective_units
from reproduce.grid.record_check import record_problem, refusal
from reproduce.report.figures import load_records, plot_front_sets, save_as
from reproduce.report.tables import golden_for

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


def _mark_golden(ax: plt.Axes, task: str, runs: Sequence[RunResult], objective: int) -> None:
    """The golden value of preferred objective ``objective`` (0-based) and the panel's
    ε*-setting policy (the output member nearest to it, eq. 15), on a 2-D panel."""
    golden = golden_for(task, objective, runs[0])
    F = _merged(runs, envs.task_spec(task).n_obj)
    if np.ndim(golden) == 0:
        line = ax.axvline if objective == 0 else ax.axhline
        if objective <= 1:
            line(float(golden), color="k", lw=0.8, ls="--", label=f"golden f{objective + 1}")
    else:
        ax.scatter(*np.asarray(golden)[:2], marker="*", s=90, color="k", zorder=4,
                   label=f"golden point f{objective + 1}")
    if len(F):
        best = F[int(np.argmin(epsilon(F, objective, golden)))]
        ax.scatter(*best[:2], s=120, facecolors="none", edgecolors="r", lw=1.2, zorder=5,
                   label="ε*-setting policy")
    ax.legend(fontsize=6, loc="best", framealpha=0.7)


def front_figure(results: Sequence[RunResult], all_points: bool = False,
                 by_algorithm: bool = False, golden: int | None = None) -> plt.Figure:
    """One panel per task (first-appearance order, ``MAX_COLUMNS`` a row), or per task and
    algorithm (``by_algorithm``), with each group's merged EPs, (n, m) each, in the objectives'
    raw units; 3-D panels for three objectives. ``golden`` (0-based preferred objective): mark
    its golden value and each panel's ε*-setting policy (2-D panels)."""
    if not results:
        raise ValueError("no records to plot")
    panels: dict[tuple[str, str], list[RunResult]] = {}
    for r in results:
        panels.setdefault((r.task_id, r.algorithm if by_algorithm else ""), []).append(r)
    ncols = min(MAX_COLUMNS, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    fig = plt.figure(figsize=(4.0 * ncols, 3.4 * nrows))
    for i, ((task, algorithm), runs) in enumerate(panels.items()):
        three = envs.task_spec(task).n_obj == 3
        ax = fig.add_subplot(nrows, ncols, i + 1, projection="3d" if three else None)
        _panel(ax, task, runs, all_points)
        if algorithm:
            ax.set_title(f"{task}: {algorithm}", fontsize=8)
        if golden is not None and not three:
            _mark_golden(ax, task, runs, golden)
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
    parser.add_argument("--by-algorithm", action="store_true",
                        help="one panel per task and algorithm (a row's columns)")
    parser.add_argument("--golden", choices=("f1", "f2", "f3"), default=None,
                        help="mark this preferred objective's golden value and each panel's "
                             "ε*-setting policy")
    args = parser.parse_args(argv)
    for path in args.runs:
        reason = record_problem(path)
        if reason is not None:
            parser.error(refusal(path, reason))
    results = load_records(parser, args.runs)
    golden = None if args.golden is None else int(args.golden[1]) - 1
    for r in results if golden is not None else ():
        if golden >= envs.task_spec(r.task_id).n_obj:
            parser.error(f"--golden {args.golden}: {r.task_id} has "
                         f"{envs.task_spec(r.task_id).n_obj} objectives")
    fig = front_figure(results, args.all_points, args.by_algorithm, golden)
    save_as(fig, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
