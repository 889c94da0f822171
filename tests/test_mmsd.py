"""MMSD against mmsd.md: constraints, bounds, conflicts, the spec's reference numbers."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from scipy.stats import spearmanr

from envs import make_batched
from envs.mmsd import MMSDCore, load_data

L, U, C = np.array([125.0, 100.0]), np.array([250.0, 200.0]), np.array([50.0, 40.0])


def rollout_returns(actions_fn, n, seed=0, **options):
    env = make_batched("MMSD-v1", n, seed=seed, **options)
    obs = env.reset()
    total = np.zeros((n, 3))
    storage = [env.core.s.copy()]
    for t in range(env.horizon):
        st = env.step(actions_fn(t, obs))
        total += st.objectives
        storage.append(env.last_info["storage"])
        obs = st.obs
        assert st.terminated.all() == (t == env.horizon - 1)
    return total, np.array(storage)


@pytest.mark.parametrize("mode", ["level", "delta"])
@pytest.mark.parametrize("random_s0", [False, True])
def test_v1_constraints_always_hold(mode, random_s0):
    rng = np.random.default_rng(0)
    _, s = rollout_returns(lambda t, o: rng.normal(0, 2, size=(200, 3)), 200,
                           action_mode=mode, random_initial_storage=random_s0)
    assert (s >= L - 1e-9).all() and (s <= U + 1e-9).all()
    assert (np.abs(np.diff(s, axis=0)) <= C + 1e-9).all()


def test_v1_rewards_bounded_and_storage_telescopes():
    env = make_batched("MMSD-v1", 300, seed=1, random_initial_storage=True)
    env.reset()
    rng = np.random.default_rng(1)
    s0 = env.core.s.sum(axis=1).copy()
    total = np.zeros((300, 3))
    for _ in range(12):
        st = env.step(rng.uniform(-1, 1, size=(300, 3)))
        assert (st.objectives[:, :2] >= 0).all() and (st.objectives[:, :2] <= 1 / 12 + 1e-12).all()
        total += st.objectives
    assert (total >= -1e-12).all() and (total <= 1 + 1e-12).all()
    s_final = env.last_info["terminal_storage"]
    # f3 telescopes to the eq. 8 terminal form (S(T) − S_l)/(S_u − S_l), S_l = 225, S_u = 450
    np.testing.assert_allclose(total[:, 2], (s_final - 225.0) / 225.0, atol=1e-12)
    assert (s0 >= 225.0).all()


def test_v1_constant_action_returns_match_spec():
    """mmsd.md §6: (1, 0.353, 1) lowest price + full charge; (0, 0.714, 0) highest price with
    storage held at l; (0, 0.627, 1) highest price + full charge."""
    cases = {(-1, 1, 1): (1.0, 0.353, 1.0), (1, -1, -1): (0.0, 0.714, 0.0),
             (1, 1, 1): (0.0, 0.627, 1.0)}
    for a, expected in cases.items():
        total, _ = rollout_returns(lambda t, o, a=a: np.array([a], dtype=float), 1)
        np.testing.assert_allclose(total[0], expected, atol=6e-4)


def test_v1_objectives_conflict_across_random_policies():
    """mmsd.md §6: corr(f1, f2) ≈ −0.84, corr(f2, f3) ≈ −0.52, corr(f1, f3) ≈ 0."""
    rng = np.random.default_rng(2)
    total, _ = rollout_returns(lambda t, o: rng.uniform(-1, 1, size=(400, 3)), 400)
    r12 = spearmanr(total[:, 0], total[:, 1]).statistic
    r23 = spearmanr(total[:, 1], total[:, 2]).statistic
    r13 = spearmanr(total[:, 0], total[:, 2]).statistic
    assert r12 < -0.6 and r23 < -0.3 and abs(r13) < 0.2


def test_v1_utility_is_continuous_at_the_cap():
    cap = np.array([3.4442, 3.7174, 1.3810]) / 0.5 * 100  # kW: 689 / 743 / 276
    below = MMSDCore.utility_v1(cap - 1e-6)
    above = MMSDCore.utility_v1(cap + 1e-6)
    np.testing.assert_allclose(below, above, atol=1e-5)
    np.testing.assert_allclose(above, 100 * np.array([3.4442, 3.7174, 1.3810]) ** 2, rtol=1e-12)


def test_ref_one_step_by_hand():
    """One mmsd-ref step computed from §2 and the shifted data of quirk 1."""
    env = gymnasium.make("MMSD-ref-v1")
    obs, info = env.reset(seed=3)
    np.testing.assert_allclose(obs, [3 / 66, 150 / 3600, 150 / 3600, 150 / 3600, 0.0])
    s0 = info["storage"]
    assert 125 <= s0[0] <= 150 and 100 <= s0[1] <= 120
    data = load_data()
    t = 1
    b = np.array([data[t, 1], data[t + 1, 2], data[t + 2, 3]])  # MG2, MG3 read t+1, t+2
    v = np.array([data[t, 4], data[t + 1, 5], data[t + 2, 6]])
    a = np.array([0.5, -1.0, 0.0])  # x = (1.2, 0.6, 1.0) → λ = 3.5
    x = (a + 2.5) / 2.5
    lam = 1.5 + 2 * x[2]
    h = np.array([0.01 * lam**2 - 0.12 * lam + 0.26, -0.01 * lam**2 + 0.13,
                  -0.01 * lam**2 + 0.02 * lam + 0.08])
    pd = (1 + h) * b
    pg = np.array([x[0] * (b[0] - v[0]), x[1] * (b[1] - v[1]), pd[2] - v[2]])
    s1 = s0 + pg[:2] - pd[:2] + v[:2]
    w = np.array([3.4442, 3.7174, 1.3810])
    util = np.where((pd >= 0) & (pd <= w / 0.5), w * pd - 0.25 * pd**2, w / 0.5)
    r = np.array([np.sum(util - lam * pd), lam * pg.sum() - 0.01 * pg.sum() ** 2, s1.sum()])
    weights = np.array([95.0, 200.0, 3.8])
    for i, (upper, lower, ramp) in enumerate(((250, 125, 25), (200, 100, 20))):
        excess = max(0, s1[i] - upper) + max(0, lower - s1[i])
        if excess > 1:
            r -= np.maximum(1, excess * weights)
        d = abs(s1[i] - s0[i])
        if d > ramp + 1:
            r -= np.maximum(1, (d - ramp) * weights)
    expected = np.array([max(0, (20000 + r[0]) / 44.4) / 450, max(0, (20000 + r[1]) / 44.4) / 450,
                         r[2] / 450])
    obs, obj, terminated, _, info = env.step(a)
    np.testing.assert_allclose(obj, expected, rtol=1e-12)
    np.testing.assert_allclose(info["storage"], np.clip(s1, [125, 100], [250, 200]))
    np.testing.assert_allclose(obs[0], (3 + lam) / 66)
    assert not terminated


def test_ref_random_policies_trigger_many_penalty_checks():
    """Quirk 5: N(0, 1) policies trigger about 30 of the 48 checks per episode; penalties hit all
    three objectives, so f3 (the summed levels) drops well below the unpenalised level sum."""
    env = make_batched("MMSD-ref-v1", 200, seed=0)
    env.reset()
    rng = np.random.default_rng(0)
    f3 = np.zeros(200)
    for _ in range(12):
        st = env.step(rng.normal(size=(200, 3)))
        f3 += st.objectives[:, 2]
    unpenalised_max = 12 * (250 + 200) / 450
    assert np.median(f3) < 0.5 * unpenalised_max


def test_episode_length_option_and_forecast():
    env = make_batched("MMSD-v1", 2, seed=0, horizon=48, forecast_obs=True)
    obs = env.reset()
    assert obs.shape == (2, 13)
    for t in range(48):
        st = env.step(np.zeros((2, 3)))
        assert st.terminated.all() == (t == 47)
