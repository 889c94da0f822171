"""End-to-end training speed of the MOPPO population (``python -m reproduce.benchmark moppo``).

For each task, three layouts of one batched trainer with PGMORL's settings (every row a few
iterations, rollouts, updates and the evaluation after every iteration all inside the timed span;
env steps per second count training steps only):

- ``6 tasks``: K = 6 slots, the first six Das–Dennis weights (PGMORL's population);
- ``1 task``: K = 1 (one-policy runs: MOMPO, MORAL, MORL-Adaptation, scalarised PPO);
- ``1 task x 5 seeds batched``: K = 5 slots of the same weight, the layout in which independent
  runs of one task share one trainer (what the one-policy figure becomes when seeds are batched);

plus Stable-Baselines3's PPO on one task with the same settings (``SB3 PPO 1 task``, 4 copies,
its limit for 4 copies with the one-task runs' episode length).
Beside every row, in the same run: the 2-thread physics limit for the same number of copies
(MuJoCo's C rollout loop, random controls, episodes as long as the training run's mean), the
ratio, the peak resident memory of the process that trained, and the profile of its wall time by
phase (:mod:`pbmorl.core.moppo.profile`; SB3 has none). Measurement hygiene: every measurement
runs in a fresh process; each row repeats ``repeats`` times, a training run and then its limit,
interleaved; the row reports the medians, its ratio is the median of the paired ratios.
"""

from __future__ import annotations

import resource
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

import numpy as np

__all__ = ["bench_moppo", "LAYOUTS"]

LAYOUTS = (("6 tasks", 6), ("1 task", 1), ("1 task x 5 seeds batched", 5))
_SB3_LABEL = "SB3 PPO 1 task"


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux reports KiB


def _weights(task: str, K: int) -> np.ndarray:
    """(K, m): the first K Das–Dennis weights for 6 slots, else K copies of the first one."""
    import envs
    from pbmorl.core.weights import das_dennis

    w = das_dennis(envs.task_spec(task).n_obj, 5)
    return w[:K] if K == 6 else np.repeat(w[:1], K, axis=0)


def _train_ours(task: str, K: int, iterations: int, threads: int, torch_threads: int,
                num_steps: int | None, update_threads: int = 1,
                moppo: dict[str, Any] | None = None, eval_every: int = 1) -> dict:
    """One timed, profiled training run of K slots (in the calling process): MOPPO settings
    ``moppo`` (plain overrides, a budget level's; default PGMORL's), evaluating after every
    ``eval_every``-th iteration and the last."""
    import torch

    from pbmorl.core.moppo import MOPPO, MOPPOConfig
    from pbmorl.core.moppo.config import config_from_dict
    from pbmorl.core.moppo.profile import attach_profile

    torch.set_num_threads(torch_threads)
    cfg = config_from_dict(MOPPOConfig, {**(moppo or {}), "torch_threads": torch_threads,
                                         **({"num_steps": num_steps} if num_steps else {})})
    trainer = MOPPO(task, _weights(task, K), cfg, seed=0, total_iterations=iterations,
                    nthread=threads)
    trainer.update_threads = update_threads
    profile = attach_profile(trainer)
    t0 = time.perf_counter()
    eval_steps = 0
    for it in range(iterations):
        if (it + 1) % eval_every and it + 1 < iterations:
            trainer.train_iteration()
            continue
        eval_steps += trainer.step().eval_env_steps
    elapsed = time.perf_counter() - t0
    lengths = trainer.episode_lengths
    return {"env_steps": iterations * trainer.steps_per_iteration, "seconds": elapsed,
            "eval_env_steps": eval_steps, "copies": trainer.K * trainer.n,
            "mean_episode_steps": int(np.mean(lengths)) if lengths else trainer.spec.horizon,
            "profile": profile.shares(), "peak_rss_mb": _peak_rss_mb()}


def _train_sb3(task: str, iterations: int, threads: int, num_steps: int | None) -> dict:
    import gymnasium
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import envs  # noqa: F401
    from reproduce.bench.learning_check import _Scalarize

    torch.set_num_threads(threads)
    n_steps = num_steps or 2048
    venv = VecNormalize(DummyVecEnv([lambda: _Scalarize(gymnasium.make(task))
                                     for _ in range(4)]), gamma=0.995)
    model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=n_steps * 4 // 32, n_epochs=10,
                gamma=0.995, clip_range_vf=0.2, ent_coef=0.0, max_grad_norm=0.5, device="cpu",
                seed=0, policy_kwargs={"net_arch": {"pi": [64, 64], "vf": [64, 64]},
                                       "activation_fn": torch.nn.Tanh})
    t0 = time.perf_counter()
    model.learn(total_timesteps=iterations * n_steps * 4)
    return {"env_steps": iterations * n_steps * 4, "seconds": time.perf_counter() - t0,
            "copies": 4, "peak_rss_mb": _peak_rss_mb()}


def _limit(task: str, copies: int, steps: int, threads: int, episode: int) -> float:
    from reproduce.bench.physics import physics_limit

    return physics_limit(task, copies, steps, threads, 3, episode)


def _in_fresh_process(fn: Any, *args: Any) -> Any:
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def _row(task: str, label: str, runs: list[dict], limits: list[float], iterations: int,
         threads: int, torch_threads: int, update_threads: int | None) -> dict:
    """A row from paired (training run, limit) measurements: medians (module docstring)."""
    rates = [r["env_steps"] / r["seconds"] for r in runs]
    ratios = [rate / lim for rate, lim in zip(rates, limits, strict=True)]
    first = runs[0]
    rec: dict = {"task": task, "label": label, "copies": first["copies"],
                 "iterations": iterations, "threads": threads, "torch_threads": torch_threads,
                 "update_threads": update_threads,
                 "repeats": len(runs), "train_env_steps": first["env_steps"],
                 "eval_env_steps": first.get("eval_env_steps"),
                 "env_steps_per_s": round(statistics.median(rates), 1),
                 "physics_limit_steps_per_s": round(statistics.median(limits), 1),
                 "ratio": round(statistics.median(ratios), 3),
                 "ratios": [round(x, 3) for x in ratios],
                 "peak_rss_mb": round(max(r["peak_rss_mb"] for r in runs), 1)}
    if "profile" in first:  # the median share of each phase, over the repeats
        rec["profile"] = {k: round(statistics.median(r["profile"][k] for r in runs), 3)
                          for k in first["profile"]}
    return rec


def bench_moppo(tasks: list[str], iterations: int, threads: int, sb3: bool = True,
                repeats: int = 3, torch_threads: int = 1, num_steps: int | None = None,
                update_threads: int = 1) -> list[dict]:
    """One record per task and layout, and SB3's per task (see the module docstring).

    Args:
        threads: physics threads (and SB3's torch threads). torch_threads: the update's.
        update_threads: 2 runs each PPO minibatch as two groups of slots in two threads.
        num_steps: rollout length per copy (None: the task's PGMORL setting).
    """
    records = []
    for task in tasks:
        episode = 1  # the one-task runs' mean episode, for SB3's limit
        for label, K in LAYOUTS:
            runs, limits = [], []
            for _ in range(repeats):  # interleaved: a run, then the limit for its copies
                run = _in_fresh_process(_train_ours, task, K, iterations, threads,
                                        torch_threads, num_steps, update_threads)
                runs.append(run)
                limits.append(_in_fresh_process(_limit, task, run["copies"], 200, threads,
                                                run["mean_episode_steps"]))
            records.append(_row(task, label, runs, limits, iterations, threads, torch_threads,
                                update_threads))
            if K == 1:
                episode = int(statistics.median(r["mean_episode_steps"] for r in runs))
        if sb3:
            runs, limits = [], []
            for _ in range(repeats):  # its 4 copies' limit, interleaved likewise
                runs.append(_in_fresh_process(_train_sb3, task, iterations, threads, num_steps))
                limits.append(_in_fresh_process(_limit, task, 4, 200, threads, episode))
            records.append(_row(task, _SB3_LABEL, runs, limits, iterations, threads, threads,
                                None))
    return records
