"""The physics limit the speed benchmarks compare with: MuJoCo's threaded C rollout over a task's
model (:func:`physics_limit`), and the best-of-N timer both sides use (:func:`best_rate`).

Read by ``python -m reproduce.benchmark envs`` (:mod:`reproduce.bench.benchmark`) and by the MOPPO
benchmark's limit line (:mod:`reproduce.bench.bench_moppo`); it lives apart so that the two do
not import each other."""

from __future__ import annotations

import time
from collections.abc import Callable

import mujoco
import numpy as np
from mujoco import rollout

import envs
from envs.go2 import ACTION_SCALE, INIT_Z
from envs.go2_model import DEFAULT_Q, actuator_order, build_go2
from envs.mujoco_models import build_model

__all__ = ["best_rate", "physics_limit"]


def best_rate(fn: Callable[[], None], steps: int, repeats: int) -> float:
    """Best of ``repeats`` timings of ``fn`` (which performs ``steps`` env steps), steps/s."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return steps / best


def physics_limit(
    task: str, num_envs: int, steps: int, threads: int, repeats: int, episode: int
) -> float:
    """MuJoCo's threaded C rollout over the same model: env steps (frame_skip substeps) / s.

    Rollouts of ``episode`` env steps from the reset state, repeated to cover ``steps``.
    """
    spec = envs.task_spec(task)
    assert spec.frame_skip is not None
    go2 = spec.kind == "go2"
    model = build_go2() if go2 else build_model(task)
    data = mujoco.MjData(model)
    if go2:  # the legged_gym reset pose (module docstring)
        data.qpos[:7] = [0.0, 0.0, INIT_Z, 1.0, 0.0, 0.0, 0.0]
        data.qpos[7:] = DEFAULT_Q
    mujoco.mj_forward(model, data)
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, full))
    mujoco.mj_getState(model, data, state, full)
    initial = np.tile(state, (num_envs, 1))
    rng = np.random.default_rng(0)
    episode = max(1, min(episode, steps))
    calls = -(-steps // episode)
    fs = spec.frame_skip
    if go2:  # one target per env step, held for its substeps
        u = rng.uniform(-1.0, 1.0, size=(calls, num_envs, episode, 1, model.nu))
        targets = DEFAULT_Q + ACTION_SCALE * u
        control = np.empty_like(targets)
        control[..., actuator_order(model)] = targets
        control = np.repeat(control, fs, axis=3).reshape(calls, num_envs, episode * fs, model.nu)
    else:
        low, high = model.actuator_ctrlrange.T
        control = rng.uniform(low, high, size=(calls, num_envs, episode * fs, model.nu))
    datas = [mujoco.MjData(model) for _ in range(threads)]
    with rollout.Rollout(nthread=threads if threads > 1 else 0) as pool:
        pool.rollout(model, datas, initial, control[0, :, :10])  # warm-up, threads started

        def run() -> None:
            for k in range(calls):
                pool.rollout(model, datas, initial, control[k])

        rate = best_rate(run, calls * episode * num_envs, repeats)
    return rate
