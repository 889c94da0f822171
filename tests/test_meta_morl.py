"""META-MORL (Reptile): the meta-update and adaptation to the decision maker's preference."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from baselines.meta_morl import METAMORL, _broadcast, _meta_state
from pbmorl.decision import SimulatedDM, a_priori_weights, prefers_objective
from pbmorl.interface import Budget
from pbmorl.moppo import MOPPO, MOPPOConfig
from pbmorl.weights import das_dennis

FAST = {"moppo": {"torch_threads": 1, "num_minibatches": 4, "update_epochs": 4}}


def test_meta_state_is_the_slot_mean_and_broadcast_copies_it():
    cfg = MOPPOConfig(num_envs=2, num_steps=32, num_minibatches=4, torch_threads=1)
    t = MOPPO("MO-Swimmer-v2", das_dennis(2, 5)[:3], cfg, total_iterations=2)
    t.step()
    flat = t.policy.flat.detach().double().numpy()
    state = _meta_state(t)
    np.testing.assert_allclose(state["flat"], flat.mean(axis=0))
    _broadcast(t, state)
    out = t.policy.flat.detach().double().numpy()
    np.testing.assert_allclose(out, np.tile(state["flat"], (3, 1)), rtol=1e-6)
    assert (t.optimizer.steps == 0).all()
    assert torch.equal(t.optimizer.exp_avg[0], torch.zeros_like(t.optimizer.exp_avg[0]))


@pytest.mark.parametrize("pref", [0, 2])
def test_adaptation_improves_the_preferred_utility(pref):
    dm = SimulatedDM(prefers_objective(pref))
    budget = Budget(512 * 21 * 2 + 512 * 20)
    r = METAMORL().run("MMSD-v1", budget, seed=0, decision_maker=dm,
                       config={**FAST, "meta_share": 0.68}, progress=False)
    assert r.extra["meta_steps"] == 2 and r.extra["fine_tuning_iterations"] == 20
    assert r.train_env_steps == budget.env_steps
    w = a_priori_weights(dm, 3)
    before = w @ np.array(r.extra["meta_policy_objectives"])
    after = w @ np.array(r.extra["adapted_policy_objectives"])
    assert after > before + 0.1


def test_meta_morl_budget_errors():
    dm = SimulatedDM(prefers_objective(0))
    with pytest.raises(ValueError, match="meta-steps"):
        METAMORL().run("MMSD-v1", Budget(1000), seed=0, decision_maker=dm, progress=False)
    with pytest.raises(ValueError, match="meta_share"):
        METAMORL().run("MMSD-v1", Budget(10**6), seed=0, decision_maker=dm,
                       config={"meta_share": 1.0}, progress=False)
