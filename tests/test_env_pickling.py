"""A batched env pickled mid-episode (a checkpoint) continues bit for bit."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import envs


def _actions(env, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    low = np.where(np.isfinite(env.action_low), env.action_low, -1.0)
    high = np.where(np.isfinite(env.action_high), env.action_high, 1.0)
    return rng.uniform(low, high, size=(n, env.num_envs, env.act_dim))


def _run(env, actions) -> list[np.ndarray]:
    out = []
    for a in actions:
        step = env.step(a)
        out += [step.obs, step.objectives, step.terminated, step.truncated,
                step.episodes.lengths, step.episodes.returns]
    return out


@pytest.mark.parametrize("task", ["MO-Hopper-v2", "MO-Humanoid-v2", "MMSD-v1", "MMSD-ref-v1",
                                  "Go2-v0"])
def test_a_pickled_env_continues_as_the_original(task):
    options = {"nthread": 2} if envs.task_spec(task).mujoco_physics else {}
    env = envs.make_batched(task, 3, seed=5, **options)
    env.reset()
    acts = _actions(env, 80, 1)
    _run(env, acts[:30])  # mid-episode for some copies, past an auto-reset for others
    copy = pickle.loads(pickle.dumps(env))
    expected, got = _run(env, acts[30:]), _run(copy, acts[30:])
    assert len(expected) == len(got)
    for a, b in zip(expected, got, strict=True):
        np.testing.assert_array_equal(a, b)
    # the restored copy is independent of the original
    assert copy.batch is not env.batch if hasattr(env, "batch") else True


def test_the_restored_batch_keeps_solver_warm_starts():
    env = envs.make_batched("MO-Hopper-v2", 2, seed=0, nthread=1)
    env.reset()
    _run(env, _actions(env, 5, 0))
    copy = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(copy.batch.bind("qacc_warmstart"),
                                  env.batch.bind("qacc_warmstart"))
    assert np.abs(env.batch.bind("qacc_warmstart")).sum() > 0  # the check is not vacuous


@pytest.mark.parametrize("task", ["MO-Swimmer-v2", "MMSD-v1"])
def test_a_pickled_trainer_continues_as_the_original(task):
    from pbmorl.core.moppo import MOPPO, MOPPOConfig
    cfg = MOPPOConfig(num_envs=2, num_steps=64, num_minibatches=4, update_epochs=2,
                      torch_threads=1)
    weights = np.eye(envs.task_spec(task).n_obj)
    trainer = MOPPO(task, weights, cfg, seed=3, total_iterations=5)
    trainer.step()
    copy = pickle.loads(pickle.dumps(trainer))
    for _ in range(3):
        a, b = trainer.step(), copy.step()
        np.testing.assert_array_equal(a.objectives, b.objectives)
    for key, value in trainer.snapshot(0).items():
        np.testing.assert_array_equal(value, copy.snapshot(0)[key])


@pytest.mark.parametrize("task", ["MO-Hopper-v2", "Go2-v0"])
def test_default_physics_threads_follow_the_restoring_process(task, monkeypatch):
    import envs.batched

    auto = envs.make_batched(task, 3, seed=0)
    fixed = envs.make_batched(task, 3, seed=0, nthread=2)
    monkeypatch.setattr(envs.batched, "default_threads", lambda: 1)  # a worker pinned to 1 CPU
    assert pickle.loads(pickle.dumps(auto)).nthread == 1
    assert pickle.loads(pickle.dumps(fixed)).nthread == 2  # an explicit count is kept
