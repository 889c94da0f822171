"""PD-MORL-lite: the twin-critic target, the angle term, preference conditioning, the key-solution
interpolator, partitioned sampling, and end-to-end runs on every MuJoCo task."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from torch import nn

import envs
from baselines.pdmorl import (
    PDMORL,
    Agent,
    PDMORLConfig,
    PreferenceInterpolator,
    angle_deg,
    sample_in_cell,
    twin_target,
)
from pbmorl.core.interface import Budget, RunResult
from pbmorl.core.weights import das_dennis

TINY = {"batch_size": 32, "hidden": 32, "learning_starts": 0, "prerun_share": 0.5,
        "eval_every": 10**6, "torch_threads": 1}


def test_twin_target_picks_the_critic_with_smaller_scalarised_value():
    q1 = torch.tensor([[1.0, 0.0], [0.0, 2.0]])
    q2 = torch.tensor([[0.0, 1.0], [3.0, 0.0]])
    w = torch.tensor([[0.8, 0.2], [0.5, 0.5]])
    # wᵀq1 = (0.8, 1.0), wᵀq2 = (0.2, 1.5): sample 0 takes q2, sample 1 takes q1 (whole vectors,
    # not the element-wise minimum, which would be all zeros)
    expected = torch.tensor([[0.0, 1.0], [0.0, 2.0]])
    assert torch.equal(twin_target(q1, q2, w), expected)


class _FixedCritic(nn.Module):
    def __init__(self, q1: torch.Tensor, q2: torch.Tensor) -> None:
        super().__init__()
        self.a, self.b = q1, q2

    def forward(self, s, a, w):
        return self.a, self.b


def test_td_target_masks_only_terminated_steps(monkeypatch):
    cfg = PDMORLConfig(hidden=8, gamma=0.9, torch_threads=1)
    agent = Agent(3, 2, -np.ones(1), np.ones(1), cfg, seed=0)
    agent.critic_t = _FixedCritic(torch.tensor([[1.0, 0.0], [2.0, 2.0]]),
                                  torch.tensor([[0.0, 1.0], [1.0, 1.0]]))
    seen = []
    real = torch.nn.functional.smooth_l1_loss

    def spy(q, y):
        seen.append(y.clone())
        return real(q, y)

    monkeypatch.setattr(torch.nn.functional, "smooth_l1_loss", spy)
    r = torch.tensor([[1.0, -1.0], [0.5, 0.5]])
    w = torch.tensor([[0.8, 0.2], [0.5, 0.5]])
    term = torch.tensor([0.0, 1.0])  # copy 0 truncated or mid-episode (bootstraps), 1 terminated
    agent.update(torch.zeros(2, 3), torch.zeros(2, 1), r, torch.zeros(2, 3), term, w, None)
    # sample 0: wᵀQ1' = 0.8 > wᵀQ2' = 0.2 → Q2' = (0, 1): y = (1, -1) + 0.9·(0, 1)
    expected = torch.tensor([[1.0, -0.1], [0.5, 0.5]])
    torch.testing.assert_close(seen[0], expected)


def test_angle_term_in_degrees_and_minimising_it_aligns_q():
    w_t = torch.tensor([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.6, 0.8]])
    q = torch.tensor([[1.0, 1.0], [2.0, 0.0], [-1.0, 1.0], [3.0, 4.0]])
    expected = torch.tensor([45.0, math.degrees(math.acos(0.9999)), 90.0,
                             math.degrees(math.acos(0.9999))])
    torch.testing.assert_close(angle_deg(w_t, q), expected, atol=1e-3, rtol=0)

    target = torch.tensor([[0.6, 0.8], [0.8, 0.6], [0.5, 0.5]])
    target = target / target.norm(dim=1, keepdim=True)
    qp = nn.Parameter(torch.tensor([[1.0, 0.2], [0.3, 1.0], [2.0, 0.1]]))

    def cos() -> torch.Tensor:
        return torch.nn.functional.cosine_similarity(target, qp.detach(), dim=-1)

    before = cos()
    opt = torch.optim.SGD([qp], lr=0.01)
    for _ in range(100):
        opt.zero_grad()
        angle_deg(target, qp).mean().backward()
        opt.step()
    after = cos()
    assert (after > before + 0.05).all() and (after > 0.99).all()


def test_critic_and_actor_are_conditioned_on_the_preference():
    """A one-state bandit, r(a) = (a, −a²), γ = 0.5, never terminating: π(w) maximises
    w1·a − w2·a², so Q(s, 0, w) = γ/(1 − γ)·r(π(w)) depends on w through the actor alone:
    ≈ (1, −1) for w = (0.9, 0.1) (π = 1, clipped) and ≈ (0.06, 0) for w = (0.1, 0.9)."""
    cfg = PDMORLConfig(hidden=64, lr=1e-3, gamma=0.5, tau=0.05, policy_freq=1,
                       policy_noise=0.05, torch_threads=1)
    torch.set_num_threads(1)
    agent = Agent(2, 2, -np.ones(1), np.ones(1), cfg, seed=3)
    # at initialisation, changing only w changes Q and the gradient reaches the w input
    w_in = torch.tensor([[0.9, 0.1], [0.1, 0.9]], requires_grad=True)
    q1, _ = agent.critic(torch.zeros(2, 2), torch.zeros(2, 1), w_in)
    assert not torch.allclose(q1[0], q1[1])
    q1.sum().backward()
    assert w_in.grad is not None and w_in.grad.abs().sum() > 0

    gen = torch.Generator().manual_seed(0)
    n = 64
    for _ in range(600):
        a = torch.rand(n, 1, generator=gen) * 2 - 1
        w1 = torch.rand(n, 1, generator=gen)  # uniform on the 2-simplex
        w = torch.cat([w1, 1 - w1], dim=1)
        r = torch.cat([a, -(a**2)], dim=1)
        s = torch.zeros(n, 2)
        agent.update(s, a, r, s, torch.zeros(n), w, None)
    w_a, w_b = torch.tensor([[0.9, 0.1]]), torch.tensor([[0.1, 0.9]])
    s0, a0 = torch.zeros(1, 2), torch.zeros(1, 1)
    with torch.no_grad():
        pi_a, pi_b = agent.actor(s0, w_a).item(), agent.actor(s0, w_b).item()
        qa, qb = agent.critic(s0, a0, w_a)[0][0], agent.critic(s0, a0, w_b)[0][0]
    assert pi_a > 0.8 and abs(pi_b - 0.1 / 1.8) < 0.2
    assert qa[0] > qb[0] + 0.5 and qa[1] < qb[1] - 0.5


@pytest.mark.parametrize("m", [2, 3])
def test_interpolator_reproduces_keys_and_gives_unit_directions(m):
    key_w = das_dennis(m, 5)
    scale = np.array([10.0, 3.0, 1.0])[:m]
    key_f = key_w * scale + 0.5  # positive objective vectors
    interp = PreferenceInterpolator(key_w, key_f)
    np.testing.assert_allclose(interp(key_w), key_f / np.linalg.norm(key_f, axis=1,
                                                                      keepdims=True), atol=1e-6)
    w = np.random.default_rng(0).dirichlet(np.ones(m), size=200)
    out = interp(w)
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-9)
    assert (out >= 0).all()
    if m == 2:  # between two neighbouring keys the direction's angle lies between theirs
        keys = np.arctan2(key_f[:, 1], key_f[:, 0])
        mid = (key_w[:-1] + key_w[1:]) / 2
        ang = np.arctan2(*interp(mid)[:, ::-1].T)
        lo, hi = np.minimum(keys[:-1], keys[1:]), np.maximum(keys[:-1], keys[1:])
        assert ((ang > lo) & (ang < hi)).all()


def test_interpolator_falls_back_to_w_where_objectives_are_not_positive():
    key_w = das_dennis(2, 5)
    key_f = np.tile([-1.0, -2.0], (len(key_w), 1))
    out = PreferenceInterpolator(key_w, key_f)(key_w)
    np.testing.assert_allclose(out, key_w / np.linalg.norm(key_w, axis=1, keepdims=True),
                               atol=1e-9)


def test_partition_sampling_stays_in_its_voronoi_cell():
    centres = das_dennis(3, 5)
    rng = np.random.default_rng(1)
    for cell in (0, 7, len(centres) - 1):  # a vertex, an inner point, another vertex
        w = np.array([sample_in_cell(centres, cell, rng) for _ in range(50)])
        np.testing.assert_allclose(w.sum(axis=1), 1.0)
        dist = np.linalg.norm(w[:, None] - centres[None], axis=2)
        assert (dist.argmin(axis=1) == cell).all()
        assert len(np.unique(w.round(6), axis=0)) == 50  # spread, not the centre only


@pytest.mark.parametrize("task", envs.MUJOCO_TASK_IDS)
def test_smoke_run_on_every_mujoco_task(task):
    spec = envs.task_spec(task)
    P = 6 if spec.n_obj == 2 else 21
    budget = Budget(P * 12 + 5)  # not a multiple of the 6 or 21 copies
    r = PDMORL().run(task, budget, seed=0, config=TINY, progress=False)
    assert r.status == "ok"
    assert r.train_env_steps == 12 * P  # 12 batched steps of P copies
    assert r.extra["prerun_env_steps"] == round(0.5 * budget.env_steps / P) * P
    assert len(r.extra["key_objectives"]) == P
    assert len(r.points) == 2 * P  # after the pre-run and at the end
    assert r.eval_env_steps > 0 and len(r.ep_objectives) >= 1
    assert r.extra["updates"] == int(12 * P * 0.25)
    assert RunResult.from_json(r.to_json()).to_json() == r.to_json()


def test_same_seed_same_result():
    cfg = {**TINY, "eval_every": 60, "learning_starts": 30}
    a = PDMORL().run("MO-Swimmer-v2", Budget(240), seed=5, config=cfg, progress=False)
    b = PDMORL().run("MO-Swimmer-v2", Budget(240), seed=5, config=cfg, progress=False)
    assert len(a.points) > 12
    assert np.array_equal(a.ep_objectives, b.ep_objectives)
    assert [p.objectives for p in a.points] == [p.objectives for p in b.points]


def test_bad_input_errors():
    with pytest.raises(ValueError, match="MuJoCo tasks only"):
        PDMORL().run("MMSD-v1", Budget(10_000), seed=0, config=TINY, progress=False)
    with pytest.raises(ValueError, match="pre-run"):
        PDMORL().run("MO-Swimmer-v2", Budget(6), seed=0, config=TINY, progress=False)
    with pytest.raises(TypeError, match="unknown PDMORLConfig field"):
        PDMORL().run("MO-Swimmer-v2", Budget(600), seed=0, config={"hiden": 8},
                     progress=False)
    with pytest.raises(ValueError, match="prerun_share"):
        PDMORLConfig.coerce({"prerun_share": 1.0})
    with pytest.raises(ValueError, match="batch_size"):
        PDMORLConfig.coerce({"batch_size": 0})
