"""Check that a table's outputs exist and are well formed (what CI runs after the smoke table):

    python -m reproduce.check_outputs --out results/smoke table6

(more tables: more names, e.g. ``table6 table7``). For each table: ``<name>.csv`` has the tidy
columns, one row per (task, preferred objective, column, metric) of the experiment with at least
one seed and a finite mean; ``_signs.csv`` and ``_seeds.csv`` parse; ``.md`` and ``.tex`` are
non-empty and name the command that made them. Exits 1 with the problems listed otherwise.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence

import numpy as np
import pandas as pd

from reproduce.grid import registry
from reproduce.grid.experiments import get_experiment

__all__ = ["problems", "main", "ANOTHER_CPU"]

ANOTHER_CPU = ("  expected where the two were trained on different CPUs: floating-point results "
               "differ in their digits between machines (and tiny budgets amplify it); the smoke "
               "budget checks the pipeline, not the numbers. Each record names its machine in "
               "extra['machine'].")
COLUMNS = ["task", "preferred_objective", "algorithm", "metric", "mean", "std", "seeds",
           "paper_mean", "paper_std"]


def problems(name: str, out: str, only: Sequence[str] | None = None) -> list[str]:
    """What is wrong with table ``name``'s outputs under ``out`` (empty: nothing); ``only``: the
    tasks the table was restricted to."""
    exp = get_experiment(name)
    base = os.path.join(out, name)
    found = []
    for suffix in (".csv", "_signs.csv", "_seeds.csv", ".md", ".tex"):
        if not os.path.isfile(base + suffix):
            found.append(f"{base}{suffix} is missing")
    if found:
        return found
    table = pd.read_csv(base + ".csv")
    if list(table.columns) != COLUMNS:
        return [f"{base}.csv: columns {list(table.columns)}, expected {COLUMNS}"]
    expected = {(t, p, c.label, metric) for t, c in exp.cells(only) for p in exp.preferences(t)
                for metric in exp.metrics if registry.applies(c.algorithm, t)}
    have = set(zip(table.task, table.preferred_objective, table.algorithm, table.metric,
                   strict=True))
    for key in sorted(expected - have):
        found.append(f"{base}.csv: no row for {key}")
    bad = table[(table.seeds < 1) | ~np.isfinite(table["mean"])]
    for _, r in bad.iterrows():
        found.append(f"{base}.csv: {r.task} {r.preferred_objective} {r.algorithm} {r.metric} "
                     f"has no finite mean over {r.seeds} seed(s)")
    if not table.paper_mean.notna().any():
        found.append(f"{base}.csv: no paper values joined")
    pd.read_csv(base + "_signs.csv")
    pd.read_csv(base + "_seeds.csv")
    for suffix in (".md", ".tex"):
        with open(base + suffix) as fh:
            text = fh.read()
        if f"reproduce.{name}" not in text:
            found.append(f"{base}{suffix} does not name its command")
    return found


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.check_outputs", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("names", nargs="+", help="table modules, e.g. table6")
    parser.add_argument("--out", default=os.path.join("results", "smoke"))
    parser.add_argument("--only", nargs="+", default=None, metavar="TASK",
                        help="the tasks the tables were restricted to")
    parser.add_argument("--compare", default=None, metavar="DIR",
                        help="also report how far the means are from DIR's (e.g. the committed "
                             "results/smoke); informational, never a failure: outputs trained "
                             "on another CPU differ in their digits")
    args = parser.parse_args(argv)
    found = [p for name in args.names for p in problems(name, args.out, args.only)]
    if args.compare and not found:
        for name in args.names:
            ref_path = os.path.join(args.compare, f"{name}.csv")
            if not os.path.isfile(ref_path):
                print(f"{ref_path}: nothing to compare with")
                continue
            keys = ["task", "preferred_objective", "algorithm", "metric"]
            a = pd.read_csv(os.path.join(args.out, f"{name}.csv")).set_index(keys)["mean"]
            b = pd.read_csv(ref_path).set_index(keys)["mean"]
            common = a.index.intersection(b.index)
            diff = (a[common] - b[common]).abs()
            n_diff = int((diff > 1e-9).sum())
            print(f"{name}: {n_diff} of {len(common)} means differ from {ref_path} (max |Δ| "
                  f"{diff.max():.3g})")
            if n_diff:
                print(ANOTHER_CPU)
    for p in found:
        print(f"problem: {p}")
    if not found:
        print(f"outputs of {', '.join(args.names)} under {args.out}: well formed")
    return 1 if found else 0


if __name__ == "__main__":
    raise SystemExit(main())
