"""Scores stored runs and writes a table beside the paper's numbers: tidy CSV, Markdown, LaTeX.

- Per run and preference: ε* and ε̄ of the output set (:mod:`pbmorl.metrics`, thousands for
  MuJoCo as the paper prints them). A-posteriori runs (preference ``"none"``) are scored for
  every preference of their task.
- Per (task, preferred objective, column, metric): mean, sample std (ddof 1) and seed count,
  beside the paper's mean and std (:func:`reproduce.paper.paper_values`).
- Sign checks: for every peer column and row, whether PBMORL's advantage (peer − reference;
  lower ε is better, so positive favours the reference column) has the paper's sign, with the
  two-sided Wilcoxon rank-sum (Mann–Whitney U) p-value over seeds (NaN below 2 seeds each).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy.stats import mannwhitneyu

import envs
from pbmorl.interface import RunResult
from pbmorl.metrics import eps_bar, eps_star
from reproduce.budgets import BudgetLevel
from reproduce.experiments import Experiment
from reproduce.runner import RunSpec

__all__ = ["score", "summarise", "sign_checks", "to_markdown", "to_latex", "METRIC_NAMES"]

METRIC_NAMES = {"eps_star": "ε*", "eps_bar": "ε̄"}
_METRICS = {"eps_star": eps_star, "eps_bar": eps_bar}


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
                for metric in exp.metrics:
                    value = (_METRICS[metric](F, i, spec_t.golden[i], spec_t.eps_scale)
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


def sign_checks(exp: Experiment, per_seed: pd.DataFrame, table: pd.DataFrame) -> pd.DataFrame:
    """Per row and peer: ours (peer − reference mean), paper's, whether the signs agree, p."""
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
            agrees = (bool(np.sign(ours) == np.sign(paper))
                      if np.isfinite(ours) and np.isfinite(paper) else None)
            rows.append({"task": task, "preferred_objective": pref, "metric": metric,
                         "reference": reference, "peer": peer.algorithm,
                         "ours_advantage": ours, "paper_advantage": paper,
                         "same_sign_as_paper": agrees, "p_value": p})
    return pd.DataFrame(rows, columns=["task", "preferred_objective", "metric", "reference",
                                       "peer", "ours_advantage", "paper_advantage",
                                       "same_sign_as_paper", "p_value"])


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


def _sign_summary(signs: pd.DataFrame) -> list[str]:
    lines = []
    for (peer, metric), g in signs.groupby(["peer", "metric"], sort=False):
        known = g.same_sign_as_paper.dropna()
        sig = g[(g.p_value < 0.05)]
        lines.append(f"- vs {peer}, {METRIC_NAMES[metric]}: our sign agrees with the paper's in "
                     f"{int(known.sum())} of {len(known)} rows; the reference is better in "
                     f"{int((g.ours_advantage > 0).sum())} of {len(g)} (p < 0.05 in "
                     f"{len(sig)})")
    return lines


def to_markdown(exp: Experiment, table: pd.DataFrame, signs: pd.DataFrame, header: list[str]
                ) -> str:
    """The table as the paper lays it out: ours / paper's per cell, then the sign summary."""
    head, body = _grid(exp, table)
    lines = [f"# {exp.name}: {exp.title}", "", *header, "",
             "Each cell: ours mean (std) / paper's mean (std); ε in thousands for MuJoCo; lower "
             "is better.", "", "| " + " | ".join(head) + " |",
             "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(row) + " |" for row in body]
    lines += ["", "Sign of the reference column's advantage over each peer, ours vs the paper's "
              f"(rank-sum p over seeds; rows in `{exp.name}_signs.csv`):", ""]
    lines += _sign_summary(signs)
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
    lines = [f"% {exp.name}: {exp.title}"] + [f"% {h}" for h in header]
    lines += [r"\begin{tabular}{ll" + "c" * (len(head) - 2) + "}", r"\hline",
              " & ".join(_tex_escape(h) for h in head) + r" \\", r"\hline"]
    lines += [" & ".join(_tex_escape(c) for c in row) + r" \\" for row in body]
    lines += [r"\hline", r"\end{tabular}"]
    return "\n".join(lines) + "\n"
