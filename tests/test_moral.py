"""MORAL-style baseline: the Bradley–Terry posterior, its temperature, the query rule, and
end-to-end runs."""

from __future__ import annotations

import numpy as np
import pytest

import envs
from baselines.moral import MORAL, BradleyTerryPosterior, MORALConfig
from pbmorl.core.decision import SimulatedDM, fuzzy_preference, prefers_objective
from pbmorl.core.interface import Budget

TINY = {"moppo": {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 2,
                  "torch_threads": 1}, "n_queries": 4, "n_samples": 300, "warmup": 200}


@pytest.mark.parametrize("w_true", [np.array([0.8, 0.2]), np.array([0.3, 0.7])])
def test_posterior_concentrates_near_the_true_weight(w_true):
    rng = np.random.default_rng(1)
    post = BradleyTerryPosterior(2, seed=2)

    def spread(samples):  # spread of the directions w/‖w‖
        return (samples / np.linalg.norm(samples, axis=1, keepdims=True)).std(axis=0).sum()

    prior_spread = spread(post.samples)
    for _ in range(40):
        cands = rng.normal(size=(50, 2))
        d = cands[int(np.argmax(post.volume_removal(cands)))]
        post.update(d if w_true @ d > 0 else -d)  # the simulated DM's answer
    np.testing.assert_allclose(post.mean_weight(), w_true, atol=0.08)
    assert spread(post.samples) < 0.7 * prior_spread


def test_volume_removal_prefers_ambiguous_pairs():
    post = BradleyTerryPosterior(2, seed=0)
    post.samples = np.tile([0.6, 0.6], (100, 1))  # a certain posterior along (1, 1)
    cands = np.array([[1.0, 1.0], [1.0, -1.0], [3.0, 2.0]])
    score = post.volume_removal(cands)
    assert int(np.argmax(score)) == 1  # orthogonal to w: the answer is a coin flip
    np.testing.assert_allclose(score[1], 0.5)


@pytest.fixture(scope="module")
def cheetah_returns():
    """Return vectors of real MO-HalfCheetah-v2 episodes: 16 random tanh-linear policies of
    gains 0.1..3 with Gaussian action noise, run for one horizon (about 50 episodes)."""
    n = 16
    sim = envs.make_batched("MO-HalfCheetah-v2", n, seed=0, nthread=1)
    rng = np.random.default_rng(0)
    W = rng.normal(size=(n, sim.obs_dim, sim.act_dim)) / np.sqrt(sim.obs_dim)
    gain = np.geomspace(0.1, 3.0, n)[:, None]
    obs, returns = sim.reset(), []
    for _ in range(sim.spec.horizon):
        noise = 0.3 * rng.normal(size=(n, sim.act_dim))
        a = gain * np.tanh(np.einsum("bi,bij->bj", obs, W)) + noise
        step = sim.step(np.clip(a, -1.0, 1.0))
        obs = step.obs
        returns.extend(step.episodes.returns)
    sim.close()
    return np.array(returns)


@pytest.mark.parametrize("pref", [0, 1])
def test_forty_queries_on_real_returns_learn_the_preferred_objective(cheetah_returns, pref):
    """40 queries, each among 20 of the episodes (as a rollout's recent episodes) by MORAL's
    volume-removal rule, answered by the DM who prefers f_pref: the posterior mean weight on it
    reaches 0.8 (Δ divided by the return range left it near 0.55)."""
    R = cheetah_returns
    assert len(R) >= 20 and np.ptp(R, axis=0).min() > 100  # real, varied episodes
    cfg = MORALConfig()
    post = BradleyTerryPosterior(2, cfg.n_samples, cfg.warmup, cfg.proposal_var, seed=0)
    dm = SimulatedDM(prefers_objective(pref))
    rng = np.random.default_rng(0)
    for _ in range(40):
        pool = R[rng.choice(len(R), size=cfg.recent_episodes, replace=False)]
        MORAL._query(pool, post, dm, rng, cfg.sharpness)
    assert dm.n_queries == 40
    assert post.mean_weight()[pref] >= 0.8


def test_temperature_follows_the_scale_of_the_returns(cheetah_returns):
    R = cheetah_returns[:20]
    tau = MORAL._temperature(R, 10.0)
    ii, jj = np.triu_indices(len(R), k=1)
    assert tau == pytest.approx(np.median(np.linalg.norm(R[ii] - R[jj], axis=1)) / 10.0)
    assert MORAL._temperature(1000.0 * R, 10.0) == pytest.approx(1000.0 * tau)
    assert MORAL._temperature(np.ones((3, 2)), 10.0) == 1.0  # equal candidates
    # the likelihood, and so the query rule, does not depend on the unit of the returns
    post = BradleyTerryPosterior(2, seed=0)
    D = R[ii] - R[jj]
    np.testing.assert_allclose(post.volume_removal(D, tau),
                               post.volume_removal(1000.0 * D, 1000.0 * tau))


def test_weights_are_learned_on_the_raw_return_scale():
    """A fuzzy DM's weights (on raw returns) are recovered when the objectives' scales differ:
    w is learned on raw returns, the scale MOPPO applies it on (de-normalised advantages).
    Learning on per-objective-scaled returns would give about (0.27, 0.73) here."""
    rng = np.random.default_rng(3)
    R = rng.normal(size=(60, 2)) * [1.0, 4.0]
    w_true = np.array([0.6, 0.4])
    post = BradleyTerryPosterior(2, seed=1)
    dm = SimulatedDM(fuzzy_preference(w_true))
    for _ in range(40):
        MORAL._query(R[rng.choice(len(R), size=20, replace=False)], post, dm, rng)
    np.testing.assert_allclose(post.mean_weight(), w_true, atol=0.05)


@pytest.mark.parametrize("task", ["MO-Swimmer-v2", "MO-Hopper-v3", "MMSD-v1"])
def test_moral_runs_with_its_query_schedule(task):
    m = envs.task_spec(task).n_obj
    batch = 2 * 64 if envs.task_spec(task).kind == "mujoco" else 512
    cfg = dict(TINY)
    if envs.task_spec(task).kind == "mmsd":
        cfg["moppo"] = {"num_minibatches": 4, "update_epochs": 2, "torch_threads": 1}
    dm = SimulatedDM(prefers_objective(0))
    r = MORAL().run(task, Budget(batch * 8), seed=0, decision_maker=dm, config=cfg,
                    progress=False)
    assert len(r.queries) == 4 == dm.n_queries
    assert all(q["temperature"] > 0 for q in r.queries)
    steps = [q["env_steps"] for q in r.queries]
    assert steps == sorted(steps)
    for w in r.extra["weights"]:
        assert len(w) == m and abs(sum(w) - 1) < 1e-9 and min(w) >= 0
    assert len(r.points) == 8


def test_moral_needs_a_dm_and_a_budget():
    with pytest.raises(ValueError, match="decision maker"):
        MORAL().run("MO-Swimmer-v2", Budget(10**5), seed=0, config=TINY, progress=False)
    with pytest.raises(ValueError, match="smaller than one rollout"):
        MORAL().run("MO-Swimmer-v2", Budget(10), seed=0,
                    decision_maker=SimulatedDM(fuzzy_preference(np.array([0.5, 0.5]))),
                    config=TINY, progress=False)
