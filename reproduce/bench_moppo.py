"""End-to-end training speed of the MOPPO population (``python -m reproduce.benchmark moppo``).

For each task: K = 6 tasks (the Das–Dennis weights of m = 2) with PGMORL's settings train for a
few iterations, rollouts, updates and the evaluation after every iteration all inside the timed
span; env steps per second count training steps only. Beside it, in the same run: the 2-thread
physics limit on the same model for the same K × num_envs copies (MuJoCo's C rollout loop, random
controls, episodes as long as the training run's mean), the ratio, and the peak resident memory
of the process that trained. Stable-Baselines3 PPO trains one task with the same settings for
scale, and our population trains one task, so that the two compare on equal terms. Every
measurement runs in a fresh process.
"""

from __future__ import annotations

import resource
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

__all__ = ["bench_moppo"]


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux reports KiB


def _train_ours(task: str, K: int, iterations: int, threads: int) -> dict:
    import torch

    from pbmorl.core.moppo import MOPPO, MOPPOConfig
    from pbmorl.core.weights import das_dennis

    torch.set_num_threads(threads)
    if K not in (1, 6):
        raise ValueError("the benchmark trains 6 tasks, or 1 for the comparison with SB3")
    weights = das_dennis(2, 5) if K == 6 else np.array([[1.0, 0.0]])
    cfg = MOPPOConfig(torch_threads=threads)
    trainer = MOPPO(task, weights, cfg, seed=0, total_iterations=iterations, nthread=threads)
    t0 = time.perf_counter()
    eval_steps = 0
    for _ in range(iterations):
        eval_steps += trainer.step().eval_env_steps
    elapsed = time.perf_counter() - t0
    lengths = trainer.episode_lengths
    return {"env_steps": iterations * trainer.steps_per_iteration, "seconds": elapsed,
            "eval_env_steps": eval_steps, "copies": trainer.K * trainer.n,
            "mean_episode_steps": int(np.mean(lengths)) if lengths else 500,
            "peak_rss_mb": _peak_rss_mb()}


def _train_sb3(task: str, iterations: int, threads: int) -> dict:
    import gymnasium
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import envs  # noqa: F401
    from reproduce.learning_check import _Scalarize

    torch.set_num_threads(threads)
    venv = VecNormalize(DummyVecEnv([lambda: _Scalarize(gymnasium.make(task))
                                     for _ in range(4)]), gamma=0.995)
    model = PPO("MlpPolicy", venv, n_steps=2048, batch_size=256, n_epochs=10, gamma=0.995,
                clip_range_vf=0.2, ent_coef=0.0, max_grad_norm=0.5, device="cpu", seed=0,
                policy_kwargs={"net_arch": {"pi": [64, 64], "vf": [64, 64]},
                               "activation_fn": torch.nn.Tanh})
    t0 = time.perf_counter()
    model.learn(total_timesteps=iterations * 8192)
    return {"env_steps": iterations * 8192, "seconds": time.perf_counter() - t0,
            "peak_rss_mb": _peak_rss_mb()}


def _limit(task: str, copies: int, steps: int, threads: int, episode: int) -> float:
    from reproduce.benchmark import _physics_limit

    return _physics_limit(task, copies, steps, threads, 3, episode)


def _in_fresh_process(fn, *args):
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def bench_moppo(tasks: list[str], iterations: int, threads: int, sb3: bool = True) -> list[dict]:
    """One record per task (see the module docstring)."""
    records = []
    for task in tasks:
        ours = _in_fresh_process(_train_ours, task, 6, iterations, threads)
        rate = ours["env_steps"] / ours["seconds"]
        limit = _in_fresh_process(_limit, task, ours["copies"], 200, threads,
                                  ours["mean_episode_steps"])
        rec = {"task": task, "tasks": 6, "copies": ours["copies"], "iterations": iterations,
               "threads": threads, "train_env_steps": ours["env_steps"],
               "eval_env_steps": ours["eval_env_steps"],
               "env_steps_per_s": round(rate, 1), "physics_limit_steps_per_s": round(limit, 1),
               "ratio": round(rate / limit, 3), "peak_rss_mb": round(ours["peak_rss_mb"], 1)}
        if sb3:
            one = _in_fresh_process(_train_ours, task, 1, iterations, threads)
            ref = _in_fresh_process(_train_sb3, task, iterations, threads)
            one_rate = one["env_steps"] / one["seconds"]
            ref_rate = ref["env_steps"] / ref["seconds"]
            rec.update({"one_task_env_steps_per_s": round(one_rate, 1),
                        "sb3_one_task_env_steps_per_s": round(ref_rate, 1),
                        "one_task_ratio_to_sb3": round(one_rate / ref_rate, 2),
                        "six_tasks_ratio_to_sb3": round(rate / ref_rate, 2),
                        "sb3_peak_rss_mb": round(ref["peak_rss_mb"], 1)})
        records.append(rec)
    return records
