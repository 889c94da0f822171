"""Bad input gets an exception that names the problem; a diverged state never leaks NaN."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from envs import MMSDConfig, UnknownTaskError, make_batched, task_spec


@pytest.mark.parametrize("task", ["MO-Hopper-v2", "MMSD-v1"])
def test_batched_action_errors(task):
    env = make_batched(task, 2, seed=0)
    env.reset()
    act = task_spec(task).act_dim
    with pytest.raises(ValueError, match=rf"shape \(2, {act}\)"):
        env.step(np.zeros((3, act)))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(act))
    with pytest.raises(TypeError, match="dtype int64"):
        env.step(np.zeros((2, act), dtype=np.int64))
    with pytest.raises(TypeError, match="floating"):
        env.step([["a"] * act] * 2)
    bad = np.zeros((2, act))
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="NaN or inf.*env copy 1"):
        env.step(bad)
    bad[1, 0] = np.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(bad)
    env.step(np.zeros((2, act), dtype=np.float32))  # still usable after refused calls


@pytest.mark.parametrize("task", ["MO-Ant-v2", "MMSD-ref-v1"])
def test_single_env_action_errors(task):
    env = gymnasium.make(task)
    env.reset(seed=0)
    act = task_spec(task).act_dim
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(act + 1))
    with pytest.raises(TypeError, match="floating"):
        env.step(np.zeros(act, dtype=bool))
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.full(act, np.nan))


def test_unknown_task_and_preset():
    with pytest.raises(UnknownTaskError, match="Did you mean MO-Hopper-v2"):
        make_batched("MO-Hoper-v2", 2)
    with pytest.raises(UnknownTaskError, match="Known tasks"):
        task_spec("CartPole-v1")
    with pytest.raises(UnknownTaskError, match="unknown MMSD preset 'mmsd-v9'"):
        make_batched("MMSD-v1", 2, preset="mmsd-v9")
    with pytest.raises(UnknownTaskError, match="preset"):
        MMSDConfig(preset="nope")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="unknown MMSD option"):
        make_batched("MMSD-v1", 2, horizn=12)
    with pytest.raises(ValueError, match="horizon"):
        make_batched("MMSD-ref-v1", 2, horizon=48)


@pytest.mark.parametrize("n", [0, -3, 2.5, True, "4", None])
def test_invalid_batch_size(n):
    with pytest.raises((TypeError, ValueError), match="num_envs"):
        make_batched("MO-Swimmer-v2", n)


def test_step_before_reset():
    env = make_batched("MO-Swimmer-v2", 2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((2, 2)))


def test_diverged_state_terminates_without_nan_batched():
    env = make_batched("MO-Walker2d-v2", 3, seed=0)
    env.reset()
    qpos = env._sim["qpos"][[1]].copy()
    with pytest.raises(ValueError, match="finite"):
        env.set_state(np.array([1]), qpos, np.full((1, 9), np.nan))
    env.set_state(np.array([1]), qpos, np.full((1, 9), 1e9))  # blows up in the next substep
    st = env.step(np.zeros((3, 6)))
    assert st.terminated.tolist() == [False, True, False]
    for arr in (st.obs, st.objectives, st.final_obs):
        assert np.isfinite(arr).all()
    np.testing.assert_array_equal(st.objectives[1], 0.0)
    np.testing.assert_array_equal(st.episodes.index, [1])
    # the copy was auto-reset to the initial state and runs on
    st = env.step(np.zeros((3, 6)))
    assert np.isfinite(st.obs).all() and not st.terminated[1]


def test_diverged_state_terminates_without_nan_single():
    env = gymnasium.make("MO-Ant-v2")
    env.reset(seed=0)
    env.unwrapped.data.qvel[:] = 1e20
    obs, reward, terminated, _, info = env.step(np.zeros(8, dtype=np.float32))
    assert terminated and info["diverged"]
    assert np.isfinite(obs).all() and np.isfinite(reward).all()
