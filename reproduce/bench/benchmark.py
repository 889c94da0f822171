"""Speed reports of the suite: ``python -m reproduce.benchmark envs|moppo|gp|plan``.

``moppo``: end-to-end training speed of the MOPPO population; see
:mod:`reproduce.bench.bench_moppo`. ``gp``: the preference GP against BoTorch's PairwiseGP; see
:mod:`reproduce.bench.bench_gp`. ``plan``: ``--plan``'s estimate beside the measured wall time of
the same grid; see :mod:`reproduce.bench.bench_plan`.

``envs``: for each task, the batched simulator's env steps per second (full ``step()``: action
checks, physics, observations, objectives, auto-reset) beside the physics limit measured in the
same run, MuJoCo's C rollout loop (``mujoco.rollout``) on the same model with the same thread
count and random controls, and their ratio. So that both sides simulate the same kind of states
(a fallen Hopper or Humanoid costs the solver more or less than an upright one), the limit's
rollouts start from the reset state and last the mean episode length the batched run saw.
Gymnasium's single-env ``step()`` on the same task is reported for scale. One JSON line per task
on stdout; ``--output`` also writes them to a file.

The Go2's actions are joint-target offsets (q* = q_default + 0.25a, PD servos in MuJoCo), so both
sides draw a ~ U(−1, 1) per joint, held for the 4 substeps of an env step, from the legged_gym
reset pose; every other task draws its controls uniformly over the control range.
"""

from __future__ import annotations

import argparse
import json
import platform
import shlex
import sys
from collections.abc import Sequence

import gymnasium
import mujoco
import numpy as np

import envs
from reproduce.bench.physics import best_rate, physics_limit
from reproduce.grid.budgets import BUDGETS

__all__ = ["bench_envs", "main"]


def _batched_rate(
    task: str, num_envs: int, steps: int, threads: int, repeats: int
) -> tuple[float, int]:
    """(env steps/s, mean episode length in steps, or ``steps`` if no episode ended)."""
    spec = envs.task_spec(task)
    options = {"nthread": threads} if spec.mujoco_physics else {}
    env = envs.make_batched(task, num_envs, seed=0, **options)
    env.reset()
    rng = np.random.default_rng(0)
    # the same control distribution as the physics limit: uniform over the bounds
    # (unbounded actions, MMSD-ref's, drawn from [-1, 1]; the Go2's from [-1, 1], module doc)
    low = np.where(np.isfinite(env.action_low), env.action_low, -1.0)
    high = np.where(np.isfinite(env.action_high), env.action_high, 1.0)
    if spec.kind == "go2":  # joint-target offsets (module docstring)
        low, high = -np.ones(env.act_dim), np.ones(env.act_dim)
    actions = rng.uniform(low, high, size=(steps, num_envs, env.act_dim))
    for t in range(min(10, steps)):  # warm-up
        env.step(actions[t])

    lengths: list[np.ndarray] = []

    def run() -> None:
        for t in range(steps):
            lengths.append(env.step(actions[t]).episodes.lengths)

    rate = best_rate(run, steps * num_envs, repeats)
    ended = np.concatenate(lengths)
    return rate, int(round(ended.mean())) if ended.size else steps


def _gymnasium_rate(task: str, steps: int, repeats: int) -> float:
    env = gymnasium.make(task)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(steps, env.action_space.shape[0]))

    def run() -> None:
        for t in range(steps):
            _, _, terminated, truncated, _ = env.step(actions[t])
            if terminated or truncated:
                env.reset()

    return best_rate(run, steps, repeats)


def bench_envs(
    tasks: Sequence[str], num_envs: int, steps: int, threads: int, repeats: int
) -> list[dict]:
    """Measure every task; returns one record per task (see the module docstring)."""
    records = []
    for task in tasks:
        spec = envs.task_spec(task)
        batched, episode = _batched_rate(task, num_envs, steps, threads, repeats)
        single = _gymnasium_rate(task, steps, repeats)
        rec: dict = {
            "task": task,
            "num_envs": num_envs,
            "threads": threads,
            "env_steps_per_s": round(batched, 1),
            "physics_limit_steps_per_s": None,
            "ratio": None,
            "gymnasium_single_steps_per_s": round(single, 1),
            "gymnasium_single_ratio": None,
            "mean_episode_steps": episode,
        }
        if spec.mujoco_physics:
            limit = physics_limit(task, num_envs, steps, threads, repeats, episode)
            rec.update(
                physics_limit_steps_per_s=round(limit, 1),
                ratio=round(batched / limit, 3),
                gymnasium_single_ratio=round(single / limit, 3),
            )
        records.append(rec)
    return records


def build_parser() -> argparse.ArgumentParser:
    """The benchmark CLI: one subcommand per speed report."""
    parser = argparse.ArgumentParser(
        prog="python -m reproduce.benchmark",
        description="Speed reports: 'envs' measures the batched simulator against MuJoCo's "
        "C rollout limit on every task.",
    )
    sub = parser.add_subparsers(dest="what", required=True)
    p_env = sub.add_parser("envs", help="batched simulator vs physics limit, per task")
    p_env.add_argument("--tasks", nargs="+", default=list(envs.TASKS), metavar="TASK")
    p_env.add_argument("--num-envs", type=int, default=64, help="copies per batch (B)")
    p_env.add_argument("--steps", type=int, default=200, help="env steps per copy per timing")
    p_env.add_argument("--threads", type=int, default=2, help="physics threads (both sides)")
    p_env.add_argument("--repeats", type=int, default=3, help="timings per measure; best kept")
    p_env.add_argument("--output", default=None, help="also write the JSON lines to this file")
    p_mo = sub.add_parser("moppo", help="end-to-end MOPPO training speed: 6 tasks, 1 task, "
                          "1 task x 5 seeds batched, SB3's PPO; ratios and profiles")
    p_mo.add_argument("--tasks", nargs="+", default=["MO-HalfCheetah-v2", "MO-Humanoid-v2"],
                      metavar="TASK")
    p_mo.add_argument("--iterations", type=int, default=3, help="timed training iterations")
    p_mo.add_argument("--threads", type=int, default=2, help="physics threads")
    p_mo.add_argument("--torch-threads", type=int, default=1,
                      help="torch threads of the update (1: faster than 2 here, see the guide)")
    p_mo.add_argument("--update-threads", type=int, default=1,
                      help="2: each PPO minibatch as two groups of slots in two threads")
    p_mo.add_argument("--repeats", type=int, default=3,
                      help="interleaved (run, limit) pairs per row; medians kept")
    p_mo.add_argument("--num-steps", type=int, default=None,
                      help="rollout length per copy (default: the task's PGMORL setting)")
    p_mo.add_argument("--no-sb3", action="store_true", help="skip the SB3 comparison")
    p_mo.add_argument("--output", default=None, help="also write the JSON lines to this file")
    p_wh = sub.add_parser("whole", help="one MOPPO population run on the whole machine "
                          "(--whole-machine) against the same run on one core")
    p_wh.add_argument("--tasks", nargs="+", default=["MO-Hopper-v2"], metavar="TASK")
    p_wh.add_argument("--iterations", type=int, default=3, help="timed training iterations")
    p_wh.add_argument("--repeats", type=int, default=3,
                      help="interleaved (one core, whole machine) pairs; medians kept")
    p_wh.add_argument("--slots", type=int, default=6, help="K, the run's slots (default 6)")
    p_wh.add_argument("--num-steps", type=int, default=None,
                      help="rollout length per copy (default: the task's PGMORL setting)")
    p_wh.add_argument("--budget", default=None, choices=list(BUDGETS),
                      help="MOPPO settings of this budget level for the task (default: PGMORL's)")
    p_wh.add_argument("--eval-every", type=int, default=1,
                      help="evaluate after every Nth iteration only (and the last; default 1)")
    p_wh.add_argument("--output", default=None, help="also write the JSON lines to this file")
    p_gp = sub.add_parser("gp", help="preference GP fit + predict, ours vs BoTorch")
    p_gp.add_argument("--repeats", type=int, default=20)
    p_gp.add_argument("--output", default=None, help="also write the JSON line to this file")
    p_plan = sub.add_parser("plan", help="--plan's estimate vs the measured grid (temporary "
                            "records)")
    p_plan.add_argument("--module", default="table6", help="the grid module (default table6)")
    p_plan.add_argument("--budget", default="smoke", choices=list(BUDGETS),
                        help="its budget (default smoke)")
    p_plan.add_argument("--workers", type=int, default=2, help="local workers (default 2)")
    p_plan.add_argument("--output", default=None, help="also write the JSON line to this file")
    return parser


def _measure(args: argparse.Namespace, parser: argparse.ArgumentParser) -> list[dict]:
    """Run the subcommand ``args.what``; its records (one dict per JSON line)."""
    if args.what == "envs":
        return bench_envs(args.tasks, args.num_envs, args.steps, args.threads, args.repeats)
    if args.what == "whole":
        from reproduce.bench.bench_whole import bench_whole

        return bench_whole(args.tasks, args.iterations, args.repeats, args.slots,
                           args.num_steps, args.budget, args.eval_every)
    if args.what == "gp":
        from reproduce.bench.bench_gp import bench_gp

        return [bench_gp(args.repeats)]
    if args.what == "plan":
        from reproduce.bench.bench_plan import bench_plan

        try:
            return [bench_plan(args.module, args.budget, args.workers)]
        except ValueError as err:
            parser.error(str(err))
    from reproduce.bench.bench_moppo import bench_moppo

    if not all(envs.task_spec(t).mujoco_physics for t in args.tasks):
        parser.error("moppo: MuJoCo-physics tasks only (the ratio needs a physics limit)")
    return bench_moppo(args.tasks, args.iterations, args.threads, sb3=not args.no_sb3,
                       repeats=args.repeats, torch_threads=args.torch_threads,
                       num_steps=args.num_steps, update_threads=args.update_threads)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)

    for task in getattr(args, "tasks", []):
        envs.task_spec(task)  # unknown ids fail before any timing
    numeric = {"envs": ("num_envs", "steps", "threads", "repeats"),
               "moppo": ("iterations", "threads", "torch_threads", "update_threads", "repeats",
                         "num_steps"),
               "whole": ("iterations", "repeats", "slots", "num_steps", "eval_every"),
               "gp": ("repeats",), "plan": ("workers",)}[args.what]
    for name in numeric:
        if getattr(args, name) is not None and getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1")
    command = "python -m reproduce.benchmark " + " ".join(
        shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv)
    )
    context = {"mujoco": mujoco.__version__, "python": platform.python_version(),
               "machine": platform.machine(), "command": command}
    records = _measure(args, parser)
    lines = []
    for rec in records:
        line = json.dumps({**rec, **context})
        print(line, flush=True)
        lines.append(line)
    if args.output:
        with open(args.output, "w") as fh:
            fh.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
