"""Plot the Pareto fronts (output sets) of stored run records:

    python -m reproduce.plot_front RUN.json [RUN.json ...] [--out FILE.png] [--all-points]

One panel per task, axes named by objective and unit. Records are grouped by algorithm and DM
preference: one colour and marker per group, the EPs of its seeds merged into one set, one legend
entry per group ("PBMORL f1 (5 seeds)"); the legend, inside the panel, has at most
``MAX_LEGEND`` entries (beyond that the last one says how many groups it leaves out). With
``--all-points`` every evaluated policy is drawn faintly behind. Writes FILE.png and FILE.pdf.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

import envs
from pbmorl.core.interface import RunResult
from pbmorl.interactive.app import objective_units
from reproduce.figures import load_records, plot_front_sets, save_as

__all__ = ["main", "front_figure", "group_key", "MAX_LEGEND"]

MAX_LEGEND = 10  # legend entries per panel at most


def group_key(r: RunResult) -> str:
    """The legend group of a record: its algorithm and DM preference, e.g. ``"PBMORL f1"``."""
    pref = (r.extra.get("run_spec") or {}).get("preference", "")
    return f"{r.algorithm} {pref}".strip()


def _groups(runs: Sequence[RunResult]) -> dict[str, list[RunResult]]:
    out: dict[str, list[RunResult]] = {}
    for r in runs:
        out.setdefault(group_key(r), []).append(r)
    return out


def front_figure(results: Sequence[RunResult], all_points: bool = False) -> plt.Figure:
    """One panel per task (first-appearance order) with each group's merged EPs, (n, m) each, in
    the objectives' raw units; 3-D panels for three objectives."""
    if not results:
        raise ValueError("no records to plot")
    by_task: dict[str, list[RunResult]] = {}
    for r in results:
        by_task.setdefault(r.task_id, []).append(r)
    fig = plt.figure(figsize=(4.0 * len(by_task), 3.4))
    for i, (task, runs) in enumerate(by_task.items()):
        spec = envs.task_spec(task)
        ax = fig.add_subplot(1, len(by_task), i + 1,
                             projection="3d" if spec.n_obj == 3 else None)
        if all_points:
            P = np.array([p.objectives for r in runs for p in r.points], dtype=float)
            if len(P):
                ax.scatter(*P.T, s=4, alpha=0.15, color="0.5")
        groups = _groups(runs)
        sets, styles = [], {}
        for k, (key, members) in enumerate(groups.items()):
            n = len(members)
            label = f"{key} ({n} seeds)" if n > 1 else f"{key} (seed {members[0].seed})"
            styles[label] = k
            F = [np.asarray(r.ep_objectives, dtype=float).reshape(-1, spec.n_obj)
                 for r in members]
            sets.append((label, np.concatenate(F)))
        names = [f"{name} {unit}" for name, unit in zip(spec.objective_names,
                                                          objective_units(task), strict=True)]
        plot_front_sets(ax, sets, names, task, styles)
        handles, labels = ax.get_legend_handles_labels()
        if len(handles) > MAX_LEGEND:
            more = len(handles) - (MAX_LEGEND - 1)
            handles = [*handles[:MAX_LEGEND - 1], Line2D([], [], linestyle="none")]
            labels = [*labels[:MAX_LEGEND - 1], f"… {more} more groups"]
        if handles:
            ax.legend(handles, labels, fontsize=6, loc="best", framealpha=0.7)
    fig.tight_layout()
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.plot_front", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="run records (JSON) to plot")
    parser.add_argument("--out", default="fronts.png", help="output file (.png; a .pdf too)")
    parser.add_argument("--all-points", action="store_true",
                        help="also draw every evaluated policy of each run")
    args = parser.parse_args(argv)
    results = load_records(parser, args.runs)
    fig = front_figure(results, args.all_points)
    save_as(fig, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
