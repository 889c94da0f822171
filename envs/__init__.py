"""Benchmark environments of the suite: the seven PGMORL MuJoCo tasks, MMSD and the Unitree Go2.

``import envs`` registers the gymnasium ids (``gymnasium.make("MO-Hopper-v2")``) and offers
:func:`make_batched` for the batched training simulator. Conventions (MO-Gymnasium's): ``step``
returns the objective vector as a float64 array, envs carry a ``reward_space``.
"""

from __future__ import annotations

from typing import Any

import gymnasium

from envs.batched import BatchedEnv, BatchedMujocoEnv, BatchStep, EpisodeStats
from envs.go2 import Go2Env
from envs.go2_batched import BatchedGo2Env
from envs.mmsd import BatchedMMSDEnv, MMSDConfig, MMSDEnv
from envs.mujoco_env import MOMujocoEnv
from envs.registry import (
    GO2_TASK_IDS,
    MMSD_TASK_IDS,
    MUJOCO_TASK_IDS,
    TASKS,
    TaskSpec,
    UnknownTaskError,
    task_spec,
)

__all__ = [
    "BatchStep", "BatchedEnv", "BatchedGo2Env", "BatchedMMSDEnv", "BatchedMujocoEnv",
    "EpisodeStats", "GO2_TASK_IDS", "Go2Env",
    "MMSDConfig", "MMSDEnv", "MMSD_TASK_IDS", "MOMujocoEnv", "MUJOCO_TASK_IDS", "TASKS",
    "TaskSpec", "UnknownTaskError", "make_batched", "make_single", "task_spec",
]


def make_batched(task_id: str, num_envs: int, seed: int = 0, **options: Any) -> BatchedEnv:
    """B copies of ``task_id`` stepped per call, with auto-reset.

    Args:
        task_id: any id of ``envs.TASKS``.
        num_envs: B ≥ 1.
        seed: copy i is seeded with ``seed + i``.
        **options: MuJoCo: ``nthread``; MMSD: ``preset`` and :class:`MMSDConfig` fields; Go2:
            ``nthread``, ``menagerie_root``, ``reward``, ``reward_weights``
            (:class:`BatchedGo2Env`).
    """
    spec = task_spec(task_id)
    if spec.kind == "mujoco":
        return BatchedMujocoEnv(task_id, num_envs, seed=seed, **options)
    if spec.kind == "go2":
        return BatchedGo2Env(task_id, num_envs, seed=seed, **options)
    return BatchedMMSDEnv(task_id, num_envs, seed=seed, **options)


def make_single(task_id: str, options: dict[str, Any] | None = None, **kwargs: Any
                ) -> gymnasium.Env:
    """One gymnasium env of ``task_id`` (e.g. to watch or render a policy) with the simulator
    ``options`` a batched run used, less those that only the batch takes (MuJoCo's
    ``nthread``; the Go2's training rewards); ``kwargs`` go to the env (``render_mode``,
    ``width``, ``height``)."""
    import warnings

    options = dict(options or {})
    spec = task_spec(task_id)
    if spec.kind == "go2":  # the Go2's own env: its model source, no time-limit wrapper
        return Go2Env(task_id, menagerie_root=options.get("menagerie_root"), **kwargs)
    with warnings.catch_warnings():  # the registered specs list no render modes
        warnings.simplefilter("ignore", UserWarning)
        return gymnasium.make(task_id, **({} if spec.kind == "mujoco" else options), **kwargs)


_ENTRY = {"mujoco": "envs.mujoco_env:MOMujocoEnv", "mmsd": "envs.mmsd:MMSDEnv",
          "go2": "envs.go2:Go2Env"}


def _register() -> None:
    for task_id, spec in TASKS.items():
        if task_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=task_id,
            entry_point=_ENTRY[spec.kind],
            # MMSD ends its episodes itself (terminated at t = T, T configurable)
            max_episode_steps=None if spec.ends_at_horizon else spec.horizon,
            kwargs={"task_id": task_id},
            # the reward is a vector (MO-Gymnasium's convention), which the checker flags
            disable_env_checker=True,
        )


_register()
