"""Smoke run of every benchmark environment: ``python -m reproduce.envs_smoke``.

Rolls B copies of each task through the batched simulator under a seeded uniform-random policy
for one horizon (500 steps; Humanoid 1000; MMSD 12) and reports, per task, the episodes that
ended, their mean undiscounted return per objective, mean length, and the env steps per second.
Writes ``results/smoke/envs.csv`` with the command that made it. A check that every task builds,
steps, resets and stays finite on this machine, and the main job until the replication tables
exist.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from typing import IO

import numpy as np
import pandas as pd
from tqdm import tqdm

import envs
from pbmorl.core.atomic import atomic_write

__all__ = ["smoke", "main"]


def smoke(task: str, num_envs: int, seed: int) -> dict:
    """One horizon of a uniform-random policy on ``num_envs`` copies of ``task``."""
    env = envs.make_batched(task, num_envs, seed=seed)
    env.reset()
    rng = np.random.default_rng(seed)
    low = np.where(np.isfinite(env.action_low), env.action_low, -1.0)
    high = np.where(np.isfinite(env.action_high), env.action_high, 1.0)
    steps = env.time_limit or env.horizon  # type: ignore[attr-defined]
    returns, lengths = [], []
    t0 = time.perf_counter()
    for _ in range(steps):
        st = env.step(rng.uniform(low, high, size=(num_envs, env.act_dim)))
        if not (np.isfinite(st.obs).all() and np.isfinite(st.objectives).all()):
            raise RuntimeError(f"{task}: non-finite output")
        returns.append(st.episodes.returns)
        lengths.append(st.episodes.lengths)
    elapsed = time.perf_counter() - t0
    ret = np.concatenate(returns)
    row = {"task": task, "num_envs": num_envs, "steps": steps, "episodes": len(ret),
           "mean_length": float(np.concatenate(lengths).mean()),
           "env_steps_per_s": round(steps * num_envs / elapsed, 1)}
    row["objectives"] = "/".join(env.spec.objective_names)
    for j in range(3):
        row[f"f{j + 1}"] = float(ret[:, j].mean()) if j < env.n_obj else np.nan
    return row


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.envs_smoke", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", default=list(envs.TASKS), metavar="TASK")
    parser.add_argument("--num-envs", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", default=os.path.join("results", "smoke", "envs.csv"))
    args = parser.parse_args(argv)
    for task in args.tasks:
        envs.task_spec(task)
    rows = [smoke(task, args.num_envs, args.seed) for task in tqdm(args.tasks, desc="tasks")]
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(table.to_string(index=False, na_rep="", float_format=lambda x: f"{x:.3f}"))
    command = "python -m reproduce.envs_smoke " + " ".join(
        sys.argv[1:] if argv is None else list(argv))

    def write(fh: IO[str]) -> None:
        fh.write(f"# command: {command.strip()}\n")
        table.to_csv(fh, index=False)

    atomic_write(args.output, write)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
