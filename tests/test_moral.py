"""MORAL-style baseline: the Bradley–Terry posterior, the query rule, and end-to-end runs."""

from __future__ import annotations

import numpy as np
import pytest

import envs
from baselines.moral import MORAL, BradleyTerryPosterior
from pbmorl.decision import SimulatedDM, fuzzy_preference, prefers_objective
from pbmorl.interface import Budget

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
