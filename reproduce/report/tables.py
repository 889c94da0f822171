"""Scores stored runs and writes a table beside the paper's numbers: tidy CSV, Markdown, LaTeX.

- Per run and preference: ε* and ε̄ of the output set (:mod:`pbmorl.core.metrics`, thousands for
  MuJoCo as the paper prints them). A-posteriori runs (preference ``"none"``) are scored for
  every preference of their task.
- Per (task, preferred objective, column, metric): mean, sample std (ddof 1) and seed count,
  beside the paper's mean and std (:func:`reproduce.report.paper.paper_values`).
- MMSD (``MMSD-v1``): ε is the Euclidean distance to the golden *point* of
  :mod:`envs.mmsd_golden` (the attainable return vector that maximises the preferred objective,
  then the others in index order, exact on the deterministic model), in the returns' own units
  (each in [0, 1]), because the golden hyperplanes f1 = 1 and f3 = 1 are reached by every
  method; the tables say so in a header line.
- Sign checks: for every peer column and row, the reference column's outcome against the peer,
  ours and the paper's: ``win`` (lower mean ε), ``loss``, or ``level`` when the two means are
  equal at the printed precision (3 decimals; e.g. both reach the golden value, ε = 0), like the
  paper's ≈. Ours agrees with the paper's when the two outcomes are the same (level with level).
  Beside it the two-sided Wilcoxon rank-sum (Mann–Whitney U, scipy) p-value over seeds (NaN below
  2 seeds each); with n seeds a side its smallest exact value is 2 / C(2n, n): 0.1 for 3 seeds,
  so p < 0.05 cannot occur, and 0.0079 for 5. With ties scipy's normal approximation can go
  lower, so the summary counts p < 0.05 on win/loss rows only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy.stats import mannwhitneyu

import envs
from envs.mmsd_golden import golden_point
from pbmorl.core.interface import RunResult
from pbmorl.core.metrics import eps_bar, eps_star
from reproduce.grid.budgets import BudgetLevel
from reproduce.grid.experiments import Experiment
from reproduce.grid.runner import RunSpec

__all__ = ["score", "golden_for", "summarise", "sign_checks", "outcome", "min_rank_sum_p",
           "to_markdown", "to_latex", "golden_note", "sign_summary", "METRIC_NAMES", "DECIMALS",
           "OUTCOMES"]

METRIC_NAMES = {"eps_star": "ε*", "eps_bar": "ε̄"}
_METRICS = {"eps_star": eps_star, "eps_bar": eps_bar}
DECIMALS = 3  # the tables print means to 3 decimals; equal printed means are level
OUTCOMES = ("win", "loss", "level")


def _uses_golden_point(task: str) -> bool:
    return envs.task_spec(task).golden_point


def golden_for(task: str, i: int, result: RunResult) -> float | tuple[float, ...]:
    """The golden value ε is measured against: MuJoCo's hyperplane value, MMSD's golden point
    (for the run's own simulator options)."""
    spec = envs.task_spec(task)
    assert spec.golden is not None
    if _uses_golden_point(task):
        options = (result.config or {}).get("env_options") or {}
        return golden_point(i, task, **options).objectives
    return spec.golden[i]


def score(exp: Experiment, budget: BudgetLevel, seeds: Sequence[int],
          results: dict[RunSpec, RunResult], only: Sequence[str] | None = None) -> pd.DataFrame:
    """One row per (task, preference, column, metric, seed): columns task, preferred_objective,
    algorithm (the column label), metric, seed, value, status."""
    rows = []
    for task, column in exp.cells(only):
        spec_t = envs.task_spec(task)
        assert spec_t.golden is not None
        for pref in exp.preferences(task):
            i = int(pref[-1]) - 1
            for seed in seeds:
                result = results.get(exp.spec(task, column, pref, seed, budget))
                if result is None:
                    continue
                F = np.asarray(result.ep_objectives, dtype=float)
                golden = golden_for(task, i, result)
                for metric in exp.metrics:
                    value = (_METRICS[metric](F, i, golden, spec_t.eps_scale)
                             if len(F) else math.nan)
                    rows.append({"task": task, "preferred_objective": pref,
                                 "algorithm": column.label, "metric": metric, "seed": seed,
                                 "value": value, "status": result.status})
    cols = ["task", "preferred_objective", "algorithm", "metric", "seed", "value", "status"]
    return pd.DataFrame(rows, columns=cols)


def _paper_key(exp: Experiment) -> dict[str, str]:
    return {c.label: c.paper_label or c.label for c in exp.columns}


def summarise(exp: Experiment, per_seed: pd.DataFrame, paper: pd.DataFrame | None
              ) -> pd.DataFrame:
    """The tidy table: task, preferred_objective, algorithm, metric, mean, std, seeds,
    paper_mean, paper_std (NaN where the paper has no value)."""
    keys = ["task", "preferred_objective", "algorithm", "metric"]
    g = per_seed.groupby(keys, sort=False)["value"]
    out = pd.DataFrame({"mean": g.mean(), "std": g.std(ddof=1), "seeds": g.count()}).reset_index()
    out["paper_mean"], out["paper_std"] = math.nan, math.nan
    if paper is not None and len(out):
        ref = paper.set_index(keys)[["mean", "std"]]
        label = _paper_key(exp)
        for idx, row in out.iterrows():
            key = (row.task, row.preferred_objective, label.get(row.algorithm, row.algorithm),
                   row.metric)
            if key in ref.index:
                hit = ref.loc[key]
                hit = hit.iloc[0] if isinstance(hit, pd.DataFrame) else hit
                out.loc[idx, "paper_mean"] = float(hit["mean"])
                out.loc[idx, "paper_std"] = (float(hit["std"]) if pd.notna(hit["std"])
                                             else math.nan)
    return out


def _printed(x: float) -> str:
    text = f"{x:.{DECIMALS}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text  # -0.000 is 0.000


def outcome(reference_mean: float, peer_mean: float) -> str | None:
    """The reference column's result against a peer on one row (lower ε is better): ``"level"``
    when the means are equal at the printed precision (this covers a row where both reach the
    golden value, ε = 0), else ``"win"`` (reference lower) or ``"loss"``; None if either mean is
    missing."""
    if not (np.isfinite(reference_mean) and np.isfinite(peer_mean)):
        return None
    if _printed(reference_mean) == _printed(peer_mean):
        return "level"
    return "win" if peer_mean > reference_mean else "loss"


def min_rank_sum_p(n1: int, n2: int) -> float:
    """The smallest two-sided exact rank-sum p with samples of n1 and n2 (no ties):
    2 / C(n1 + n2, n1), e.g. 0.1 for 3 and 3, 0.0079 for 5 and 5."""
    return min(1.0, 2.0 / math.comb(n1 + n2, n1))


def sign_checks(exp: Experiment, per_seed: pd.DataFrame, table: pd.DataFrame) -> pd.DataFrame:
    """Per row and peer: ours (peer − reference mean) and the paper's advantage, both outcomes
    (:func:`outcome`: win, loss or level for the reference column), whether they agree (level
    with level counts as agreement; None without a paper value), the rank-sum p."""
    reference = exp.columns[0].label
    rows = []
    for (task, pref, metric), block in table.groupby(
            ["task", "preferred_objective", "metric"], sort=False):
        ref = block[block.algorithm == reference]
        if ref.empty:
            continue
        ref_row = ref.iloc[0]
        ref_vals = per_seed[(per_seed.task == task) & (per_seed.preferred_objective == pref)
                            & (per_seed.metric == metric) & (per_seed.algorithm == reference)]
        for _, peer in block[block.algorithm != reference].iterrows():
            peer_vals = per_seed[(per_seed.task == task) & (per_seed.preferred_objective == pref)
                                 & (per_seed.metric == metric)
                                 & (per_seed.algorithm == peer.algorithm)]
            ours = peer["mean"] - ref_row["mean"]
            paper = peer["paper_mean"] - ref_row["paper_mean"]
            a, b = ref_vals.value.dropna().to_numpy(), peer_vals.value.dropna().to_numpy()
            p = (float(mannwhitneyu(a, b, alternative="two-sided").pvalue)
                 if len(a) >= 2 and len(b) >= 2 else math.nan)
            ours_out = outcome(ref_row["mean"], peer["mean"])
            paper_out = outcome(ref_row["paper_mean"], peer["paper_mean"])
            agrees = (ours_out == paper_out
                      if ours_out is not None and paper_out is not None else None)
            rows.append({"task": task, "preferred_objective": pref, "metric": metric,
                         "reference": reference, "peer": peer.algorithm,
                         "ours_advantage": ours, "paper_advantage": paper,
                         "ours_outcome": ours_out, "paper_outcome": paper_out,
                         "agrees_with_paper": agrees, "p_value": p,
                         "seeds_reference": len(a), "seeds_peer": len(b)})
    return pd.DataFrame(rows, columns=["task", "preferred_objective", "metric", "reference",
                                       "peer", "ours_advantage", "paper_advantage",
                                       "ours_outcome", "paper_outcome", "agrees_with_paper",
                                       "p_value", "seeds_reference", "seeds_peer"])


def _fmt(mean: float, std: float) -> str:
    if not np.isfinite(mean):
        return "—"
    return f"{mean:.3f}" + (f" ({std:.3g})" if np.isfinite(std) else "")


def _grid(exp: Experiment, table: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    labels = [c.label for c in exp.columns if c.label in set(table.algorithm)]
    head = ["task", "pref."] + [f"{lab} {METRIC_NAMES[m]}" for lab in labels
                                for m in exp.metrics]
    body = []
    for (task, pref), block in table.groupby(["task", "preferred_objective"], sort=False):
        cells = [task, pref]
        for lab in labels:
            for metric in exp.metrics:
                hit = block[(block.algorithm == lab) & (block.metric == metric)]
                if hit.empty:
                    cells.append("")
                    continue
                r = hit.iloc[0]
                cells.append(f"{_fmt(r['mean'], r['std'])} / {_fmt(r.paper_mean, r.paper_std)}")
        body.append(cells)
    return head, body


def _counts(outcomes: pd.Series) -> str:
    known = outcomes.dropna()
    c = {o: int((known == o).sum()) for o in OUTCOMES}
    return f"wins {c['win']}, loses {c['loss']}, level {c['level']} of {len(known)}"


def sign_summary(signs: pd.DataFrame) -> list[str]:
    """One line per (peer, metric): the reference column's wins, losses and level rows, ours and
    the paper's, how many outcomes agree, and the rows with p < 0.05."""
    lines = []
    for (peer, metric), g in signs.groupby(["peer", "metric"], sort=False):
        reference = g.reference.iloc[0]
        known = g.agrees_with_paper.dropna()
        sig = g[(g.p_value < 0.05) & (g.ours_outcome != "level")]
        lines.append(f"- vs {peer}, {METRIC_NAMES[metric]}: {reference} "
                     f"{_counts(g.ours_outcome)} rows (the paper: {_counts(g.paper_outcome)}); "
                     f"the outcome agrees with the paper's in {int(known.sum())} of {len(known)} "
                     f"rows; p < 0.05 in {len(sig)} of the win/loss rows")
    return lines


def _p_note(signs: pd.DataFrame) -> str:
    text = ("Rank-sum p is two-sided (Mann–Whitney U, scipy). With n seeds a side its smallest "
            "value is 2 / C(2n, n): with 3 seeds a two-sided rank-sum test cannot reach "
            "p < 0.05 (min p = 0.1); with 5 seeds it can (min p ≈ 0.008). These are the exact "
            "test's floors; where values tie, scipy uses the normal approximation, whose p can "
            "fall below them (three 0s against three 2e-16s give 0.047), so p < 0.05 is "
            "counted on win/loss rows only.")
    if len(signs):
        pairs = signs[["seeds_reference", "seeds_peer"]].drop_duplicates()
        pairs = pairs[(pairs.seeds_reference >= 2) & (pairs.seeds_peer >= 2)]
        if len(pairs):
            mins = sorted({f"{n1} vs {n2} seeds: {min_rank_sum_p(int(n1), int(n2)):.3g}"
                           for n1, n2 in pairs.itertuples(index=False)})
            text += " Here, min p for " + "; ".join(mins) + "."
    return text


def golden_note(tasks: Sequence[str]) -> list[str]:
    """The header line saying how ε is measured on the MMSD rows (none without them)."""
    lines = []
    for task in dict.fromkeys(tasks):
        if not _uses_golden_point(task):
            continue
        points = ", ".join(
            f"g*(f{i + 1}) = (" + ", ".join(f"{v:.3f}" for v in golden_point(i, task).objectives)
            + ")" for i in range(envs.task_spec(task).n_obj))
        lines.append(
            f"{task}: ε against the golden point g*(f_i) of `envs/mmsd_golden.py`, the attainable "
            "return vector that maximises f_i and then the other objectives in index order, "
            "computed exactly on the deterministic model (default options): "
            f"{points}; ε = Euclidean distance ‖F − g*‖₂ in the returns' own units (each in "
            "[0, 1]), not the hyperplanes f_i = 1 of mmsd.md §7, which every method reaches for "
            "f1 and f3.")
    return lines


def to_markdown(exp: Experiment, table: pd.DataFrame, signs: pd.DataFrame, header: list[str]
                ) -> str:
    """The table as the paper lays it out: ours / paper's per cell, then the outcome summary."""
    head, body = _grid(exp, table)
    golden = golden_note(list(table.task)) if len(table) else []
    lines = [f"# {exp.name}: {exp.title}", "", *header, ""]
    if golden:
        lines += [*golden, ""]
    lines += ["Each cell: ours mean (std) / paper's mean (std); ε in thousands for MuJoCo; lower "
              "is better.", "", "| " + " | ".join(head) + " |",
              "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(row) + " |" for row in body]
    lines += ["", "Outcome of the reference column against each peer, ours and the paper's: win "
              "(lower mean ε), loss, or level (means equal at the printed 3 decimals, e.g. both "
              "at the golden value, ε = 0; the paper's ≈); per-row outcomes and rank-sum p in "
              f"`{exp.name}_signs.csv`.", "", _p_note(signs), ""]
    lines += sign_summary(signs)
    return "\n".join(lines) + "\n"


def _tex_escape(text: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("_", r"\_"), ("%", r"\%"), ("&", r"\&"),
                 ("#", r"\#"), ("ε*", r"$\epsilon^*$"), ("ε̄", r"$\bar\epsilon$"),
                 ("κ", r"$\kappa$"), ("—", "--")):
        text = text.replace(a, b)
    return text


def to_latex(exp: Experiment, table: pd.DataFrame, header: list[str]) -> str:
    """A LaTeX ``tabular`` of the same layout (ours / paper's per cell)."""
    head, body = _grid(exp, table)
    golden = golden_note(list(table.task)) if len(table) else []
    lines = [f"% {exp.name}: {exp.title}"] + [f"% {h}" for h in [*header, *golden]]
    lines += [r"\begin{tabular}{ll" + "c" * (len(head) - 2) + "}", r"\hline",
              " & ".join(_tex_escape(h) for h in head) + r" \\", r"\hline"]
    lines += [" & ".join(_tex_escape(c) for c in row) + r" \\" for row in body]
    lines += [r"\hline", r"\end{tabular}"]
    return "\n".join(lines) + "\n"
