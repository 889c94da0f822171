"""A table's outputs: the ``main`` of a table module (:func:`table_main`: its grid through
:func:`reproduce.grid.cli.run_experiment`, then :func:`write_table`), the table's files (``.csv``,
``_seeds.csv``, ``_signs.csv``, ``.md``, ``.tex``, a partial table's ``_progress.csv`` and its
cells' policies) and the retiring of superseded partial outputs (:func:`retire_partial`)."""

from __future__ import annotations

import glob
import os
from collections.abc import Callable, Sequence

import pandas as pd

from reproduce.grid.cli import Context, run_experiment
from reproduce.grid.experiments import Experiment
from reproduce.report import paper as paper_mod
from reproduce.report.tables import score, sign_checks, summarise, to_latex, to_markdown

__all__ = ["table_main", "write_table", "write_progress", "retire_partial"]


def retire_partial(out: str, name: str) -> list[str]:
    """Delete ``<out>/partial/<name>.*`` and ``<name>_*.*`` (with its cell policies and GIFs),
    the outputs of an earlier ``--no-run`` over a grid that has now been written complete to
    ``out``; returns the paths removed (``table1`` does not match ``table10``)."""
    part = os.path.join(out, "partial")
    paths = sorted(glob.glob(os.path.join(glob.escape(part), f"{glob.escape(name)}.*"))
                   + glob.glob(os.path.join(glob.escape(part), f"{glob.escape(name)}_*.*")))
    cells = os.path.join(part, "policies", name)
    if os.path.isdir(cells):  # the partial table's cell policies (reproduce.report.cell_policies)
        paths += sorted(glob.glob(os.path.join(glob.escape(cells), "*.npz")))
    videos = os.path.join(part, "videos")  # a Go2 table's GIFs (reproduce.go2.go2_outputs)
    paths += sorted(glob.glob(os.path.join(glob.escape(videos), f"{glob.escape(name)}_*.gif")))
    for p in paths:
        os.remove(p)
        print(f"removed the superseded partial output {p}")
    for folder in (cells, os.path.join(part, "policies"), videos):
        if os.path.isdir(folder) and not os.listdir(folder):
            os.rmdir(folder)
    if paths and os.path.isdir(part) and not os.listdir(part):
        os.rmdir(part)
    return paths


def write_table(ctx: Context) -> pd.DataFrame:
    """Score, compare with the paper and write ``<name>.csv``, ``_signs.csv``, ``.md``, ``.tex``."""
    exp = ctx.exp
    per_seed = score(exp, ctx.budget, ctx.seeds, ctx.results, ctx.only)
    paper = paper_mod.paper_values(exp.paper_table) if exp.paper_table else None
    table = summarise(exp, per_seed, paper)
    signs = sign_checks(exp, per_seed, table)
    base = os.path.join(ctx.out, exp.name)
    table.to_csv(f"{base}.csv", index=False)
    per_seed.to_csv(f"{base}_seeds.csv", index=False)
    signs.to_csv(f"{base}_signs.csv", index=False)
    md = to_markdown(exp, table, signs, ctx.header())
    with open(f"{base}.md", "w") as fh:
        fh.write(md)
    with open(f"{base}.tex", "w") as fh:
        fh.write(to_latex(exp, table, ctx.header()))
    if not ctx.complete:
        write_progress(ctx, f"{base}_progress.csv")
    print(md)
    from reproduce.report.cell_policies import write_cell_policies
    written, skipped = write_cell_policies(ctx, per_seed)
    print(f"{exp.name}: the ε*-setting policy of {len(written)} cell(s) under "
          f"{os.path.join(ctx.out, 'policies', exp.name)}/"
          + (f"; {len(skipped)} cell(s) without a stored policy" if skipped else ""), flush=True)
    if ctx.complete:
        retire_partial(ctx.out, exp.name)
    return table


def write_progress(ctx: Context, path: str) -> None:
    """A partial table's progress (what the README's progress line reads,
    :mod:`reproduce.report.verdict`): its budget, protocol, seeds, the selection it was restricted
    to, and its finished and total runs."""
    lo, hi = (min(ctx.seeds), max(ctx.seeds)) if ctx.seeds else (0, 0)
    seeds = "" if not ctx.seeds else str(lo) if lo == hi else f"{lo}-{hi}"
    pd.DataFrame([{"table": ctx.exp.name, "budget": ctx.budget.name,
                   "protocol": ctx.budget.protocol, "seeds": seeds, "selection": ctx.selection,
                   "runs_done": len(ctx.results), "runs_total": ctx.total}]).to_csv(
        path, index=False)


def table_main(exp: Experiment, argv: Sequence[str] | None = None,
               extra: Callable[[Context], None] | None = None) -> int:
    """The ``main`` of a table module."""
    ctx = run_experiment(exp, argv, f"Table {exp.paper_table}" if exp.paper_table else exp.name)
    if ctx.planned:
        return 0
    write_table(ctx)
    if extra is not None:
        extra(ctx)
    return 0
