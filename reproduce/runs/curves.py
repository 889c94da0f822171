"""Learning curves of stored run records against training env steps:

    python -m reproduce.curves RUN.json [...] [--metric objective|eps_star] [--objective i]
        [--preference fi] [--band minmax|std] [--x run|policy] [--log-x] [--out FILE.png]

Per algorithm, the mean over its seeds of a best-so-far value over every policy evaluated so far
(``RunResult.points``, all slots): the largest f_i (``objective``, raw units; i 1-based, default
the preferred objective, else f1) or ε* against the preference's golden value (``eps_star``, as
:mod:`reproduce.report.tables` scores it: thousands for MuJoCo, the distance to the golden point for
MMSD). Band: the seeds' min–max (default) or mean ± sample std (ddof 1). Each seed is a
right-continuous step function from its first to its last evaluation; seeds are aligned on the
union of their env-step counts and the line is drawn where every seed is defined (no
extrapolation). One task per figure. Writes FILE.png and FILE.pdf.

x: the run's training env steps (``run``, default), or env steps per policy (``policy``): the
run's steps divided by K, the policies it trains in parallel
(:func:`reproduce.grid.registry.parallel_policies`), the axis on which the paper's protocol
charges every column the same budget B (a K = 6 population and a one-network peer both end at
B; on the run's axis the population runs K times as far).

Records of one algorithm at several budgets (for example ``small`` beside ``paper``) are one
curve per (algorithm, budget B), labelled with B and drawn in the algorithm's colour, solid at the
largest B and dashed or dotted at the smaller ones; ``--log-x`` spreads the smaller budgets'
early steps.
"""

from __future__ import annotations

import argparse
import re
import shlex
import sys
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np

import envs
from pbmorl.core.interface import Budget, RunResult
from pbmorl.core.metrics import epsilon
from pbmorl.interactive.app import objective_units
from reproduce.report.figures import load_records, save_as
from reproduce.report.tables import golden_for

__all__ = ["Curve", "best_so_far", "align", "algorithm_curves", "budget_label",
           "resolve_preference", "curves_figure", "main", "METRICS", "BANDS", "AXES"]

METRICS = ("objective", "eps_star")
BANDS = ("minmax", "std")
AXES = ("run", "policy")  # x: the run's training env steps, or per policy (÷ K)
_XLABEL = {"run": "training env steps of the run",
           "policy": "training env steps per policy (the run's ÷ K policies in parallel)"}
_STYLES = ("-", "--", ":")  # the largest budget of a mixed set, the next, the rest
_PREF = re.compile(r"^(f|fz)([1-9])$")


@dataclass(frozen=True)
class Curve:
    """One algorithm's aligned seeds: ``steps`` (G,) env steps, ``values`` (k, G) per seed;
    ``budget`` their common budget where the set mixes budgets (else None)."""

    algorithm: str
    seeds: tuple[int, ...]
    steps: np.ndarray
    values: np.ndarray
    budget: Budget | None = None

    @property
    def mean(self) -> np.ndarray:
        """Mean over seeds, (G,)."""
        return self.values.mean(axis=0)

    def band(self, kind: str = "minmax") -> tuple[np.ndarray, np.ndarray]:
        """(low, high), (G,) each: the seeds' min and max, or mean ∓ sample std (0 for 1 seed)."""
        if kind == "minmax":
            return self.values.min(axis=0), self.values.max(axis=0)
        sd = self.values.std(axis=0, ddof=1) if len(self.seeds) > 1 else 0 * self.mean
        return self.mean - sd, self.mean + sd


def best_so_far(result: RunResult, metric: str, objective: int,
                golden: float | Sequence[float] | None = None, scale: float = 1.0,
                per: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(steps (n,), values (n,)) over the run's n distinct env-step counts: the largest f_objective
    (0-based) among the points evaluated at or before each, or ε* = min distance to ``golden``
    divided by ``scale`` (:func:`pbmorl.core.metrics.epsilon`); steps divided by ``per`` (float
    steps then: env steps per policy)."""
    if not result.points:
        raise ValueError(f"{result.algorithm} seed {result.seed} ({result.task_id}) has no "
                         "evaluated points")
    order = np.argsort([p.env_steps for p in result.points], kind="stable")
    F = np.array([result.points[j].objectives for j in order], dtype=float)
    steps = np.array([result.points[j].env_steps for j in order], dtype=np.int64)
    if metric == "objective":
        running = np.maximum.accumulate(F[:, objective])
    else:
        running = np.minimum.accumulate(epsilon(F, objective, golden, scale))
    grid, counts = np.unique(steps, return_counts=True)
    return (grid if per == 1 else grid / per), running[np.cumsum(counts) - 1]


def align(curves: Sequence[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Step-function (hold the last value) interpolation of k (steps, values) curves onto the union
    of their steps: (grid (G,), values (k, G)); NaN before a curve's first step or after its
    last."""
    grid = np.unique(np.concatenate([np.asarray(s) for s, _ in curves]))
    out = np.full((len(curves), len(grid)), np.nan)
    for k, (s, v) in enumerate(curves):
        idx = np.searchsorted(s, grid, side="right") - 1
        ok = (idx >= 0) & (grid <= s[-1])
        out[k, ok] = np.asarray(v, dtype=float)[idx[ok]]
    return grid, out


def resolve_preference(results: Sequence[RunResult], given: str | None) -> str | None:
    """The preference of the set: ``given`` (checked against each record's own DM preference),
    else the records' common one; None when no record names one (a-posteriori runs)."""
    if given is not None and not _PREF.match(given):
        raise ValueError(f"--preference must be f1, f2, ... (or fz1, ...), got {given!r}")
    own = {}
    for r in results:
        p = (r.extra.get("run_spec") or {}).get("preference")
        if p not in (None, "none"):
            own.setdefault(p, f"{r.algorithm} seed {r.seed}")
    if given is not None:
        for p, who in own.items():
            if p != given:
                raise ValueError(f"{who} was run for a DM preferring {p}, not {given}")
        return given
    if len(own) > 1:
        raise ValueError(f"records of different preferences mixed ({', '.join(sorted(own))}); "
                         "pass --preference or plot them separately")
    return next(iter(own), None)


def _setup(results: Sequence[RunResult], metric: str, objective: int | None,
           preference: str | None) -> tuple[envs.TaskSpec, str | None, int]:
    """The task, the preference and the 0-based objective the curves are of; checks them."""
    if not results:
        raise ValueError("no records to plot")
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; choose from {', '.join(METRICS)}")
    tasks = sorted({r.task_id for r in results})
    if len(tasks) > 1:
        raise ValueError(f"records of different tasks mixed ({', '.join(tasks)}); plot one "
                         "task at a time")
    spec = envs.task_spec(tasks[0])
    pref = resolve_preference(results, preference)
    p = None if pref is None else int(pref[-1]) - 1
    if p is not None and p >= spec.n_obj:
        raise ValueError(f"{spec.task_id} has {spec.n_obj} objectives; no preference {pref}")
    if metric == "objective":
        i = objective if objective is not None else (p or 0)
        if not 0 <= i < spec.n_obj:
            raise ValueError(f"{spec.task_id} has objectives f1..f{spec.n_obj}; got f{i + 1}")
        return spec, pref, i
    if spec.golden is None:
        raise ValueError(f"{spec.task_id} has no golden value: ε* is undefined there; use "
                         "--metric objective")
    if p is None:
        raise ValueError("ε* needs a preference and the records name none (a-posteriori runs "
                         "or records without a run_spec): pass --preference f1, ...")
    if objective is not None and objective != p:
        raise ValueError(f"ε* is measured on the preferred objective f{p + 1}; --objective "
                         "applies to --metric objective")
    return spec, pref, p


def algorithm_curves(results: Sequence[RunResult], metric: str = "objective",
                     objective: int | None = None, preference: str | None = None,
                     x: str = "run") -> dict[str, Curve]:
    """One :class:`Curve` per algorithm (first-appearance order) of records of one task, keyed
    by its name; where the records span several budgets, one per (algorithm, budget), keyed
    ``"<algorithm> at B = <env steps>"``. ``objective`` is 0-based (metric ``objective`` only;
    default the preference's); ``preference`` as :func:`resolve_preference` reads it; ``x`` one of
    :data:`AXES` (module docstring)."""
    if x not in AXES:
        raise ValueError(f"unknown x axis {x!r}; choose from {', '.join(AXES)}")
    spec, _, i = _setup(results, metric, objective, preference)
    mixed = len({r.budget for r in results}) > 1
    groups: dict[str, list[RunResult]] = {}
    for r in results:
        groups.setdefault(f"{r.algorithm} at {budget_label(r.budget)}" if mixed else r.algorithm,
                          []).append(r)
    out = {}
    for key, runs in groups.items():
        seeds = [r.seed for r in runs]
        if len(set(seeds)) < len(seeds):
            raise ValueError(f"{key}: seed {max(seeds, key=seeds.count)} appears twice (records "
                             "of different configurations mixed?)")
        raw = [best_so_far(r, metric, i, golden_for(spec.task_id, i, r) if metric == "eps_star"
                           else None, spec.eps_scale, _per(r) if x == "policy" else 1)
               for r in runs]
        grid, values = align(raw)
        keep = np.isfinite(values).all(axis=0)
        if not keep.any():
            raise ValueError(f"{key}: its seeds' evaluations share no env-step range")
        out[key] = Curve(runs[0].algorithm, tuple(seeds), grid[keep], values[:, keep],
                         runs[0].budget if mixed else None)
    return out


def budget_label(budget: Budget) -> str:
    """``"B = 8,000,000"``: env steps per task (``per_task``, the paper's protocol), with
    ``" in all"`` where the budget counts all policies together."""
    return f"B = {budget.env_steps:,}" + ("" if budget.per_task else " in all")


def _per(result: RunResult) -> int:
    """K, the policies the run trained in parallel (its algorithm's, for its task and config)."""
    from reproduce.grid import registry

    return registry.parallel_policies(result.algorithm, result.task_id, result.config)


def curves_figure(results: Sequence[RunResult], metric: str = "objective",
                  objective: int | None = None, preference: str | None = None,
                  band: str = "minmax", command: str = "", x: str = "run",
                  log_x: bool = False) -> plt.Figure:
    """The learning-curve figure (see the module docstring); ``objective`` 0-based; ``log_x`` a
    logarithmic env-step axis."""
    if band not in BANDS:
        raise ValueError(f"unknown band {band!r}; choose from {', '.join(BANDS)}")
    curves = algorithm_curves(results, metric, objective, preference, x)
    spec, pref, i = _setup(results, metric, objective, preference)
    fig, ax = plt.subplots(figsize=(5.0, 3.4))
    colors = {alg: f"C{k % 10}" for k, alg in enumerate(dict.fromkeys(
        c.algorithm for c in curves.values()))}  # one colour per algorithm, across budgets
    sizes = sorted({c.budget.env_steps for c in curves.values() if c.budget}, reverse=True)
    names = []
    for key, c in curves.items():
        low, high, color = *c.band(band), colors[c.algorithm]
        style = "-" if c.budget is None else _STYLES[min(sizes.index(c.budget.env_steps), 2)]
        label = f"{key} ({len(c.seeds)} seed{'s' * (len(c.seeds) > 1)})"
        names.append(label)
        if len(c.steps) == 1:  # evaluated once (e.g. at the end): a point with its spread
            ax.errorbar(c.steps, c.mean, yerr=[c.mean - low, high - c.mean], fmt="o", ms=3,
                        capsize=2, color=color, label=label)
            continue
        ax.plot(c.steps, c.mean, drawstyle="steps-post", color=color, lw=1.2, ls=style,
                label=label)
        ax.fill_between(c.steps, low, high, step="post", color=color, alpha=0.2, lw=0)
    if log_x:
        ax.set_xscale("log")
    ylabel = (f"best f{i + 1} {spec.objective_names[i]} {objective_units(spec.task_id)[i]}"
              if metric == "objective" else "ε* (thousands)" if spec.eps_scale == 1000
              else "ε* (distance to the golden point, return units)")
    ax.set_xlabel(_XLABEL[x], fontsize=7)
    ax.set_ylabel(ylabel, fontsize=7)
    kind = ("no preference" if pref is None else
            f"fuzzy, 0.7 on f{pref[-1]}" if pref.startswith("fz") else f"DM prefers f{pref[-1]}")
    spread = "seeds' min–max" if band == "minmax" else "mean ± sample std over seeds"
    ax.set_title(f"{spec.task_id}, {kind} (band: {spread})", fontsize=8)
    ax.tick_params(labelsize=6)
    pairs = sorted(zip(*ax.get_legend_handles_labels(), strict=True),
                   key=lambda hl: names.index(hl[1]))  # errorbars come last otherwise
    ax.legend(*zip(*pairs, strict=True), fontsize=6, loc="best")
    lines = textwrap.wrap(command, 150, max_lines=4, placeholder=" …")
    fig.tight_layout(rect=(0, 0.02 + 0.022 * len(lines), 1, 1))
    if lines:
        fig.text(0.01, 0.005, "\n".join(lines), fontsize=5, color="gray", va="bottom")
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.curves", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="run records (JSON) of one task")
    parser.add_argument("--metric", choices=METRICS, default="objective")
    parser.add_argument("--objective", type=int, help="i of f_i, 1-based (--metric objective)")
    parser.add_argument("--preference", help="f1, f2, ... (ε* of a-posteriori runs needs it)")
    parser.add_argument("--band", choices=BANDS, default="minmax")
    parser.add_argument("--x", choices=AXES, default="run",
                        help="the run's training env steps, or per policy (÷ K)")
    parser.add_argument("--log-x", action="store_true", help="a logarithmic env-step axis")
    parser.add_argument("--out", default="curves.png", help="output file (.png; a .pdf too)")
    args = parser.parse_args(argv)
    results = load_records(parser, args.runs)
    words = list(sys.argv[1:] if argv is None else argv)
    command = " ".join(["python", "-m", "reproduce.curves", *map(shlex.quote, words)])
    objective = None if args.objective is None else args.objective - 1
    try:
        fig = curves_figure(results, args.metric, objective, args.preference, args.band, command,
                            args.x, args.log_x)
    except ValueError as err:
        parser.error(str(err))
    save_as(fig, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
