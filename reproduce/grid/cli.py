"""The command line every table and figure module shares:

    python -m reproduce.<name> [--budget smoke|small|paper] [--protocol paper|equal-compute]
                               [--seeds K | --seed-list S ...] [--executor local|ray] [--workers N]
                               [--address ADDR] [--only TASK ...] [--plan [--cores N]]

It runs the experiment's grid through the runner (finished runs are loaded from their records,
missing ones run; an interrupted grid resumes on the next call) and hands the results to the
table or figure as a :class:`Context`, which :mod:`reproduce.report.table_files` scores and
writes under ``results/<budget>/`` (``results/<budget>-equal-compute/`` under that protocol).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from collections.abc import Callable, Sequence

from envs.batched import default_threads
from pbmorl.core.interface import RunResult
from reproduce.grid import registry
from reproduce.grid.budgets import BUDGETS, PROTOCOLS, BudgetLevel, get_budget
from reproduce.grid.experiments import Experiment
from reproduce.grid.plan import PlannedRun, plan_runs, speed_check
from reproduce.grid.plan_estimate import attach_records, estimate_s
from reproduce.grid.plan_text import brief, format_plan
from reproduce.grid.runner import RECORD_ROOT, GridStopped, RecordStore, RunSpec, run_grid

__all__ = ["parse", "chosen_seeds", "all_seeds", "add_grid_arguments", "parse_checked",
           "run_experiment", "run_or_load", "Context", "show_plan", "plan_items",
           "within_admission"]


class Context:
    """What a table or figure module gets after its grid has run."""

    def __init__(self, exp: Experiment, budget: BudgetLevel, seeds: list[int],
                 results: dict[RunSpec, RunResult], out: str, command: str,
                 only: list[str] | None, total: int | None = None, complete: bool = False,
                 runs: str = RECORD_ROOT, planned: bool = False, selection: str = "") -> None:
        self.exp, self.budget, self.seeds, self.results = exp, budget, seeds, results
        self.planned = planned  # --plan: the plan was printed, nothing ran or is written
        self.runs = runs
        self.out, self.command, self.only, self.total = out, command, only, total
        # every run of the whole grid (no --only, no --no-run) finished: the outputs written
        # to ``out`` supersede any partial ones in ``out/partial/``
        # (:func:`reproduce.report.table_files.retire_partial`)
        self.complete = complete
        self.selection = selection  # what a partial grid was restricted to (``_partial_what``)

    def header(self) -> list[str]:
        lines = [f"Command: `{self.command}`", "", f"Budget: {self.budget.summary()}. "
                 f"{self.budget.description}.", "", f"Seeds: {self.seeds}. Runs: "
                 f"{len(self.results)} records under `{self.runs}/{self.budget.folder}/`.", "",
                 column_costs(self.results)]
        if self.total is not None and self.total > len(self.results):
            lines += ["", f"**Partial**: {len(self.results)} of {self.total} runs of the grid are "
                      "finished; rows without runs are missing and means cover the seeds done."]
        what = self.selection or (_partial_what(self.only, self.seeds, self.budget)
                                  if self.only or not all_seeds(self.seeds, self.budget.seeds)
                                  else "")
        if what:
            lines += ["", f"**Partial grid**: {what} (the whole grid's outputs are written one "
                      "folder up)."]
        return lines


def column_costs(results: dict[RunSpec, RunResult]) -> str:
    """A line with each column's K (policies trained in parallel) and training env steps per run
    (mean over its records, per task setting), as the records measured them."""
    per: dict[tuple[str, int, int], list[int]] = {}
    for spec, result in results.items():
        k = registry.parallel_policies(spec.algorithm, spec.task_id, spec.config)
        per.setdefault((spec.algorithm, k, spec.env_steps), []).append(result.train_env_steps)
    if not per:
        return "Training per column: no records."
    parts = [f"{alg} K = {k}, B = {b:,}: {round(sum(v) / len(v)):,}"
             for (alg, k, b), v in sorted(per.items())]
    return ("Training per column (K policies in parallel, per-policy budget B: mean training env "
            "steps per run in the records): " + "; ".join(parts) + ".")


def add_grid_arguments(parser: argparse.ArgumentParser, seeds_help: str, only_help: str) -> None:
    """The options every table and figure module shares (module docstring)."""
    parser.add_argument("--budget", default="small", choices=list(BUDGETS),
                        help="smoke (CI, minutes), small (one machine, hours; default) or "
                             "paper (Table 4, a cluster)")
    parser.add_argument("--protocol", default="paper", choices=list(PROTOCOLS),
                        help="paper (default: every policy trained in parallel gets the budget "
                             "B) or equal-compute (every method gets the same total B)")
    parser.add_argument("--seeds", type=int, default=None, help=seeds_help)
    parser.add_argument("--seed-list", type=int, nargs="+", default=None, metavar="S",
                        help="these seeds only, instead of 0..K-1 (for example the one seed an "
                             "earlier part left); the outputs go under <out>/partial/")
    parser.add_argument("--executor", default="local", choices=["local", "ray"])
    parser.add_argument("--workers", type=int, default=None,
                        help="parallel runs (default: the usable CPUs, or the Ray cluster's)")
    parser.add_argument("--address", default=None, help="Ray cluster address (--executor ray)")
    parser.add_argument("--only", nargs="+", default=None, metavar="TASK", help=only_help)
    parser.add_argument("--runs", default=RECORD_ROOT, help="record folder (results/runs)")
    parser.add_argument("--checkpoints", default=None, metavar="DIR",
                        help="folder of the runs' in-run checkpoints (default: $PBMORL_CHECKPOINTS"
                             ", else ~/.cache/pbmorl-suite/checkpoints): outside the work tree, "
                             "so a run cut off resumes from another clone or worktree")
    parser.add_argument("--out", default=None,
                        help="output folder (results/<budget>, or results/<budget>-equal-compute)")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--plan", action="store_true",
                        help="print the grid's runs, env steps per column and the estimated wall "
                             "time (from a ~10 s speed check here), then exit without training")
    parser.add_argument("--within", type=float, default=None, metavar="HOURS",
                        help="train one part of the grid: start only runs whose --plan "
                             "estimate (test episodes at the horizon) ends within HOURS from "
                             "now, longest first; the rest are left for a later call")
    parser.add_argument("--whole-machine", action="store_true",
                        help="one run at a time in this process on every usable CPU (physics "
                             "threads and MOPPO's update in two threads; the same records): "
                             "for runs too long for one core. --plan and --within then "
                             "estimate runs at that speed")
    parser.add_argument("--cores", type=int, default=None, metavar="N",
                        help="with --plan: also estimate the wall time on an N-core Ray cluster")
    parser.add_argument("--no-run", action="store_true",
                        help="run nothing: tabulate the finished records only (a partial grid's "
                             "table, marked as such, written to <out>/partial/; removed when the "
                             "whole grid's table is written to <out>)")


def chosen_seeds(args: argparse.Namespace, default: int) -> list[int]:
    """The seeds a command runs: ``--seed-list`` (sorted), else 0..K-1 with K ``--seeds`` or
    ``default`` (the budget's count)."""
    if args.seed_list is not None:
        return sorted(args.seed_list)
    return list(range(args.seeds if args.seeds is not None else default))


def all_seeds(seeds: Sequence[int], count: int) -> bool:
    """Whether ``seeds`` are exactly a budget's seeds 0..count-1 (a whole grid's)."""
    return list(seeds) == list(range(count))


def parse_checked(parser: argparse.ArgumentParser, argv: Sequence[str] | None
                  ) -> argparse.Namespace:
    """Parse, refusing a seed or worker count below 1."""
    args = parser.parse_args(argv)
    if args.seeds is not None and args.seeds < 1:
        parser.error("--seeds must be >= 1")
    if args.seed_list is not None:
        if args.seeds is not None:
            parser.error("--seeds and --seed-list do not go together: pick one")
        if min(args.seed_list) < 0 or len(set(args.seed_list)) < len(args.seed_list):
            parser.error(f"--seed-list takes distinct seeds >= 0, got {args.seed_list}")
    if args.workers is not None and args.workers < 1:
        parser.error("--workers must be >= 1")
    if args.whole_machine and (args.executor != "local" or (args.workers or 1) != 1):
        parser.error("--whole-machine runs one run at a time in this process: it does not go "
                     "with --executor ray or --workers above 1")
    if args.cores is not None and args.cores < 1:
        parser.error(f"--cores must be >= 1 (the Ray cluster's cores), got {args.cores}")
    if args.cores is not None and not args.plan:
        parser.error("--cores goes with --plan (the cluster estimate)")
    if args.within is not None and not args.within > 0:
        parser.error(f"--within must be a positive number of hours, got {args.within}")
    if args.within is not None and (args.plan or args.no_run):
        parser.error("--within trains a part of the grid; it does not go with --plan or "
                     "--no-run")
    return args


def parse(exp: Experiment, argv: Sequence[str] | None, what: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog=f"python -m reproduce.{exp.name}",
        description=f"Regenerates {what}: {exp.title}. Runs missing records of the grid "
                    f"(tasks: {', '.join(exp.tasks)}; columns: "
                    f"{', '.join(c.label for c in exp.columns)}), then writes "
                    f"results/<budget>/{exp.name}.* with the paper's values beside ours.")
    add_grid_arguments(parser, "number of seeds 0..K-1 (default: the budget's)",
                       f"restrict to these tasks ({', '.join(exp.tasks)})")
    parser.add_argument("--preferences", nargs="+", default=None, metavar="PREF",
                        help="restrict to these rows of each task (the DM's preferred "
                             "objective, e.g. f2); with --only, one row: --only MO-Hopper-v2 "
                             "--preferences f2")
    parser.add_argument("--columns", nargs="+", default=None, metavar="LABEL",
                        help="train only these columns ("
                             f"{', '.join(c.label for c in exp.columns)}); the other columns' "
                             "finished records are tabulated beside them, nothing else runs")
    args = parse_checked(parser, argv)
    if args.only:
        unknown = sorted(set(args.only) - set(exp.tasks))
        if unknown:
            parser.error(f"unknown task(s) for {exp.name}: {', '.join(unknown)}; choose from "
                         f"{', '.join(exp.tasks)}")
    try:
        exp.restricted(args.preferences, args.columns)
    except ValueError as err:
        parser.error(str(err))
    return args


def run_experiment(exp: Experiment, argv: Sequence[str] | None, what: str) -> Context:
    """Parse the command line and run (or load) the experiment's grid: ``--preferences``
    restricts its rows, ``--columns`` what trains (the other columns are loaded where their
    records exist)."""
    args = parse(exp, argv, what)
    exp = exp.restricted(args.preferences)
    budget = get_budget(args.budget).with_protocol(args.protocol)
    seeds = chosen_seeds(args, budget.seeds)
    specs = exp.specs(budget, seeds, args.only)
    trained = exp.restricted(columns=args.columns)
    words = list(sys.argv[1:] if argv is None else argv)
    command = " ".join(["python", "-m", f"reproduce.{exp.name}", *map(shlex.quote, words)])
    print(f"{exp.name}: {len(specs)} runs; {budget.summary()}", flush=True)
    planned = plan_runs(plan_items(trained, budget, seeds, args.only), args.runs)
    if show_plan(exp.name, planned, args):
        return Context(exp, budget, seeds, {}, "", command, args.only, len(specs), planned=True)
    results = _run_columns(specs, set(trained.specs(budget, seeds, args.only)), args, command,
                           within_admission(planned, args))
    done = {s: r for s, r in zip(specs, results, strict=True) if r is not None}
    out = args.out or os.path.join("results", budget.folder)
    whole = (not args.only and all_seeds(seeds, budget.seeds) and args.preferences is None
             and args.columns is None)  # the budget's whole grid
    selection = _partial_what(args.only, seeds, budget, args.preferences, args.columns)
    if args.no_run or not whole:  # never over a whole grid's outputs
        out = os.path.join(out, "partial")
    if args.no_run:
        print(f"{exp.name}: {len(done)} of {len(specs)} runs finished; tabulating those",
              flush=True)
    if not whole:
        print(f"{exp.name}: a partial grid ({selection}); outputs go to {out}/", flush=True)
    os.makedirs(out, exist_ok=True)
    complete = not args.no_run and whole and len(done) == len(specs)
    return Context(exp, budget, seeds, done, out, command, args.only, len(specs), complete,
                   args.runs, selection="" if whole else selection)


def _run_columns(specs: Sequence[RunSpec], trained: set[RunSpec], args: argparse.Namespace,
                 command: str, admit: Callable[[RunSpec], bool] | None = None
                 ) -> list[RunResult | None]:
    """The results of ``specs``: those in ``trained`` run or loaded (:func:`run_or_load`), the
    rest (columns not selected with ``--columns``) loaded where finished, else None."""
    if len(trained) == len(set(specs)):
        return run_or_load(specs, args, command, admit)
    ran = dict(zip(to_run := [s for s in specs if s in trained],
                   run_or_load(to_run, args, command, admit), strict=True))
    store = RecordStore(args.runs)
    return [ran[s] if s in ran else store.load(s, warn=False) for s in specs]


def plan_items(exp: Experiment, budget: BudgetLevel, seeds: Sequence[int],
                only: Sequence[str] | None) -> list[tuple[str, RunSpec, RunSpec]]:
    """(column label, spec, the same cell at the smoke budget) for every run of the grid."""
    smoke = get_budget("smoke").with_protocol(budget.protocol)
    return [(column.label, exp.spec(task, column, pref, seed, budget),
             exp.spec(task, column, pref, 0, smoke))
            for task, column in exp.cells(only) for pref in exp.preferences(task)
            for seed in seeds]


def show_plan(name: str, planned: Sequence[PlannedRun], args: argparse.Namespace) -> bool:
    """With ``--plan``: print the whole plan (speed check included) and return True (train
    nothing); else print its short block before the grid starts and return False."""
    if not args.plan:
        print(brief(name, planned), flush=True)
        return False
    check = speed_check(planned, whole_machine=args.whole_machine)
    attach_records(check, planned, args.runs)
    workers = 1 if args.whole_machine else args.workers or default_threads()
    print(format_plan(name, planned, check, workers, args.cores), flush=True)
    return True


def within_admission(planned: Sequence[PlannedRun], args: argparse.Namespace
                     ) -> Callable[[RunSpec], bool] | None:
    """With ``--within H``: after the speed check, a test that admits a run only while its
    estimate (every test episode at the horizon, the plan's high figure) still ends within H
    hours of now; None without it. Prints what fits at the start."""
    if getattr(args, "within", None) is None:
        return None
    check = speed_check(planned, whole_machine=getattr(args, "whole_machine", False))
    attach_records(check, planned, args.runs)
    estimate = {r.spec: estimate_s(r, check, planned, full_eval=True) for r in planned}
    deadline = time.time() + args.within * 3600.0
    pending = [r for r in planned if not r.done]
    fit = [r for r in pending if estimate[r.spec] <= args.within * 3600.0]
    print(f"--within {args.within:g} h: runs start only while their estimate ends by "
          f"{time.strftime('%H:%M', time.localtime(deadline))}; {len(fit)} of {len(pending)} "
          "missing runs fit on their own (estimates: --plan)", flush=True)
    return lambda spec: time.time() + estimate.get(spec, 0.0) <= deadline


def _partial_what(only: Sequence[str] | None, seeds: Sequence[int], budget: BudgetLevel,
                  preferences: Sequence[str] | None = None,
                  columns: Sequence[str] | None = None) -> str:
    parts = [f"--only {' '.join(only)}"] if only else []
    if preferences:
        parts.append(f"--preferences {' '.join(preferences)}")
    if columns:
        parts.append(f"--columns {' '.join(map(shlex.quote, columns))} trained")
    if not all_seeds(seeds, budget.seeds):
        parts.append(f"{len(seeds)} of the budget's {budget.seeds} seeds"
                     if all_seeds(seeds, len(seeds))  # 0..n-1: --seeds n
                     else f"seeds {', '.join(map(str, seeds))} of the budget's {budget.seeds}")
    return ", ".join(parts)


_EXIT = {"SIGINT": 130, "SIGTERM": 143}  # the shell's 128 + signal number


def run_or_load(specs: Sequence[RunSpec], args: argparse.Namespace, command: str = "",
                admit: Callable[[RunSpec], bool] | None = None) -> list[RunResult | None]:
    """The grid's results: with ``--no-run`` the finished records only (None where missing),
    else through the runner with the command line's executor options (``admit``: which missing
    runs may start, :func:`within_admission`), then one line ``N runs: X trained, Y loaded from
    records`` (and one with the runs left for a later part).

    A grid stopped by SIGINT or SIGTERM prints one line (what finished, what did not, how to
    resume) and exits with 130 or 143; finished records are kept."""
    unique = list(dict.fromkeys(specs))
    if args.no_run:
        store = RecordStore(args.runs)
        return [store.load(s, warn=False) for s in specs]
    counts: dict[str, int] = {}
    try:
        results = run_grid(specs, args.runs, executor=args.executor, workers=args.workers,
                           address=args.address, progress=not args.no_progress, counts=counts,
                           checkpoints=getattr(args, "checkpoints", None), admit=admit,
                           whole_machine=getattr(args, "whole_machine", False))
    except GridStopped as stop:
        done = counts.get("loaded", 0) + counts.get("trained", 0)
        print(f"stopped by {stop.signal_name}: {done} of {len(unique)} runs finished (records "
              f"kept under {args.runs}), {len(unique) - done} not; resume with: "
              f"{command or 'the same command'}", file=sys.stderr, flush=True)
        raise SystemExit(_EXIT.get(stop.signal_name, 1)) from None
    print(f"{len(unique)} runs: {counts['trained']} trained, {counts['loaded']} loaded from "
          "records", flush=True)
    if counts.get("deferred"):
        print(f"{counts['deferred']} runs left for a later part (their estimates would not end "
              f"within --within {args.within:g} h); resume with the same command", flush=True)
    return results
