"""The seven MuJoCo tasks against independent computations from tasks.md §1–§2.

Every expected value here is computed in the test from the MuJoCo state before and after the
step and the clipped action, with the formulas written out again from the spec; the env's own
rule code (envs.kernels) is never called.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from envs import MUJOCO_TASK_IDS

DIMS = {  # task: (obs, act, m, horizon, frame_skip, timestep)
    "MO-Ant-v2": (27, 8, 2, 500, 5, 0.01),
    "MO-HalfCheetah-v2": (17, 6, 2, 500, 5, 0.01),
    "MO-Hopper-v2": (11, 3, 2, 500, 5, 0.002),
    "MO-Humanoid-v2": (376, 17, 2, 1000, 5, 0.003),
    "MO-Swimmer-v2": (8, 2, 2, 500, 4, 0.01),
    "MO-Walker2d-v2": (17, 6, 2, 500, 4, 0.002),
    "MO-Hopper-v3": (11, 3, 3, 500, 5, 0.002),
}
BOUNDS = {
    "MO-Ant-v2": np.ones(8), "MO-HalfCheetah-v2": np.ones(6), "MO-Hopper-v2": np.array([2, 2, 4.]),
    "MO-Hopper-v3": np.array([2, 2, 4.]), "MO-Humanoid-v2": np.full(17, 0.4),
    "MO-Swimmer-v2": np.ones(2), "MO-Walker2d-v2": np.ones(6),
}


def snapshot(env) -> dict:
    u = env.unwrapped
    d, m = u.data, u.model
    return {
        "qpos": d.qpos.copy(), "qvel": d.qvel.copy(),
        "torso": d.body("torso").xpos.copy() if "torso" in [m.body(i).name for i in range(m.nbody)]
        else None,
        "com": (m.body_mass[:, None] * d.xipos).sum(0) / m.body_mass.sum(),
    }


def expected_objectives(task, before, after, action, dt):
    """tasks.md §2, written independently of envs.kernels."""
    lo, hi = -BOUNDS[task], BOUNDS[task]
    action = np.asarray(action, dtype=np.float64)
    a = action if task == "MO-Humanoid-v2" else np.clip(action, lo, hi)
    sq = float(np.sum(a**2))
    vx = (after["qpos"][0] - before["qpos"][0]) / dt
    if task == "MO-Ant-v2":
        v = (after["torso"][:2] - before["torso"][:2]) / dt
        return np.array([v[0] + 1 - 0.5 * sq, v[1] + 1 - 0.5 * sq])
    if task == "MO-HalfCheetah-v2":
        return np.array([min(4.0, vx) + 1, 5 - sq])
    if task in ("MO-Hopper-v2", "MO-Hopper-v3"):
        dz = after["qpos"][1] - 1.25
        if task == "MO-Hopper-v2":
            ro = 1 - 2e-4 * sq
            return np.array([1.5 * vx + ro, 12 * dz + ro])
        return np.array([1.5 * vx + 1, 12 * dz + 1, 5 - sq])
    if task == "MO-Humanoid-v2":
        vcom = (after["com"][0] - before["com"][0]) / dt
        return np.array([1.25 * vcom + 3, 6 - 4 * sq])
    if task == "MO-Swimmer-v2":
        return np.array([vx, 0.3 - 0.15 * sq])
    if task == "MO-Walker2d-v2":
        return np.array([vx + 1, 5 - sq])
    raise AssertionError(task)


def expected_done(task, q):
    if task == "MO-HalfCheetah-v2":
        return not abs(q[2]) < np.deg2rad(50)
    if task in ("MO-Hopper-v2", "MO-Hopper-v3"):
        return not (q[1] > 0.4 and all(abs(q[k]) < np.deg2rad(90) for k in (2, 3, 4, 5)))
    if task == "MO-Walker2d-v2":
        return not (0.8 < q[1] < 2.0 and -1.0 < q[2] < 1.0)
    if task == "MO-Humanoid-v2":
        return bool(q[2] < 1.0 or q[2] > 2.0)
    return False  # Ant: only non-finite; Swimmer: never


def expected_obs(task, env):
    d = env.unwrapped.data
    if task == "MO-Ant-v2":
        return np.concatenate([d.qpos[2:], d.qvel])
    if task in ("MO-HalfCheetah-v2",):
        return np.concatenate([d.qpos[1:], d.qvel])
    if task in ("MO-Hopper-v2", "MO-Hopper-v3", "MO-Walker2d-v2"):
        return np.concatenate([d.qpos[1:], np.clip(d.qvel, -10, 10)])
    if task == "MO-Swimmer-v2":
        return np.concatenate([d.qpos[2:], d.qvel])
    if task == "MO-Humanoid-v2":
        return np.concatenate([d.qpos[2:], d.qvel, d.cinert.ravel(), d.cvel.ravel(),
                               d.qfrc_actuator, np.zeros(84)])
    raise AssertionError(task)


@pytest.mark.parametrize("task", MUJOCO_TASK_IDS)
def test_spaces_and_timing(task):
    obs_dim, act_dim, m, horizon, fs, ts = DIMS[task]
    env = gymnasium.make(task)
    u = env.unwrapped
    assert env.observation_space.shape == (obs_dim,)
    assert env.action_space.shape == (act_dim,)
    np.testing.assert_allclose(env.action_space.high, BOUNDS[task], rtol=1e-7)
    np.testing.assert_allclose(env.action_space.low, -BOUNDS[task], rtol=1e-7)
    assert u.reward_space.shape == (m,)
    assert env.spec.max_episode_steps == horizon
    assert u.frame_skip == fs and u.model.opt.timestep == ts
    assert u.dt == pytest.approx(fs * ts)


@pytest.mark.parametrize("task", MUJOCO_TASK_IDS)
def test_objectives_obs_termination_from_state(task):
    env = gymnasium.make(task)
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=3)
    np.testing.assert_array_equal(obs, expected_obs(task, env))
    dt = env.unwrapped.dt
    n_done = 0
    for _ in range(150):
        before = snapshot(env)
        action = rng.uniform(-1.5, 1.5, size=env.action_space.shape) * BOUNDS[task]
        obs, reward, terminated, truncated, info = env.step(action.astype(np.float32))
        after = snapshot(env)
        assert reward.dtype == np.float64 and reward.shape == (DIMS[task][2],)
        np.testing.assert_allclose(
            reward, expected_objectives(task, before, after, action.astype(np.float32), dt),
            rtol=1e-12, atol=1e-12,
        )
        np.testing.assert_array_equal(info["obj"], reward)
        np.testing.assert_array_equal(obs, expected_obs(task, env))
        assert terminated == expected_done(task, after["qpos"])
        if terminated or truncated:
            n_done += 1
            env.reset()
    if task in ("MO-Hopper-v2", "MO-Hopper-v3", "MO-Walker2d-v2", "MO-Humanoid-v2"):
        assert n_done > 0, "random actions should end some episodes"


@pytest.mark.parametrize("task", ["MO-HalfCheetah-v2", "MO-Hopper-v2", "MO-Walker2d-v2",
                                  "MO-Humanoid-v2"])
def test_termination_thresholds_near_the_boundary(task):
    """States placed on both sides of each threshold: the flag follows the spec's predicate."""
    env = gymnasium.make(task)
    env.reset(seed=0)
    u = env.unwrapped
    q0 = u.init_qpos.copy()
    cases = {
        "MO-HalfCheetah-v2": [(2, np.deg2rad(50) + d) for d in (-0.02, 0.02)]
        + [(2, -np.deg2rad(50) + d) for d in (-0.02, 0.02)],
        "MO-Hopper-v2": [(1, 0.4 + d) for d in (-0.02, 0.05)]
        + [(k, np.deg2rad(90) + d) for k in (2, 3, 4, 5) for d in (-0.05, 0.05)],
        "MO-Walker2d-v2": [(1, 0.8 + d) for d in (-0.02, 0.05)] + [(1, 2.0 + d) for d in
                                                                  (-0.05, 0.05)]
        + [(2, 1.0 + d) for d in (-0.05, 0.05)] + [(2, -1.0 + d) for d in (-0.05, 0.05)],
        "MO-Humanoid-v2": [(2, 1.0 + d) for d in (-0.02, 0.05)] + [(2, 2.0 + d) for d in
                                                                  (-0.05, 0.05)],
    }[task]
    # angle cases start in the air, so that no contact moves the angle much within one step
    lift = {"MO-HalfCheetah-v2": (1, 1.0), "MO-Hopper-v2": (1, 1.75)}.get(task)
    seen = set()
    for k, value in cases:
        env.reset()
        q = q0.copy()
        if lift is not None and k != lift[0]:
            q[lift[0]] = lift[1]
        q[k] = value
        u.set_state(q, np.zeros(u.model.nv))
        _, _, terminated, _, _ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        assert terminated == expected_done(task, u.data.qpos), (k, value)
        seen.add(terminated)
    assert seen == {True, False}


def test_horizon_truncates_at_500_and_1000():
    env = gymnasium.make("MO-Swimmer-v2")  # never terminates
    env.reset(seed=0)
    zero = np.zeros(2, dtype=np.float32)
    for t in range(1, 501):
        _, _, terminated, truncated, _ = env.step(zero)
        assert not terminated
        assert truncated == (t == 500)
    assert gymnasium.spec("MO-Humanoid-v2").max_episode_steps == 1000


@pytest.mark.parametrize("task", ["MO-HalfCheetah-v2", "MO-Walker2d-v2", "MO-Hopper-v3",
                                  "MO-Swimmer-v2"])
def test_energy_objective_range(task):
    """Per-step energy at most 5 (0.3 for Swimmer) and at least its clipped-action minimum."""
    env = gymnasium.make(task)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    k = {"MO-Hopper-v3": 2}.get(task, 1)
    hi, lo = {"MO-Swimmer-v2": (0.3, 0.0), "MO-Hopper-v3": (5.0, -19.0)}.get(task, (5.0, -1.0))
    values = []
    for _ in range(200):
        a = rng.normal(0, 3, size=env.action_space.shape).astype(np.float32)  # often out of bounds
        _, r, term, trunc, _ = env.step(a)
        values.append(r[k])
        if term or trunc:
            env.reset()
    values = np.array(values)
    assert values.max() <= hi + 1e-12 and values.min() >= lo - 1e-12
    assert values.min() < lo + 0.5  # saturated actions reach the minimum


@pytest.mark.parametrize("task", MUJOCO_TASK_IDS)
def test_reset_is_deterministic_except_humanoid(task):
    env = gymnasium.make(task)
    o1, _ = env.reset(seed=0)
    o2, _ = env.reset(seed=1)
    if task == "MO-Humanoid-v2":
        u = env.unwrapped
        assert not np.array_equal(o1, o2)
        assert np.abs(u.data.qpos - u.init_qpos).max() <= 0.01
        assert np.abs(u.data.qvel).max() <= 0.01
    else:
        np.testing.assert_array_equal(o1, o2)


@pytest.mark.parametrize("task", ["MO-Humanoid-v2", "MO-Hopper-v2"])
def test_seeded_determinism(task):
    def run(seed):
        env = gymnasium.make(task)
        env.reset(seed=seed)
        rng = np.random.default_rng(5)
        out = []
        for _ in range(60):
            a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            o, r, te, tr, _ = env.step(a)
            out.append(np.concatenate([o, r]))
            if te or tr:
                env.reset()
        return np.array(out)

    np.testing.assert_array_equal(run(4), run(4))
