"""The batched simulator reproduces single gymnasium envs (to 1e-10) and keeps its books right."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from envs import MMSD_TASK_IDS, MUJOCO_TASK_IDS, make_batched

TOL = 1e-10


def run_single(task, seeds, actions):
    """Copy i as a single env: reset(seed=seeds[i]), then reset() after each episode."""
    B, T = len(seeds), actions.shape[0]
    rec = {k: [] for k in ("obs", "obj", "term", "trunc", "final")}
    for i in range(B):
        env = gymnasium.make(task)
        obs, _ = env.reset(seed=int(seeds[i]))
        per = {k: [] for k in rec}
        for t in range(T):
            o, r, te, tr, _ = env.step(actions[t, i])
            per["final"].append(o)
            if te or tr:
                o, _ = env.reset()
            per["obs"].append(o)
            per["obj"].append(r)
            per["term"].append(te)
            per["trunc"].append(tr)
        for k in rec:
            rec[k].append(np.array(per[k]))
    return {k: np.stack(v, axis=1) for k, v in rec.items()}, obs


def run_batched(task, B, seed, actions, **kw):
    env = make_batched(task, B, seed=seed, **kw)
    first = env.reset()
    rec = {k: [] for k in ("obs", "obj", "term", "trunc", "final")}
    episodes = []
    for t in range(actions.shape[0]):
        st = env.step(actions[t])
        rec["obs"].append(st.obs)
        rec["obj"].append(st.objectives)
        rec["term"].append(st.terminated)
        rec["trunc"].append(st.truncated)
        rec["final"].append(st.final_obs)
        episodes.append(st.episodes)
    return {k: np.array(v) for k, v in rec.items()}, first, episodes


def random_actions(task, B, T, scale, seed=0):
    env = gymnasium.make(task)
    rng = np.random.default_rng(seed)
    high = np.minimum(env.action_space.high, 5.0)
    return (rng.uniform(-scale, scale, size=(T, B, env.action_space.shape[0])) * high).astype(
        np.float64
    )


@pytest.mark.parametrize("task", MUJOCO_TASK_IDS + MMSD_TASK_IDS)
def test_batched_equals_single(task):
    B, seed = 3, 11
    T = 40 if task == "MO-Humanoid-v2" else 120
    actions = random_actions(task, B, T, scale=1.3)
    single, _ = run_single(task, [seed + i for i in range(B)], actions)
    batched, _, _ = run_batched(task, B, seed, actions)
    for k in ("obs", "obj", "final"):
        np.testing.assert_allclose(batched[k], single[k], rtol=0, atol=TOL, err_msg=k)
    np.testing.assert_array_equal(batched["term"], single["term"])
    np.testing.assert_array_equal(batched["trunc"], single["trunc"])
    if task in ("MO-Hopper-v2", "MO-Walker2d-v2", "MO-Humanoid-v2") or task in MMSD_TASK_IDS:
        assert batched["term"].any(), "the comparison should cover auto-resets"


def test_batched_truncation_and_episode_stats():
    task, B, T = "MO-Swimmer-v2", 2, 505
    actions = random_actions(task, B, T, scale=1.0)
    single, _ = run_single(task, [0, 1], actions)
    batched, _, episodes = run_batched(task, B, 0, actions)
    np.testing.assert_allclose(batched["obs"], single["obs"], rtol=0, atol=TOL)
    assert batched["trunc"][499].all() and batched["trunc"].sum() == 2
    ended = episodes[499]
    np.testing.assert_array_equal(ended.index, [0, 1])
    np.testing.assert_array_equal(ended.lengths, [500, 500])
    np.testing.assert_allclose(ended.returns, batched["obj"][:500].sum(axis=0), rtol=1e-12)


def test_episode_returns_sum_objectives_across_resets():
    env = make_batched("MO-Hopper-v2", 4, seed=0)
    env.reset()
    rng = np.random.default_rng(0)
    running = np.zeros((4, 2))
    checked = 0
    for _ in range(200):
        st = env.step(rng.uniform(-3, 3, size=(4, 3)))
        running += st.objectives
        for i, ret, length in zip(st.episodes.index, st.episodes.returns, st.episodes.lengths,
                                  strict=True):
            np.testing.assert_allclose(ret, running[i], rtol=1e-12)
            assert 1 <= length <= 500
            running[i] = 0.0
            checked += 1
    assert checked > 0


def test_thread_count_does_not_change_results():
    actions = random_actions("MO-Walker2d-v2", 5, 60, scale=1.5)
    one, _, _ = run_batched("MO-Walker2d-v2", 5, 3, actions, nthread=1)
    two, _, _ = run_batched("MO-Walker2d-v2", 5, 3, actions, nthread=2)
    for k in one:
        np.testing.assert_array_equal(one[k], two[k])


def test_reset_with_seed_reproduces():
    env = make_batched("MO-Humanoid-v2", 3, seed=0)
    a = env.reset(seed=5)
    env.step(np.zeros((3, 17)))
    b = env.reset(seed=5)
    np.testing.assert_array_equal(a, b)
    c = env.reset(seed=6)
    assert not np.array_equal(a, c)
