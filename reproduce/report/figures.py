"""Figures: Pareto-front panels of stored runs and ε bar charts, saved as PNG and PDF.

A front panel shows, for one task and preference, the output set (EP) of each column's run of
one seed (seed 0 unless told), objectives in the task's raw units; the preferred objective is
named in the panel title. Three-objective tasks are drawn in 3-D.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import envs  # noqa: E402
from pbmorl.core.interface import RunResult  # noqa: E402
from reproduce.grid.cli import Context  # noqa: E402
from reproduce.grid.experiments import Column  # noqa: E402

__all__ = ["front_panels", "save", "plot_front_sets", "MARKERS"]

MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def _axes(fig: plt.Figure, rows: int, cols: int, i: int, m: int) -> plt.Axes:
    return fig.add_subplot(rows, cols, i + 1, projection="3d" if m == 3 else None)


def plot_front_sets(ax: plt.Axes, sets: Sequence[tuple[str, np.ndarray]], names: Sequence[str],
                    title: str, styles: dict[str, int] | None = None) -> None:
    """Scatter labelled (label, F (n, m)) sets on ``ax`` (2-D, or 3-D for m = 3); ``styles``
    fixes each label's colour and marker index (default: the order of ``sets``)."""
    for j, (label, F) in enumerate(sets):
        F = np.asarray(F, dtype=float)
        if F.size == 0:
            continue
        k = j if styles is None else styles[label]
        ax.scatter(*F.T, marker=MARKERS[k % len(MARKERS)], color=f"C{k % 10}", s=18, alpha=0.75,
                   label=label)
    ax.set_xlabel(names[0], fontsize=7)
    ax.set_ylabel(names[1], fontsize=7)
    if len(names) == 3:
        ax.set_zlabel(names[2], fontsize=7)  # type: ignore[attr-defined]
    ax.set_title(title, fontsize=8)
    ax.tick_params(labelsize=6)


def _ep(ctx: Context, task: str, column: Column, pref: str, seed: int) -> np.ndarray | None:
    r: RunResult | None = ctx.results.get(ctx.exp.spec(task, column, pref, seed, ctx.budget))
    return None if r is None else np.asarray(r.ep_objectives, dtype=float)


def front_panels(ctx: Context, panels: Sequence[tuple[str, str]] | None = None,
                 columns: Sequence[str] | None = None, seed: int = 0,
                 ncols: int = 4) -> plt.Figure:
    """One panel per (task, preference) with each column's EP of ``seed``."""
    exp = ctx.exp
    cols = [c for c in exp.columns if columns is None or c.label in columns]
    if panels is None:
        tasks = [t for t in exp.tasks if not ctx.only or t in ctx.only]
        panels = [(t, p) for t in tasks for p in exp.preferences(t)]
    rows = int(np.ceil(len(panels) / ncols))
    fig = plt.figure(figsize=(3.2 * min(ncols, len(panels)), 2.9 * rows))
    styles = {c.label: k for k, c in enumerate(cols)}
    legend_of: list[str] | None = None
    for i, (task, pref) in enumerate(panels):
        spec = envs.task_spec(task)
        ax = _axes(fig, rows, min(ncols, len(panels)), i, spec.n_obj)
        sets = []
        for c in cols:
            F = _ep(ctx, task, c, pref, seed) if _applies(c, task) else None
            if F is not None:
                sets.append((c.label, F))
        kind = "fuzzy, 0.7 on" if pref.startswith("fz") else "DM prefers"
        plot_front_sets(ax, sets, spec.objective_names, f"{task}, {kind} f{pref[-1]}", styles)
        labels = [lab for lab, _ in sets]
        if sets and labels != legend_of:  # a legend wherever the columns shown change
            ax.legend(fontsize=6, loc="best")
            legend_of = labels
    fig.suptitle(f"{exp.name}: {exp.title} (seed {seed}; budget {ctx.budget.name})",
                 fontsize=9)
    fig.tight_layout()
    return fig


def _applies(column: Column, task: str) -> bool:
    from reproduce.grid import registry
    return registry.applies(column.algorithm, task)


def save(fig: plt.Figure, out: str, name: str) -> list[str]:
    """Write ``<out>/<name>.png`` (150 dpi) and ``.pdf``; returns the paths. Neither file records
    the time or the software version, so the same figure is the same bytes on every rerun."""
    os.makedirs(out, exist_ok=True)
    paths = [os.path.join(out, f"{name}.{ext}") for ext in ("png", "pdf")]
    for p in paths:
        fig.savefig(p, dpi=150, metadata={"CreationDate": None} if p.endswith("pdf")
                    else {"Software": None})
    plt.close(fig)
    for p in paths:
        print(f"wrote {p}")
    return paths


def load_records(parser: Any, paths: Sequence[str]) -> list[RunResult]:
    """The run records at ``paths``, or ``parser.error`` naming the first unreadable one."""
    results = []
    for path in paths:
        try:
            results.append(RunResult.load(path))
        except (OSError, ValueError, KeyError, TypeError) as err:
            parser.error(f"{path}: not a readable run record ({err})")
    return results


def save_as(fig: plt.Figure, path: str) -> list[str]:
    """:func:`save` to ``path`` (its extension replaced by .png and .pdf)."""
    out, _ = os.path.splitext(path)
    return save(fig, os.path.dirname(out) or ".", os.path.basename(out))

