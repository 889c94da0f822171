"""The MOPPO population: cloning, save/load, the evaluation protocol, determinism, bad input."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
import torch

from pbmorl.core.moppo import MOPPO, MOPPOConfig, MOPPODivergedError, config_from_dict
from pbmorl.core.weights import das_dennis

SMALL = MOPPOConfig(num_envs=2, num_steps=32, num_minibatches=4, update_epochs=2,
                    torch_threads=1)


def make(task="MO-Hopper-v2", K=3, seed=0, **kw):
    m = 3 if task in ("MO-Hopper-v3", "MMSD-v1") else 2
    return MOPPO(task, das_dennis(m, 5)[:K], SMALL, seed=seed, total_iterations=4, **kw)


def test_clone_copies_policy_normalisers_optimizer_and_weight():
    p = make()
    p.step()
    p.clone(0, 2)
    one = np.random.default_rng(0).normal(size=(1, 4, p.obs_dim)).astype(np.float32)
    obs = np.repeat(one, 3, axis=0)
    out = p.policy.mean_np(obs)
    np.testing.assert_array_equal(out[2], out[0])
    np.testing.assert_array_equal(p.obs_norm.rms.mean[2], p.obs_norm.rms.mean[0])
    np.testing.assert_array_equal(p.ret_norm.rms.var[2], p.ret_norm.rms.var[0])
    assert p.optimizer.steps[2] == p.optimizer.steps[0] > 0
    for m_ in p.optimizer.exp_avg:
        np.testing.assert_array_equal(m_[2].numpy(), m_[0].numpy())
    np.testing.assert_array_equal(p.weights[2], p.weights[0])
    assert not np.array_equal(out[1], out[0])


def test_clone_then_identical_training_data_gives_identical_updates():
    """Two slots holding the same state and fed the same batch end in the same state."""
    from pbmorl.core.moppo.update import TransitionBatch, ppo_update
    p = make(K=2)
    p.step()
    p.clone(0, 1)
    N = SMALL.batch_size
    rng = np.random.default_rng(3)
    one = [rng.normal(size=(1, N, d)).astype(np.float32) for d in (p.obs_dim, 3)]
    obs = torch.as_tensor(np.repeat(one[0], 2, 0))
    act = torch.as_tensor(np.repeat(one[1], 2, 0))
    with torch.no_grad():
        lp = p.policy.log_prob(p.policy.mean(obs), act)
        v = p.policy.value(obs)
    adv = torch.as_tensor(np.repeat(rng.normal(size=(1, N)), 2, 0), dtype=torch.float32)
    ret = v + 0.1
    # both slots draw the same minibatch permutation
    g = torch.Generator().manual_seed(0)
    orig = torch.rand

    def rand_same(*shape, generator=None, **kw):
        x = orig(1, *shape[1:], generator=generator, **kw)
        return x.expand(*shape).clone()

    torch.rand = rand_same
    try:
        ppo_update(p.policy, p.optimizer, p.cfg, 1e-3, TransitionBatch(obs, act, lp, adv, ret, v),
                   g)
    finally:
        torch.rand = orig
    flat = p.policy.flat.detach().numpy()
    np.testing.assert_allclose(flat[1], flat[0], rtol=0, atol=1e-6)


def test_save_load_round_trip(tmp_path):
    p = make()
    p.step()
    path = tmp_path / "slot1.npz"
    p.save_slot(1, path)
    q = make(seed=5)
    meta = q.load_slot(0, path)
    assert meta["task_id"] == "MO-Hopper-v2" and meta["format"] == "pbmorl-policy-v1"
    one = np.random.default_rng(0).normal(size=(1, 4, p.obs_dim)).astype(np.float32)
    obs = np.repeat(one, 3, axis=0)
    np.testing.assert_array_equal(q.policy.mean_np(obs)[0], p.policy.mean_np(obs)[1])
    np.testing.assert_array_equal(q.obs_norm.rms.mean[0], p.obs_norm.rms.mean[1])
    np.testing.assert_array_equal(q.weights[0], p.weights[1])
    np.load(path, allow_pickle=False).close()  # loadable without pickle
    other = MOPPO("MO-Walker2d-v2", das_dennis(2, 5)[:1], SMALL, total_iterations=1)
    with pytest.raises(ValueError, match="task_id"):
        other.load_slot(0, path)


def test_evaluation_protocol_matches_a_manual_rollout():
    """Deterministic mean action, the slot's own normaliser, undiscounted raw objectives."""
    p = make("MO-Walker2d-v2", K=2)
    p.step()
    F, steps = p.evaluate()
    for k in range(2):
        env = gymnasium.make("MO-Walker2d-v2")
        obs, _ = env.reset(seed=0)
        total, n = np.zeros(2), 0
        mean, var = p.obs_norm.rms.mean[k], p.obs_norm.rms.var[k]
        while True:
            z = np.clip((obs - mean) / np.sqrt(var + 1e-8), -10, 10)
            x = np.zeros((2, 1, p.obs_dim), dtype=np.float32)
            x[k, 0] = z
            a = p.policy.mean_np(x)[k, 0]
            obs, r, term, trunc, _ = env.step(a)
            total += r
            n += 1
            if term or trunc:
                break
        np.testing.assert_allclose(F[k], total, rtol=1e-9)
    F2, steps2 = p.evaluate()
    np.testing.assert_array_equal(F, F2)
    assert steps == steps2 > 0


def test_same_seed_same_result_different_seed_differs():
    a, b, c = make(seed=1), make(seed=1), make(seed=2)
    ra, rb, rc = a.step(), b.step(), c.step()
    np.testing.assert_array_equal(ra.objectives, rb.objectives)
    np.testing.assert_array_equal(a.policy.flat.detach().numpy(), b.policy.flat.detach().numpy())
    assert not np.array_equal(ra.objectives, rc.objectives)


def test_learning_rate_decays_linearly():
    p = make()
    lrs = []
    for _ in range(4):
        lrs.append(p.learning_rate())
        p.train_iteration()
    np.testing.assert_allclose(lrs, [3e-4, 2.25e-4, 1.5e-4, 0.75e-4])


def test_nan_loss_names_task_and_iteration():
    p = make()
    p.step()
    lo, hi = p.policy.offsets["c_w3"]
    with torch.no_grad():
        p.policy.flat[1, lo:hi] = float("nan")  # the critic: actions stay finite, the loss not
    with pytest.raises(MOPPODivergedError, match=r"MO-Hopper-v2: .*slot\(s\) \[1\] at iteration 1"):
        p.train_iteration()


def test_nan_policy_output_names_task_and_iteration():
    p = make()
    with torch.no_grad():
        p.policy.flat[2, :5] = float("nan")
    with pytest.raises(MOPPODivergedError,
                       match=r"non-finite actions in slot\(s\) \[2\] at iteration 0"):
        p.train_iteration()


def test_bad_config_and_weights():
    with pytest.raises(TypeError, match="unknown MOPPOConfig field.*num_step"):
        config_from_dict(MOPPOConfig, {"num_step": 3})
    with pytest.raises(ValueError, match="not divisible"):
        MOPPOConfig(num_envs=3, num_steps=5, num_minibatches=4).resolve("MO-Swimmer-v2")
    with pytest.raises(ValueError, match="num_envs"):
        MOPPOConfig(num_envs=0).resolve("MO-Swimmer-v2")
    for bad in ([[0.7, 0.7]], [[-0.5, 1.5]], [[1.0, 0.0, 0.0]]):
        with pytest.raises(ValueError, match="weights"):
            MOPPO("MO-Swimmer-v2", np.array(bad), SMALL)


def test_humanoid_defaults_follow_pgmorl():
    cfg = MOPPOConfig().resolve("MO-Humanoid-v2")
    assert (cfg.num_envs, cfg.num_steps, cfg.gamma, cfg.eval_episodes) == (8, 2048, 0.99, 6)
    cfg = MOPPOConfig().resolve("MO-Ant-v2")
    assert (cfg.num_envs, cfg.batch_size, cfg.gamma, cfg.clip_coef) == (4, 8192, 0.995, 0.2)
    assert MOPPOConfig().resolve("MMSD-v1").clip_coef == 0.15
