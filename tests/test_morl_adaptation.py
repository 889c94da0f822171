"""MORL-Adaptation: the envelope target, the homotopy loss and the preference conditioning."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from baselines.morl_adaptation import MORLAdaptation, envelope_targets, envelope_values
from pbmorl.core.decision import SimulatedDM, prefers_objective
from pbmorl.core.interface import Budget
from pbmorl.core.moppo import MOPPO, MOPPOConfig
from pbmorl.core.moppo.policy import Conditioned
from pbmorl.core.moppo.update import ENVELOPE_WEIGHT, TransitionBatch, ppo_update

TINY = MOPPOConfig(num_envs=2, num_steps=16, num_minibatches=1, update_epochs=1,
                   torch_threads=1)


def test_envelope_picks_the_candidate_with_the_largest_scalarised_value():
    own = np.array([[1.0, 0.0], [1.0, 0.0], [0.5, 0.5]])
    cand = np.array([[[0.0, 2.0]] * 3, [[0.5, 0.5]] * 3])  # (J=2, 3, m)
    w_hat = np.array([[0.5, 0.5], [1.0, 0.0], [0.5, 0.5]])
    # row 0: scores own 0.5, [0, 2] 1.0, [.5, .5] 0.5 → [0, 2]
    # row 1: own 1.0, 0.0, 0.5 → own;  row 2: own 0.5, 1.0, 0.5 → [0, 2]
    out = envelope_values(own, cand, w_hat)
    np.testing.assert_array_equal(out, [[0.0, 2.0], [1.0, 0.0], [0.0, 2.0]])
    tie = envelope_values(np.array([[1.0, 0.0]]), np.array([[[0.0, 1.0]]]), np.array([[.5, .5]]))
    np.testing.assert_array_equal(tie, [[1.0, 0.0]])  # ties keep the own preference's value


def _trainer(seed=0):
    t = MOPPO("MO-Swimmer-v2", np.array([[0.5, 0.5]]), TINY, seed=seed, total_iterations=2,
              condition_dim=2, keep_next_obs=True)
    t.set_conditions(0, np.array([[0.9, 0.1], [0.2, 0.8]]))
    return t


def test_envelope_target_equals_a_hand_computed_one_step_return():
    t = _trainer()
    buf = t.collect_rollouts().buffer  # 16 steps
    assert buf.next_obs is not None and buf.next_obs.shape == (16, 1, 2, t.obs_dim)
    cands = np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]])
    cfg = t.cfg
    cfg_1 = type(cfg)(**{**cfg.__dict__, "gae_lambda": 0.0})  # λ = 0: the one-step target
    t.cfg = cfg_1
    _, ret, w_hat = envelope_targets(t, buf, cands)
    std = t.reward_scale[0]
    for step, copy in [(3, 0), (7, 1), (15, 1)]:
        s_next = buf.next_obs[step, 0, copy]
        w = t.conditions[0, copy]
        vals = [t.policy.value_np(np.concatenate([s_next, c])[None, None])[0, 0]
                for c in [w, *cands]]
        best = vals[int(np.argmax([(w * std) @ v for v in vals]))]
        expect = buf.rewards[step, 0, copy] + (
            0.0 if buf.terminated[step, 0, copy] else cfg.gamma * best)
        np.testing.assert_allclose(ret[step, 0, copy], expect, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(w_hat[0, copy], w * std)


def test_envelope_loss_mixes_scalar_and_vector_errors_by_beta():
    t = _trainer()
    K, N, d, m = 1, 32, t.policy.obs_dim, 2
    g = torch.Generator().manual_seed(3)
    obs = torch.randn(K, N, d, generator=g)
    actions = torch.randn(K, N, 2, generator=g)
    with torch.no_grad():
        old_lp = t.policy.log_prob(t.policy.mean(obs), actions)
        v = t.policy.value(obs)
    ret = v + torch.randn(K, N, m, generator=g) * 0.1  # inside the value clip: no clipping
    adv = torch.randn(K, N, generator=g)
    w_hat = torch.softmax(torch.randn(K, N, m, generator=g), -1)
    for beta in (0.0, 0.3, 1.0):
        t.policy.load_slot_state(0, t.policy.slot_state(0))  # unchanged parameters each time
        batch = TransitionBatch(obs, actions, old_lp, adv, ret, v.clone(),
                                {ENVELOPE_WEIGHT: w_hat})
        stats = ppo_update(t.policy, t.optimizer, t.cfg, 0.0, batch,
                           torch.Generator().manual_seed(0), envelope_beta=beta)
        vector = 0.5 * ((v - ret) ** 2).mean()
        scalar = 0.5 * (((v - ret) * w_hat).sum(-1) ** 2).mean()
        np.testing.assert_allclose(stats.value_loss[0], beta * scalar + (1 - beta) * vector,
                                   rtol=1e-5)


def test_conditioning_reaches_the_networks_and_the_evaluation():
    t = _trainer()
    x = np.zeros((1, 3, t.obs_dim))
    a = Conditioned(t.policy, np.array([[[1.0, 0.0]]])).mean_np(x)
    b = Conditioned(t.policy, np.array([[[0.0, 1.0]]])).mean_np(x)
    assert not np.allclose(a, b)  # the actor reads w
    with pytest.raises(ValueError, match="features"):
        Conditioned(t.policy, np.zeros((1, 1, 3))).mean_np(x)
    F1, _ = t.evaluate()
    t.set_eval_condition(0, np.array([1.0, 0.0]))
    F2, _ = t.evaluate()
    assert not np.allclose(F1, F2)
    t.step()  # the update reads the conditioned inputs
    assert t.policy.obs_dim == t.obs_dim + 2


def test_run_records_the_dm_weights_and_a_conditioned_front():
    dm = SimulatedDM(prefers_objective(1))
    r = MORLAdaptation().run("MMSD-v1", Budget(512 * 3), 0, dm,
                             {"moppo": {"torch_threads": 1, "num_minibatches": 4,
                                        "update_epochs": 1}}, progress=False)
    assert r.status == "ok" and r.train_env_steps == 512 * 3 and len(r.points) == 3
    np.testing.assert_allclose(r.points[0].weight, [0.05 / 1.1, 1 / 1.1, 0.05 / 1.1])
    assert len(r.extra["final_front"]) == 21
    with pytest.raises(ValueError, match="smaller than one rollout"):
        MORLAdaptation().run("MMSD-v1", Budget(100), 0, dm, progress=False)
    with pytest.raises(TypeError, match="unknown"):
        MORLAdaptation().run("MMSD-v1", Budget(1000), 0, dm, {"envelope": 1}, progress=False)
