"""The paper's central claim measured: PBMORL against RA (``python -m reproduce.pbmorl_vs_ra``).

On MO-Swimmer-v2 and MO-HalfCheetah-v2, for a simulated decision maker preferring each
objective in turn, 3 seeds, 10^6 training env steps in total per run (the paper uses 8×10^6 per
policy): both methods train the same K = 6 policies, so the total and the per-policy reading
(reproduce.grid.budgets, protocols) give them the same steps per policy here. PBMORL's ε* and ε̄
(eq. 15, in thousands as the paper reports) against RA's at the same budget and seeds. RA uses
no decision maker, so one RA run per (task, seed) is scored for both preferences. Each run is
stored as a RunResult JSON under ``results/pbmorl_vs_ra/runs/`` when it finishes (rerunning skips
finished runs); the table (CSV and Markdown, with the paper's Tables 6 and 7 values beside ours
and a two-sided rank-sum p-value) and the fronts figure are rebuilt from the stored runs.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy.stats import mannwhitneyu

import envs
from baselines.ra import RA
from pbmorl.algorithm import PBMORL
from pbmorl.core.decision import SimulatedDM, prefers_objective
from pbmorl.core.interface import Budget, RunResult
from pbmorl.core.metrics import eps_bar, eps_star

__all__ = ["main"]

TASKS = ("MO-Swimmer-v2", "MO-HalfCheetah-v2")
OUT = os.path.join("results", "pbmorl_vs_ra")
PAPER = os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "paper", "tables")


def _path(out: str, algo: str, task: str, pref: int | None, seed: int, steps: int) -> str:
    tag = "" if pref is None else f"_f{pref + 1}"  # (the query count is part of the config)
    return os.path.join(out, "runs", f"{algo}_{task}{tag}_seed{seed}_{steps}.json")


def _run(algo: str, task: str, pref: int | None, seed: int, steps: int, out: str,
         progress: bool, queries: int = 40) -> RunResult:
    path = _path(out, algo, task, pref, seed, steps)
    if os.path.exists(path):
        try:
            return RunResult.load(path)
        except (ValueError, KeyError):
            print(f"{path}: unreadable record, running again", flush=True)
    if algo == "RA":
        result = RA().run(task, Budget(steps), seed, progress=progress)
    else:
        assert pref is not None
        dm = SimulatedDM(prefers_objective(pref))
        result = PBMORL().run(task, Budget(steps), seed, decision_maker=dm,
                              config={"n_queries": queries}, progress=progress)
    result.save(path)
    return result


def _paper_values() -> pd.DataFrame:
    frames = []
    for n in (6, 7):
        path = os.path.join(PAPER, f"table{n:02d}.csv")
        if os.path.exists(path):
            frames.append(pd.read_csv(path))
    if not frames:
        return pd.DataFrame(columns=["env", "preferred_objective", "algorithm", "metric", "mean"])
    paper = pd.concat(frames)
    return paper[paper.algorithm.isin(["PBMORL", "RA"])].drop_duplicates(
        ["env", "preferred_objective", "algorithm", "metric"])


def build_table(records: list[dict]) -> pd.DataFrame:
    """Tidy rows: task, preferred objective, algorithm, metric, mean, std, seeds, paper, p."""
    df = pd.DataFrame(records)
    paper = _paper_values()
    rows = []
    for (task, pref, metric), grp in df.groupby(["task", "preferred", "metric"], sort=False):
        ours = grp[grp.algorithm == "PBMORL"].sort_values("seed")["value"].to_numpy()
        ra = grp[grp.algorithm == "RA"].sort_values("seed")["value"].to_numpy()
        p = float(mannwhitneyu(ours, ra, alternative="two-sided").pvalue) if len(ours) and len(
            ra) else np.nan
        for algo, vals in (("PBMORL", ours), ("RA", ra)):
            env = task.replace("MO-", "")
            ref = paper[(paper.env == env) & (paper.preferred_objective == pref)
                        & (paper.algorithm == algo) & (paper.metric == metric)]
            rows.append({"task": task, "preferred_objective": pref, "algorithm": algo,
                         "metric": metric, "mean": vals.mean(), "std": vals.std(ddof=1)
                         if len(vals) > 1 else 0.0, "seeds": len(vals),
                         "paper_mean": float(ref["mean"].iloc[0]) if len(ref) else np.nan,
                         "paper_std": float(ref["std"].iloc[0]) if len(ref) else np.nan,
                         "ranksum_p_vs_other": p})
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame, budget: int, command: str) -> str:
    lines = [f"# PBMORL vs RA, {budget:,} training env steps per run", "",
             f"Command: `{command}`. ε in thousands (|10000 − f_i| / 1000); lower is better. "
             "Paper: Tables 6 and 7 (8×10^6 env steps, 10 runs).", "",
             "| task | prefers | metric | PBMORL (ours) | RA (ours) | p (rank-sum) "
             "| PBMORL (paper) | RA (paper) |", "|---|---|---|---|---|---|---|---|"]
    for (task, pref, metric), grp in table.groupby(["task", "preferred_objective", "metric"],
                                                   sort=False):
        pb, ra = (grp[grp.algorithm == a].iloc[0] for a in ("PBMORL", "RA"))
        lines.append(
            f"| {task} | {pref} | {metric} | {pb['mean']:.3f} ({pb['std']:.3f}) | "
            f"{ra['mean']:.3f} ({ra['std']:.3f}) | {pb['ranksum_p_vs_other']:.2f} | "
            f"{pb['paper_mean']:.3f} | {ra['paper_mean']:.3f} |")
    return "\n".join(lines) + "\n"


def plot_fronts(runs: dict, path_stem: str, seed: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(TASKS), figsize=(11, 4.2))
    for ax, task in zip(np.atleast_1d(axes), TASKS, strict=True):
        names = envs.task_spec(task).objective_names
        ra = runs.get(("RA", task, None, seed))
        if ra is not None and len(ra.ep_objectives):
            F = ra.ep_objectives
            ax.scatter(F[:, 0], F[:, 1], s=18, c="0.5", marker="s", label="RA (EP)")
        for pref, color in ((0, "tab:red"), (1, "tab:blue")):
            r = runs.get(("PBMORL", task, pref, seed))
            if r is not None and len(r.ep_objectives):
                F = r.ep_objectives
                ax.scatter(F[:, 0], F[:, 1], s=22, color=color,
                           label=f"PBMORL, DM prefers f{pref + 1}")
        ax.set_xlabel(f"f1 ({names[0]})")
        ax.set_ylabel(f"f2 ({names[1]})")
        ax.set_title(f"{task}, seed {seed}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    for ext in ("png", "pdf"):
        fig.savefig(f"{path_stem}.{ext}", dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.pbmorl_vs_ra", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-steps", type=int, default=1_000_000)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--queries", type=int, default=40, help="PBMORL's DM queries")
    parser.add_argument("--out", default=OUT)
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    os.makedirs(os.path.join(args.out, "runs"), exist_ok=True)
    runs: dict = {}
    records = []
    for task in args.tasks:
        spec = envs.task_spec(task)
        assert spec.golden is not None
        for seed in args.seeds:
            ra = _run("RA", task, None, seed, args.env_steps, args.out, not args.no_progress)
            runs[("RA", task, None, seed)] = ra
            for pref in range(spec.n_obj):
                pb = _run("PBMORL", task, pref, seed, args.env_steps, args.out,
                          not args.no_progress, args.queries)
                runs[("PBMORL", task, pref, seed)] = pb
                for algo, r in (("PBMORL", pb), ("RA", ra)):
                    F = r.ep_objectives
                    for metric, fn in (("eps_star", eps_star), ("eps_bar", eps_bar)):
                        records.append({"task": task, "preferred": f"f{pref + 1}",
                                        "algorithm": algo, "seed": seed, "metric": metric,
                                        "value": fn(F, pref, spec.golden[pref],
                                                    spec.eps_scale)})
    command = "python -m reproduce.pbmorl_vs_ra " + " ".join(
        sys.argv[1:] if argv is None else list(argv))
    command = command.strip()
    table = build_table(records)
    with open(os.path.join(args.out, "table.csv"), "w") as fh:
        fh.write(f"# command: {command}\n")
        table.to_csv(fh, index=False)
    md = markdown(table, args.env_steps, command)
    with open(os.path.join(args.out, "table.md"), "w") as fh:
        fh.write(md)
    plot_fronts(runs, os.path.join(args.out, "fronts"), args.seeds[0])
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
