"""Go2 tables (1, 5, 13, 14, 15): run or load the grid, score the chosen policies, write outputs.

    python -m reproduce.table1 [--budget smoke|small|paper|go2-walk] [--seeds K]
                               [--executor local|ray] [--workers N] [--address ADDR] [--no-run]
                               [--plan [--cores N]] [--videos STEPS]

A row's policy is the one the run returns as chosen (``extra["chosen"]``): for PBMORL the EP member
of highest utility for the run's simulated DM (:class:`pbmorl.core.go2_profiles.Go2ProfileDM`, the
paper's "representative policy"), for scalarised PPO its final policy. Its average speed (m/s) and
average torque (N·m) are the evaluation measures of :mod:`pbmorl.core.moppo.evaluate` (total
distance / total time and the mean over all steps of ‖τ‖₂, over the evaluation protocol's test runs;
go2.md §7). Written under ``results/<budget>/``: ``<name>.csv`` (tidy: one row per table row and
metric, mean, std, seeds, the paper's value), ``<name>_seeds.csv`` (every run's chosen policy),
``<name>_claims.csv`` (Tables 1 and 5: the paper's claims, ours beside the paper's, and whether
each holds), ``.md`` and ``.tex``; the chosen policy of every run under ``policies/<name>/`` and,
with ``--videos``, a GIF of each PBMORL run's under ``videos/`` (:mod:`reproduce.go2.go2_outputs`);
``<name>_pbmorl.{csv,md,png,pdf}``: every policy the PBMORL runs evaluated, with its training
weight and speed (:mod:`reproduce.go2.go2_steering`).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

import envs
from pbmorl.core.interface import RunResult
from reproduce.go2.go2_claims import claim_table, claims
from reproduce.go2.go2_experiments import Go2Experiment, Go2Row, go2_seeds
from reproduce.grid.budgets import BudgetLevel, get_budget, protocol_summary
from reproduce.grid.cli import (
    add_grid_arguments,
    all_seeds,
    chosen_seeds,
    column_costs,
    parse_checked,
    run_or_load,
    show_plan,
    within_admission,
)
from reproduce.grid.plan import plan_runs
from reproduce.grid.runner import RECORD_ROOT, RunSpec
from reproduce.report import paper as paper_mod
from reproduce.report.figures import save
from reproduce.report.table_files import retire_partial

__all__ = ["Go2Context", "run_go2", "per_seed", "summarise", "claims", "claim_table", "to_markdown",
           "to_latex", "go2_table_main", "go2_fig_main", "METRICS"]

METRICS = {"avg_speed_mps": ("speed", "average speed (m/s)"),
           "avg_torque_nm": ("torque", "average torque (N·m)")}


@dataclass
class Go2Context:
    """A Go2 experiment after its grid ran: the runs of each (row, seed) that finished."""

    exp: Go2Experiment
    budget: BudgetLevel
    seeds: list[int]
    results: dict[tuple[Go2Row, int], RunResult]
    out: str
    command: str
    total: int
    skipped: bool = False  # --only named other tasks: nothing ran, nothing is written
    planned: bool = False  # --plan: the plan was printed, nothing ran or is written
    complete: bool = False  # every run finished (not --no-run): supersedes out/partial/
    runs: str = RECORD_ROOT  # the records folder used
    specs: dict[RunSpec, RunResult | None] = field(default_factory=dict)  # each run's record
    videos: int | None = None  # --videos: steps of each PBMORL run's GIF

    def header(self) -> list[str]:
        b, task = self.budget, self.exp.task_id
        lines = [f"Command: `{self.command}`", "", f"Budget: {b.name}: B = {b.steps(task):,} "
                 f"training env steps; {protocol_summary(b.protocol)}; {b.n_queries} queries "
                 f"(PBMORL); MOPPO overrides: {b.moppo_for(task) or 'task defaults'}. "
                 f"{b.description}.", "",
                 f"Task: {task}. Seeds: "
                 f"{self.seeds}. Runs: {len(self.results)} records under "
                 f"`{self.runs}/{self.budget.folder}/`.", "",
                 column_costs({s: r for s, r in self.specs.items() if r is not None})]
        if self.total > len(self.results):
            lines += ["", f"**Partial**: {len(self.results)} of {self.total} runs finished; rows "
                      "without runs are missing and means cover the seeds done."]
        return lines


def _parse(exp: Go2Experiment, argv: Sequence[str] | None, budget: str = "small"
           ) -> argparse.Namespace:
    what = f"Table {exp.paper_table}" if exp.paper_table else exp.name
    parser = argparse.ArgumentParser(
        prog=f"python -m reproduce.{exp.name}",
        description=f"Regenerates {what}: {exp.title}. Runs the missing records of its grid "
                    f"({len(exp.rows)} rows on {exp.task_id}), then writes "
                    f"results/<budget>/{exp.name}.* with the paper's values beside ours.")
    add_grid_arguments(parser, "number of seeds 0..K-1 (default: 1; the budget's at paper)",
                       f"run only if {exp.task_id} is among these tasks (as reproduce.all "
                       "passes it to every module)")
    parser.set_defaults(budget=budget)
    if exp.paper_table is not None:
        parser.add_argument("--videos", type=int, default=None, metavar="STEPS",
                            help="also render a GIF of each PBMORL row's chosen policy: the "
                                 "first STEPS steps of its first test episode "
                                 "(reproduce.watch), to <out>/videos/")
    parser.add_argument("--rows", nargs="+", default=None, metavar="ALGORITHM[:PREFERENCE]",
                        help="run only these rows, by registry name and, optionally, "
                             "preference (e.g. Scalarized-PPO, PBMORL:high), or by the row's "
                             "label (e.g. 'Scalarized PPO basic reward [0.9, 0.1]'); the "
                             "outputs go under <out>/partial/")
    args = parse_checked(parser, argv)
    bad = [p for p in args.rows or () if not _selected(exp.rows, [p])]
    if bad:
        known = sorted({f"{r.algorithm}:{r.preference}" for r in exp.rows})
        labels = "; ".join(dict.fromkeys(r.label for r in exp.rows))
        parser.error(f"--rows: no row matches {', '.join(bad)}; rows: {', '.join(known)}; "
                     f"labels: {labels}")
    if getattr(args, "videos", None) is not None and args.videos < 1:
        parser.error(f"--videos must be >= 1 (steps), got {args.videos}")
    unknown = sorted(set(args.only or ()) - set(envs.TASKS))  # a typo must not skip silently
    if unknown:
        parser.error(f"unknown task(s): {', '.join(unknown)}; choose from {', '.join(envs.TASKS)}")
    return args


def _selected(rows: Sequence[Go2Row], patterns: Sequence[str] | None) -> list[Go2Row]:
    """The rows that ``--rows`` names (all of them without it): ``ALGORITHM``,
    ``ALGORITHM:PREFERENCE`` or a row's label (which alone tells apart the scalarised-PPO rows:
    they share the algorithm and the preference ``none``)."""
    if not patterns:
        return list(rows)
    wanted = [tuple(p.split(":", 1)) if ":" in p else (p, None) for p in patterns]
    return [r for r in rows
            if r.label in patterns
            or any(r.algorithm == a and p in (None, r.preference) for a, p in wanted)]


def run_go2(exp: Go2Experiment, argv: Sequence[str] | None, budget: str = "small"
            ) -> Go2Context:
    """Parse the command line (``budget``: the default of ``--budget``) and run (or load) the
    experiment's grid."""
    args = _parse(exp, argv, budget)
    budget = get_budget(args.budget).with_protocol(args.protocol)
    out = args.out or os.path.join("results", budget.folder)
    if args.only and exp.task_id not in args.only:
        print(f"{exp.name}: skipped ({exp.task_id} is not in --only)", flush=True)
        return Go2Context(exp, budget, [], {}, out, "", 0, skipped=True)
    seeds = chosen_seeds(args, go2_seeds(budget))
    rows = _selected(exp.rows, args.rows)
    cells = [(row, seed) for row in rows for seed in seeds]
    specs: list[RunSpec] = [exp.spec(row, seed, budget) for row, seed in cells]
    words = list(sys.argv[1:] if argv is None else argv)
    command = " ".join(["python", "-m", f"reproduce.{exp.name}", *map(shlex.quote, words)])
    print(f"{exp.name}: {len(set(specs))} runs; {budget.summary()}", flush=True)
    smoke = get_budget("smoke").with_protocol(budget.protocol)
    planned = plan_runs([(row.label, spec, exp.spec(row, 0, smoke))
                         for (row, _), spec in zip(cells, specs, strict=True)], args.runs)
    if show_plan(exp.name, planned, args):
        return Go2Context(exp, budget, seeds, {}, out, command, len(cells), planned=True)
    results = run_or_load(specs, args, command, within_admission(planned, args))
    done = {cell: r for cell, r in zip(cells, results, strict=True) if r is not None}
    whole = all_seeds(seeds, go2_seeds(budget)) and len(rows) == len(exp.rows)
    if args.no_run or not whole:  # never over a whole grid's outputs
        out = os.path.join(out, "partial")
    os.makedirs(out, exist_ok=True)
    complete = not args.no_run and whole and len(done) == len(cells)
    return Go2Context(exp, budget, seeds, done, out, command, len(exp.rows) * len(seeds),
                      complete=complete, runs=args.runs,
                      specs=dict(zip(specs, results, strict=True)),
                      videos=getattr(args, "videos", None))


# ---------------------------------------------------------------------------- scoring
def per_seed(ctx: Go2Context) -> pd.DataFrame:
    """One row per finished run: its chosen policy's objectives and measures."""
    rows = []
    for (row, seed), result in ctx.results.items():
        chosen = result.extra.get("chosen")
        if chosen is None:
            raise ValueError(f"{row.label} seed {seed}: the record has no chosen policy (was it "
                             "made before the Go2 tables existed? delete it to rerun)")
        ms = chosen["measures"]
        rows.append({"table": ctx.exp.paper_table, "task": ctx.exp.task_id,
                     "preference": row.paper_preference, "setting": row.label,
                     "policy": row.policy or "", "seed": seed,
                     "avg_speed_mps": ms["speed"], "avg_torque_nm": ms["torque"],
                     "survived": ms["survived"], "torque_abs_mean": ms["torque_abs_mean"],
                     "torque_abs_sum": ms["torque_abs_sum"],
                     "objectives": json.dumps([round(float(x), 4) for x in chosen["objectives"]]),
                     "ep_size": len(result.ep_objectives), "status": result.status,
                     "train_env_steps": result.train_env_steps})
    return pd.DataFrame(rows)


def _paper(exp: Go2Experiment) -> pd.DataFrame | None:
    if exp.paper_table is None:
        return None
    path = os.path.join(paper_mod.OUT, f"table{exp.paper_table:02d}.csv")
    return pd.read_csv(path, keep_default_na=False)


def summarise(ctx: Go2Context, seeds_df: pd.DataFrame) -> pd.DataFrame:
    """Tidy: one row per (table row, metric) with mean, std (over seeds), seeds, paper value."""
    paper = _paper(ctx.exp)
    out = []
    for row in ctx.exp.rows:
        sub = seeds_df[(seeds_df.setting == row.label)
                       & (seeds_df.preference == row.paper_preference)] if len(seeds_df) else None
        F = ""  # the mean objective vector of the chosen policies, over seeds
        if sub is not None and len(sub):
            F = json.dumps([round(float(x), 2) for x in
                            np.mean([json.loads(v) for v in sub.objectives], axis=0)])
        for metric in METRICS:
            vals = sub[metric].to_numpy(float) if sub is not None else np.array([])
            ref, ref_F = np.nan, ""
            if paper is not None:
                hit = paper[(paper.preference == row.paper_preference)
                            & (paper.setting == row.label) & (paper.metric == metric)]
                ref = float(hit.value.iloc[0]) if len(hit) else np.nan
                if len(hit) and "reward_vector" in hit:  # Table 5 prints the objectives
                    ref_F = str(hit.reward_vector.iloc[0])
            out.append({"table": ctx.exp.paper_table, "task": ctx.exp.task_id,
                        "preference": row.paper_preference, "setting": row.label,
                        "policy": row.policy or "", "metric": metric,
                        "mean": float(vals.mean()) if vals.size else np.nan,
                        "std": float(vals.std(ddof=1)) if vals.size > 1 else np.nan,
                        "seeds": int(vals.size), "paper": ref, "objectives": F,
                        "paper_objectives": ref_F})
    return pd.DataFrame(out)


def _fmt(mean: float, std: float) -> str:
    if not np.isfinite(mean):
        return "—"
    return f"{mean:.3f}" + (f" ± {std:.3f}" if np.isfinite(std) else "")


def _grid(table: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    with_F = bool((table.paper_objectives.fillna("") != "").any())  # Table 5
    head = ["Preference", "Setting", "Policy", "Speed ours (m/s)", "Speed paper",
            "Torque ours (N·m)", "Torque paper", "Seeds"]
    if with_F:
        head += ["Objectives ours", "Objectives paper"]
    body = []
    for (pref, setting, policy), g in table.groupby(["preference", "setting", "policy"],
                                                     sort=False):
        s = g[g.metric == "avg_speed_mps"].iloc[0]
        t = g[g.metric == "avg_torque_nm"].iloc[0]
        body.append([pref or "—", setting, policy or "—", _fmt(s["mean"], s["std"]),
                     "—" if not np.isfinite(s.paper) else f"{s.paper:g}",
                     _fmt(t["mean"], t["std"]),
                     "—" if not np.isfinite(t.paper) else f"{t.paper:g}", str(int(s.seeds))])
        if with_F:
            body[-1] += [s.objectives or "—", s.paper_objectives or "—"]
    return head, body


def to_markdown(ctx: Go2Context, table: pd.DataFrame, checks: list[str]) -> str:
    head, body = _grid(table)
    lines = [f"# {ctx.exp.name}: {ctx.exp.title}", "", *ctx.header(), "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    if checks:
        lines += ["", "Claims of the paper, checked on our numbers:", "", *checks]
    lines += ["", "Speed: total world-x distance / total time of the test runs; torque: mean "
              "over every step of ‖τ‖₂ of the 12 applied torques (go2.md §7; the paper does "
              "not define its torque metric). ± is the std over seeds."]
    return "\n".join(lines) + "\n"


def to_latex(ctx: Go2Context, table: pd.DataFrame) -> str:
    head, body = _grid(table)

    def esc(x: str) -> str:
        for a, b in (("_", r"\_"), ("^", r"\^{}"), ("{", r"\{"), ("}", r"\}"), ("±", r"$\pm$"),
                     ("—", "--"), ("·", r"$\cdot$"), ("%", r"\%")):
            x = x.replace(a, b)
        return x

    lines = [f"% {ctx.exp.name}: {ctx.exp.title}"] + [f"% {h}" for h in ctx.header()]
    lines += [r"\begin{tabular}{lll" + "c" * (len(head) - 3) + "}", r"\hline",
              " & ".join(esc(h) for h in head) + r" \\", r"\hline"]
    lines += [" & ".join(esc(c) for c in row) + r" \\" for row in body]
    lines += [r"\hline", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def write_go2_table(ctx: Go2Context) -> pd.DataFrame:
    seeds_df = per_seed(ctx)
    table = summarise(ctx, seeds_df)
    base = os.path.join(ctx.out, ctx.exp.name)
    table.to_csv(f"{base}.csv", index=False)
    seeds_df.to_csv(f"{base}_seeds.csv", index=False)
    checks = claim_table(ctx, seeds_df)
    if len(checks):
        checks.to_csv(f"{base}_claims.csv", index=False)
    elif os.path.exists(f"{base}_claims.csv"):  # an earlier write's claims no longer apply
        os.remove(f"{base}_claims.csv")
    md = to_markdown(ctx, table, claims(ctx, seeds_df))
    with open(f"{base}.md", "w") as fh:
        fh.write(md)
    with open(f"{base}.tex", "w") as fh:
        fh.write(to_latex(ctx, table))
    print(md)
    if ctx.complete:
        retire_partial(ctx.out, ctx.exp.name)
    return table


def _report(name: str, what: str, folder: str, done: list[str], skipped: list[str]) -> None:
    print(f"{name}: {len(done)} {what} under {folder}/", flush=True)
    for why in skipped:
        print(f"{name}: skipped {why}", flush=True)


def go2_table_main(exp: Go2Experiment, argv: Sequence[str] | None = None) -> int:
    """The ``main`` of a Go2 table module (with ``--videos``, a GIF per PBMORL run)."""
    from reproduce.go2.go2_outputs import write_go2_policies, write_videos
    from reproduce.go2.go2_steering import write_steering

    ctx = run_go2(exp, argv)
    if not (ctx.skipped or ctx.planned):
        write_go2_table(ctx)
        steering = write_steering(ctx)
        if steering:
            print(f"{exp.name}: PBMORL's evaluated policies in {', '.join(steering)}", flush=True)
        _report(exp.name, "chosen policies", os.path.join(ctx.out, "policies", exp.name),
                *write_go2_policies(ctx))
        if ctx.videos is not None:
            _report(exp.name, "video(s)", os.path.join(ctx.out, "videos"),
                    *write_videos(ctx, ctx.videos))
    return 0


def go2_fig_main(exp: Go2Experiment, draw: Callable[[Go2Context], Any],
                 argv: Sequence[str] | None = None) -> int:
    """The ``main`` of a Go2 figure module: run (or load) its grid, draw, save with the command."""
    ctx = run_go2(exp, argv)
    if ctx.skipped or ctx.planned:
        return 0
    fig = draw(ctx)
    fig.text(0.01, 0.005, f"{ctx.command}  |  budget {ctx.budget.name}, protocol "
             f"{ctx.budget.protocol}, B = {ctx.budget.steps(ctx.exp.task_id):,} per policy",
             fontsize=5, color="gray")
    save(fig, ctx.out, exp.name)
    if ctx.complete:
        retire_partial(ctx.out, exp.name)
    return 0
