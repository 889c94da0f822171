"""MOPPO's parts against hand computations and against torch's own implementations."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pbmorl.core.moppo.gae import gae, scalarize_advantages, tchebycheff_weights
from pbmorl.core.moppo.normalize import ObsNormalizer, ReturnNormalizer, RunningMeanStd
from pbmorl.core.moppo.optim import BatchedAdam, clip_grad_norm_per_slot
from pbmorl.core.moppo.policy import PolicyPopulation


def test_gae_hand_computed():
    """T = 4, one copy, one objective; truncation at t = 1, termination at t = 3."""
    g, lam = 0.9, 0.5
    r = np.array([1.0, 2.0, 3.0, 4.0])
    v = np.array([0.5, 1.0, 1.5, 2.0])
    nv = np.array([1.0, 7.0, 2.0, 9.0])  # V(s'_t): t=1 is the truncated episode's final state
    term = np.array([False, False, False, True])
    done = np.array([False, True, False, True])
    d = r + g * np.array([1, 1, 1, 0]) * nv - v  # δ: 1.4, 7.3, 3.3, 2.0
    a3 = d[3]
    a2 = d[2] + g * lam * a3
    a1 = d[1]  # episode ended at 1: no carry from t = 2
    a0 = d[0] + g * lam * a1
    adv, ret = gae(r[:, None, None], v[:, None, None], nv[:, None, None], term[:, None],
                   done[:, None], g, lam)
    np.testing.assert_allclose(adv[:, 0, 0], [a0, a1, a2, a3])
    np.testing.assert_allclose(ret[:, 0, 0], [a0 + 0.5, a1 + 1.0, a2 + 1.5, a3 + 2.0])


def test_gae_is_per_objective():
    rng = np.random.default_rng(0)
    r, v, nv = (rng.normal(size=(6, 2, 3, 2)) for _ in range(3))
    term = rng.random((6, 2, 3)) < 0.2
    done = term | (rng.random((6, 2, 3)) < 0.2)
    adv, _ = gae(r, v, nv, term, done, 0.99, 0.95)
    for j in range(2):
        single, _ = gae(r[..., j:j + 1], v[..., j:j + 1], nv[..., j:j + 1], term, done, 0.99, 0.95)
        np.testing.assert_allclose(adv[..., j], single[..., 0])


def test_scalarize_weighted_sum_then_standardise():
    adv = np.zeros((2, 1, 2, 2))
    adv[..., 0] = [[[1.0, 2.0]], [[3.0, 4.0]]]
    adv[..., 1] = [[[4.0, 3.0]], [[2.0, 1.0]]]
    std = np.array([[2.0, 10.0]])
    w = np.array([[0.25, 0.75]])
    out = scalarize_advantages(adv, std, w)
    raw = 0.25 * 2.0 * adv[..., 0] + 0.75 * 10.0 * adv[..., 1]
    np.testing.assert_allclose(out, (raw - raw.mean()) / (raw.std() + 1e-5))


def test_tchebycheff_weights_pick_the_worst_weighted_objective():
    w = np.array([[0.5, 0.5], [0.9, 0.1]])
    J = np.array([[100.0, 300.0], [100.0, 300.0]])
    eff = tchebycheff_weights(w, J, temperature=1e-3)
    # slot 0: w·J = (50, 150) → objective 0 is the minimum; slot 1: (90, 30) → objective 1
    np.testing.assert_allclose(eff, [[1, 0], [0, 1]], atol=1e-9)
    # a high temperature makes the softmin uniform: back to the weighted-sum weights
    np.testing.assert_allclose(tchebycheff_weights(w, J, temperature=100.0), w, atol=0.01)


def test_running_mean_std_matches_numpy():
    rng = np.random.default_rng(1)
    data = rng.normal(3.0, 2.0, size=(2, 50, 4))
    rms = RunningMeanStd(2, 3)
    for t in range(50):
        rms.update(data[:, t:t + 1, :3])
    np.testing.assert_allclose(rms.mean, data[:, :, :3].mean(axis=1), rtol=1e-5)
    np.testing.assert_allclose(rms.var, data[:, :, :3].var(axis=1), rtol=1e-4)


def test_obs_normalizer_clips_and_return_normalizer_by_hand():
    norm = ObsNormalizer(1, 2, clip=10.0)
    norm.rms.mean[:] = [1.0, 0.0]
    norm.rms.var[:] = [4.0, 1e-12]
    z = norm.normalize(np.array([[[5.0, 1.0]]]))
    np.testing.assert_allclose(z, [[[2.0, 10.0]]], rtol=1e-6)

    rn = ReturnNormalizer(1, 1, 1, gamma=0.5)
    seen = []
    for t, r in enumerate([2.0, 2.0, 2.0]):
        out = rn(np.array([[[r]]]), np.array([[t == 1]]))
        seen.append(out[0, 0, 0])
    # running returns: 2, 3 (then reset), 2; the variance after each update scales the reward
    rms = RunningMeanStd(1, 1)
    expect = []
    for ret in (2.0, 3.0, 2.0):
        rms.update(np.array([[[ret]]]))
        expect.append(2.0 / np.sqrt(rms.var[0, 0] + 1e-8))
    np.testing.assert_allclose(seen, np.clip(expect, -10, 10))


@pytest.fixture
def pop():
    return PolicyPopulation(3, 5, 2, 2, 16, torch.Generator().manual_seed(0))


def test_orthogonal_init_and_zero_log_std(pop):
    w1 = pop.numpy_view("a_w1")[1].astype(np.float64)  # (5, 16): orthonormal rows × √2
    np.testing.assert_allclose(w1 @ w1.T, 2.0 * np.eye(5), atol=1e-5)
    w3 = pop.numpy_view("a_w3")[0].astype(np.float64)  # (16, 2): orthonormal columns, gain 1
    np.testing.assert_allclose(w3.T @ w3, np.eye(2), atol=1e-5)
    assert (pop.numpy_view("log_std") == 0).all() and (pop.numpy_view("c_b1") == 0).all()
    assert not np.allclose(pop.numpy_view("a_w1")[0], pop.numpy_view("a_w1")[1])


def test_numpy_and_torch_forwards_agree(pop):
    obs = np.random.default_rng(0).normal(size=(3, 7, 5)).astype(np.float32)
    t = torch.as_tensor(obs)
    with torch.no_grad():
        np.testing.assert_allclose(pop.mean_np(obs), pop.mean(t).numpy(), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(pop.value_np(obs), pop.value(t).numpy(), rtol=1e-5, atol=1e-6)
        with torch.no_grad():
            pop.flat[:, pop.offsets["log_std"][0]] = 0.3
        a, logp, _ = pop.act_np(obs, np.random.default_rng(1))
        ref = pop.log_prob(pop.mean(t), torch.as_tensor(a)).numpy()
        np.testing.assert_allclose(logp, ref, rtol=1e-5, atol=1e-5)
        # the Gaussian log density written out
        mean, std = pop.mean_np(obs), np.exp(pop.numpy_view("log_std"))
        manual = (-0.5 * ((a - mean) / std) ** 2 - np.log(std) - 0.5 * np.log(2 * np.pi)).sum(-1)
        np.testing.assert_allclose(logp, manual, rtol=1e-4, atol=1e-4)


def test_batched_adam_equals_torch_adam_per_slot():
    torch.manual_seed(0)
    target = torch.randn(2, 4, dtype=torch.float64)
    p = torch.nn.Parameter(torch.randn(2, 4, dtype=torch.float64))
    refs = [torch.nn.Parameter(p.detach()[k].clone()) for k in range(2)]
    opt = BatchedAdam([p], eps=1e-5)
    ref_opts = [torch.optim.Adam([r], lr=0.01, eps=1e-5) for r in refs]
    opt.steps[1] = 0
    for _ in range(5):
        opt.zero_grad()
        ((p - target) ** 3).sum().backward()
        opt.step(lr=0.01)
        for k in range(2):
            ref_opts[k].zero_grad()
            ((refs[k] - target[k]) ** 3).sum().backward()
            ref_opts[k].step()
    for k in range(2):
        np.testing.assert_allclose(p.detach()[k].numpy(), refs[k].detach().numpy(), rtol=1e-12)


def test_grad_clip_per_slot_equals_torch_clip():
    g = torch.tensor([[3.0, 4.0], [0.3, 0.4]], dtype=torch.float64)
    p = torch.nn.Parameter(torch.zeros(2, 2, dtype=torch.float64))
    p.grad = g.clone()
    norms = clip_grad_norm_per_slot([p], max_norm=0.5)
    np.testing.assert_allclose(norms.numpy(), [5.0, 0.5])
    for k in range(2):
        q = torch.nn.Parameter(torch.zeros(2, dtype=torch.float64))
        q.grad = g[k].clone()
        torch.nn.utils.clip_grad_norm_([q], 0.5)
        np.testing.assert_allclose(p.grad[k].numpy(), q.grad.numpy(), rtol=1e-5)
