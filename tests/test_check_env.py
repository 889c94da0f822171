"""Every registered task passes gymnasium's own environment checker (issue 19, item 5)."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs


def test_eleven_tasks_registered():
    assert len(envs.TASKS) == 11
    assert all(task_id in gymnasium.registry for task_id in envs.TASKS)


@pytest.mark.parametrize("task_id", list(envs.TASKS))
def test_check_env(task_id):
    env = gymnasium.make(task_id)
    try:
        # the objective vector as reward is MO-Gymnasium's convention; gymnasium only warns
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


@pytest.mark.parametrize("task_id", envs.MMSD_TASK_IDS)
def test_mmsd_terminal_storage_only_on_the_terminal_step(task_id):
    env = gymnasium.make(task_id).unwrapped
    env.reset(seed=3)
    action = np.zeros(3)
    for _ in range(env.config.horizon - 1):
        _, _, terminated, _, info = env.step(action)
        assert not terminated and "terminal_storage" not in info
        assert all(np.isfinite(v).all() for v in info.values())
    _, _, terminated, _, info = env.step(action)
    assert terminated
    assert info["terminal_storage"] == pytest.approx(env.core.s[0].sum())
    assert all(np.isfinite(v).all() for v in info.values())


def test_mmsd_infos_survive_the_next_reset():
    """An info once returned stays as it was: reset() used to write PG_RESET into it."""
    env = gymnasium.make("MMSD-v1").unwrapped
    env.reset(seed=0)
    info = env.step(np.array([0.5, -0.5, 0.5]))[4]
    kept = {k: np.copy(v) for k, v in info.items()}
    env.reset(seed=1)
    for k, v in kept.items():
        np.testing.assert_array_equal(info[k], v, err_msg=k)

    batched = envs.make_batched("MMSD-v1", 4, seed=0)
    batched.reset()
    for _ in range(batched.horizon):  # the last step auto-resets every copy
        batched.step(np.full((4, 3), 0.5))
    assert np.isfinite(batched.last_info["terminal_storage"]).all()
    assert not np.allclose(batched.last_info["generation"], envs.mmsd.PG_RESET)
