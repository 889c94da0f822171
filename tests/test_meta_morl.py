"""META-MORL (Reptile): the one-network start, the meta-update, the budget under both protocols
and adaptation to the decision maker's preference."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import baselines.meta_morl as meta_morl
from baselines.meta_morl import METAMORL, _broadcast, _initial_state, _meta_state
from pbmorl.core.decision import SimulatedDM, a_priori_weights, prefers_objective
from pbmorl.core.interface import Budget
from pbmorl.core.moppo import MOPPO, MOPPOConfig
from pbmorl.core.weights import das_dennis

FAST = {"moppo": {"torch_threads": 1, "num_minibatches": 4, "update_epochs": 4}}
SMALL = MOPPOConfig(num_envs=2, num_steps=64, num_minibatches=4, update_epochs=1,
                    torch_threads=1)


def test_meta_state_is_the_slot_mean_and_broadcast_copies_it():
    cfg = MOPPOConfig(num_envs=2, num_steps=32, num_minibatches=4, torch_threads=1)
    t = MOPPO("MO-Swimmer-v2", das_dennis(2, 5)[:3], cfg, total_iterations=2)
    t.step()
    flat = t.policy.flat.detach().double().numpy()
    state = _meta_state(t)
    mean_flat = np.concatenate([state[f"policy/{n}"].reshape(-1) for n in t.policy.offsets])
    np.testing.assert_allclose(mean_flat, flat.mean(axis=0))
    np.testing.assert_allclose(state["obs_rms/mean"], t.obs_norm.rms.mean.mean(axis=0))
    _broadcast(t, state)
    out = t.policy.flat.detach().double().numpy()
    np.testing.assert_allclose(out, np.tile(mean_flat, (3, 1)), rtol=1e-6)
    assert (t.optimizer.steps == 0).all()
    assert torch.equal(t.optimizer.exp_avg[0], torch.zeros_like(t.optimizer.exp_avg[0]))


def test_the_first_meta_step_starts_from_one_network():
    task, seed = "MO-HalfCheetah-v2", 3
    t = MOPPO(task, das_dennis(2, 5), SMALL, seed=seed)
    ref = MOPPO(task, np.array([[0.5, 0.5]]), SMALL, seed=seed)  # the same seed's slot 0
    one = ref.policy.flat.detach().double().numpy()[0]
    assert not np.allclose(t.policy.flat.detach().double().numpy().mean(axis=0), one)
    _broadcast(t, _initial_state(t))
    np.testing.assert_array_equal(t.policy.flat.detach().double().numpy(),
                                  np.tile(one, (t.K, 1)))
    np.testing.assert_array_equal(t.obs_norm.rms.mean, np.tile(ref.obs_norm.rms.mean, (t.K, 1)))
    # evaluated before any training: every slot scores what that network scores on its own
    F, _ = t.evaluate()
    F_ref, _ = ref.evaluate()
    np.testing.assert_allclose(F, np.tile(F_ref[0], (t.K, 1)))
    assert F_ref[0, 1] < 0.9 * 5.0 * 500  # not a near-zero-action network at the energy ceiling


def test_the_run_starts_meta_training_from_one_network(monkeypatch):
    task, seed = "MO-HalfCheetah-v2", 3
    first: list[dict] = []
    broadcast = meta_morl._broadcast

    def spy(trainer, state):
        if not first:
            first.append({key: value.copy() for key, value in state.items()})
        broadcast(trainer, state)

    monkeypatch.setattr(meta_morl, "_broadcast", spy)
    moppo = {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 1,
             "torch_threads": 1}
    r = METAMORL().run(task, Budget(128 * 7), seed, SimulatedDM(prefers_objective(0)),
                       {"moppo": moppo, "meta_share": 6 / 7 + 1e-9}, progress=False)
    assert r.extra["meta_steps"] == 1
    ref = MOPPO(task, np.array([[0.5, 0.5]]), SMALL, seed=seed).snapshot(0)
    for key, value in first[0].items():
        np.testing.assert_array_equal(value, np.asarray(ref[key], dtype=np.float64), err_msg=key)


def _phase_steps(r):
    """(meta-training, fine-tuning) train env steps of a run, from its recorded points."""
    meta_iters = r.extra["meta_steps"] * 1  # inner_iterations = 1
    meta = max(p.env_steps for p in r.points if p.iteration < meta_iters)
    return meta, r.train_env_steps - meta


@pytest.mark.parametrize("per_task", [True, False])
def test_budget_under_each_protocol(per_task):
    B, K, share, batch = 640, 2, 0.7, 128
    moppo = {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 1,
             "torch_threads": 1}
    budget = Budget(B, per_task=per_task)
    r = METAMORL().run("MO-Swimmer-v2", budget, 0, SimulatedDM(prefers_objective(0)),
                       {"moppo": moppo, "meta_tasks": K, "meta_share": share}, progress=False)
    meta, fine = _phase_steps(r)
    assert meta == r.extra["meta_steps"] * K * batch
    assert fine == r.extra["fine_tuning_iterations"] * batch
    if per_task:  # each meta-task charged share·B, the fine-tuned policy (1 − share)·B
        assert 0 <= K * share * B - meta < K * batch  # within one meta-step
        assert abs(fine - (1 - share) * B) <= batch  # within one iteration
        assert budget.total(K) == K * B
    else:  # one total for everything
        assert 0 <= share * B - meta < K * batch
        assert B - batch < r.train_env_steps <= B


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
    with pytest.raises(ValueError, match="smaller than one rollout .one meta-step"):
        METAMORL().run("MMSD-v1", Budget(1000), seed=0, decision_maker=dm, progress=False)
    # per task: one meta-step fits, and its 10,752 steps leave 1000 − 512 for fine-tuning
    with pytest.raises(ValueError, match="one fine-tuning iteration: 512 steps.* 512 steps spent"):
        METAMORL().run("MMSD-v1", Budget(1000, per_task=True), seed=0, decision_maker=dm,
                       progress=False)
    with pytest.raises(ValueError, match="meta_share"):
        METAMORL().run("MMSD-v1", Budget(10**6), seed=0, decision_maker=dm,
                       config={"meta_share": 1.0}, progress=False)
