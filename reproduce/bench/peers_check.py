"""A short measured comparison of the implemented peers with PBMORL on one task
(``python -m reproduce.peers_check``): a MuJoCo task, or MMSD-v1 for MOIA.

Every algorithm runs with its default configuration at the same small budget and seeds, with a
simulated decision maker preferring one objective (a-priori methods read its weights; RA, PGMORL,
PD-MORL and MOIA ignore it); ε* and ε̄ of each output set (in thousands for MuJoCo) are tabulated
beside the paper's ε* for PBMORL and the peer (Tables 6–8, at Table 4's budget). ``--env-steps``
is B, read by ``--protocol`` (reproduce.grid.budgets): ``paper`` (default) charges every policy
trained in parallel B, ``equal-compute`` gives every method B in all. Each run is stored under
``<out>/runs/`` and skipped when present.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

import numpy as np
import pandas as pd

import envs
from pbmorl.core.decision import SimulatedDM, prefers_objective
from pbmorl.core.interface import RunResult
from pbmorl.core.metrics import eps_bar, eps_star
from reproduce.grid import registry
from reproduce.grid.budgets import PROTOCOLS, protocol_budget

__all__ = ["main"]

# the registry's algorithms of Tables 6–8 (scalarised PPO is the Go2's)
ALGORITHMS = {name: cls for name, cls in registry.ALGORITHMS.items()
              if cls.applies_to("mujoco") or cls.applies_to("mmsd")}
PAPER = os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "paper", "tables")


def _paper_eps_star(task: str, pref: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for n in (6, 7, 8):
        path = os.path.join(PAPER, f"table{n:02d}.csv")
        if not os.path.exists(path):
            continue
        t = pd.read_csv(path)
        env = "MMSD" if task == "MMSD-v1" else task.replace("MO-", "")
        t = t[(t.env == env) & (t.preferred_objective == pref)
              & (t.metric == "eps_star")]
        for _, row in t.iterrows():
            out.setdefault(row.algorithm.replace("PDMORL", "PD-MORL"), float(row["mean"]))
    return out


def _run_rows(args: argparse.Namespace, spec: envs.TaskSpec, pref: int) -> list[dict]:
    """Run (or load from ``<out>/runs/``) every algorithm and seed; one row of ε*, ε̄, EP size
    and wall seconds per run."""
    os.makedirs(os.path.join(args.out, "runs"), exist_ok=True)
    rows = []
    for name in args.algorithms:
        cls = ALGORITHMS[name]
        for seed in args.seeds:
            path = os.path.join(args.out, "runs", f"{name}_{args.task}_f{args.prefers}_seed{seed}"
                                f"_{args.env_steps}_{args.protocol}.json")
            if os.path.exists(path):
                result = RunResult.load(path)
            else:
                config = {"n_queries": args.queries} if name in ("PBMORL", "MORAL") else None
                budget = protocol_budget(args.env_steps, args.protocol)
                dm = SimulatedDM(prefers_objective(pref))
                result = cls().run(args.task, budget, seed, decision_maker=dm, config=config,
                                   progress=False)
                result.save(path)
            F = result.ep_objectives
            rows.append({"algorithm": name, "seed": seed,
                         "eps_star": eps_star(F, pref, spec.golden[pref], spec.eps_scale),
                         "eps_bar": eps_bar(F, pref, spec.golden[pref], spec.eps_scale),
                         "ep_size": len(F), "wall_time_s": result.wall_time_s})
            print(name, seed, f"eps* {rows[-1]['eps_star']:.3f}", flush=True)
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.peers_check", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="MO-Swimmer-v2",
                        choices=[*envs.MUJOCO_TASK_IDS, "MMSD-v1"])
    parser.add_argument("--prefers", type=int, default=1, help="preferred objective, 1-based")
    parser.add_argument("--env-steps", type=int, default=200_000, help="B (see --protocol)")
    parser.add_argument("--protocol", default="paper", choices=list(PROTOCOLS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--queries", type=int, default=40)
    parser.add_argument("--out", default=os.path.join("results", "peers_check"))
    parser.add_argument("--algorithms", nargs="+", default=None, choices=list(ALGORITHMS),
                        help="a subset to run (default: all that apply to the task)")
    args = parser.parse_args(argv)
    spec = envs.task_spec(args.task)
    if args.algorithms is None:
        args.algorithms = [a for a in ALGORITHMS if registry.applies(a, args.task)]
    wrong = [a for a in args.algorithms if not registry.applies(a, args.task)]
    if wrong:
        parser.error(f"{', '.join(wrong)} do(es) not apply to {args.task}")
    pref = args.prefers - 1
    if not 0 <= pref < spec.n_obj:
        parser.error(f"--prefers must be in 1..{spec.n_obj}")
    assert spec.golden is not None
    df = pd.DataFrame(_run_rows(args, spec, pref))
    paper = _paper_eps_star(args.task, f"f{args.prefers}")
    command = ("python -m reproduce.peers_check " + " ".join(
        sys.argv[1:] if argv is None else list(argv))).strip()
    lines = [f"# Peers on {args.task}, DM prefers f{args.prefers}, B = {args.env_steps:,} env "
             f"steps, protocol {args.protocol}, seeds {args.seeds}", "",
             f"Command: `{command}`. ε in thousands for MuJoCo (MMSD: as is); lower is better.",
             "", "| algorithm | ε* mean (std) | ε̄ mean (std) | EP size | s per run | "
             "paper ε* (Table 4 budget) |", "|---|---|---|---|---|---|"]
    for name in args.algorithms:
        g = df[df.algorithm == name]
        ref = paper.get(name)
        lines.append(f"| {name} | {g.eps_star.mean():.3f} ({g.eps_star.std(ddof=1):.3f}) | "
                     f"{g.eps_bar.mean():.3f} ({g.eps_bar.std(ddof=1):.3f}) | "
                     f"{g.ep_size.mean():.1f} | {g.wall_time_s.mean():.0f} | "
                     f"{'—' if ref is None or np.isnan(ref) else f'{ref:.3f}'} |")
    md = "\n".join(lines) + "\n"
    with open(os.path.join(args.out, "table.md"), "w") as fh:
        fh.write(md)
    with open(os.path.join(args.out, "table.csv"), "w") as fh:
        fh.write(f"# command: {command}\n")
        df.to_csv(fh, index=False)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
