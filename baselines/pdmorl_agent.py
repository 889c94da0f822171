"""PD-MORL-lite's learner (:mod:`baselines.pdmorl`): the preference-conditioned actor, the twin
vector critics and one MO-TD3 update with the angle terms; the module docstring of
:mod:`baselines.pdmorl` gives the losses."""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

__all__ = ["AgentConfig", "Actor", "TwinCritic", "Agent", "angle_deg", "twin_target"]


class AgentConfig(Protocol):
    """The learner's part of :class:`baselines.pdmorl.PDMORLConfig` (read here by this shape, so
    this module does not import :mod:`baselines.pdmorl`, which imports it)."""

    hidden: int
    gamma: float
    lr: float
    tau: float
    policy_freq: int
    policy_noise: float
    noise_clip: float
    actor_angle_weight: float
    critic_angle_weight: float


def twin_target(q1: torch.Tensor, q2: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """Per sample, the vector (B, m) of the twin critic with the smaller wᵀQ (ties: Q1)."""
    pick2 = (w * q2).sum(-1, keepdim=True) < (w * q1).sum(-1, keepdim=True)
    return torch.where(pick2, q2, q1)


def angle_deg(w_tilde: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
    """(B,) acos(clamp(cos(w̃, Q), 0, 0.9999)) in degrees, for w̃, Q (B, m)."""
    cos = F.cosine_similarity(w_tilde, q, dim=-1)
    return torch.rad2deg(torch.acos(torch.clamp(cos, 0.0, 0.9999)))


def _mlp(n_in: int, hidden: int, n_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden),
                         nn.ReLU(), nn.Linear(hidden, n_out))


class Actor(nn.Module):
    """π(s, w): (B, d), (B, m) → (B, act_dim) within [low, high]."""

    def __init__(self, d: int, m: int, act: int, hidden: int, low: np.ndarray,
                 high: np.ndarray) -> None:
        super().__init__()
        self.net = _mlp(d + m, hidden, act)
        self.register_buffer("mid", torch.as_tensor((high + low) / 2, dtype=torch.float32))
        self.register_buffer("span", torch.as_tensor((high - low) / 2, dtype=torch.float32))

    def forward(self, s: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        return self.mid + self.span * torch.tanh(self.net(torch.cat([s, w], -1)))


class TwinCritic(nn.Module):
    """Q1, Q2(s, a, w): (B, d), (B, act), (B, m) → two (B, m)."""

    def __init__(self, d: int, m: int, act: int, hidden: int) -> None:
        super().__init__()
        self.q1, self.q2 = _mlp(d + act + m, hidden, m), _mlp(d + act + m, hidden, m)

    def forward(self, s: torch.Tensor, a: torch.Tensor, w: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        x = torch.cat([s, a, w], -1)
        return self.q1(x), self.q2(x)


class Agent:
    """The MO-TD3 learner: networks, targets, optimisers and one gradient update."""

    def __init__(self, d: int, m: int, low: np.ndarray, high: np.ndarray, cfg: AgentConfig,
                 seed: int) -> None:
        self.cfg, self.m = cfg, m
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.actor = Actor(d, m, len(low), cfg.hidden, low, high)
            self.critic = TwinCritic(d, m, len(low), cfg.hidden)
        self.actor_t = Actor(d, m, len(low), cfg.hidden, low, high)
        self.critic_t = TwinCritic(d, m, len(low), cfg.hidden)
        self.actor_t.load_state_dict(self.actor.state_dict())
        self.critic_t.load_state_dict(self.critic.state_dict())
        self.opt_a = torch.optim.Adam(self.actor.parameters(), lr=cfg.lr, fused=True)
        self.opt_c = torch.optim.Adam(self.critic.parameters(), lr=cfg.lr, fused=True)
        self.gen = torch.Generator().manual_seed(seed + 1)
        self.low = torch.as_tensor(low, dtype=torch.float32)
        self.high = torch.as_tensor(high, dtype=torch.float32)
        self.updates = 0

    def update(self, s: torch.Tensor, a: torch.Tensor, r: torch.Tensor, s2: torch.Tensor,
               term: torch.Tensor, w: torch.Tensor, w_tilde: torch.Tensor | None
               ) -> tuple[float, float | None]:
        """One critic step (and, every ``policy_freq``, an actor step and target update) on a
        minibatch: s, s2 (B, d) normalised; a (B, act); r (B, m) raw; term (B,) 0/1; w (B, m);
        w_tilde (B, m) or None (no angle term). Returns the losses (the actor's or None)."""
        cfg = self.cfg
        with torch.no_grad():
            noise = torch.randn(a.shape, generator=self.gen) * cfg.policy_noise
            noise = noise.clamp(-cfg.noise_clip, cfg.noise_clip) * self.actor.span
            a2 = torch.clamp(self.actor_t(s2, w) + noise, self.low, self.high)
            y = r + cfg.gamma * (1.0 - term)[:, None] * twin_target(*self.critic_t(s2, a2, w), w)
        q1, q2 = self.critic(s, a, w)
        loss_c = F.smooth_l1_loss(q1, y) + F.smooth_l1_loss(q2, y)
        if w_tilde is not None and cfg.critic_angle_weight:
            loss_c = loss_c + cfg.critic_angle_weight * (angle_deg(w_tilde, q1).mean()
                                                         + angle_deg(w_tilde, q2).mean())
        self._step(self.opt_c, loss_c, "critic loss")
        self.updates += 1
        if self.updates % cfg.policy_freq:
            return float(loss_c.detach()), None
        q = self.critic.q1(torch.cat([s, self.actor(s, w), w], -1))
        loss_a = -(w * q).sum(-1).mean()
        if w_tilde is not None and cfg.actor_angle_weight:
            loss_a = loss_a + cfg.actor_angle_weight * angle_deg(w_tilde, q).mean()
        self._step(self.opt_a, loss_a, "actor loss")
        with torch.no_grad():
            for net, tgt in ((self.actor, self.actor_t), (self.critic, self.critic_t)):
                for p, pt in zip(net.parameters(), tgt.parameters(), strict=True):
                    pt.lerp_(p, cfg.tau)
        return float(loss_c.detach()), float(loss_a.detach())

    def _step(self, opt: torch.optim.Optimizer, loss: torch.Tensor, what: str) -> None:
        if not bool(torch.isfinite(loss)):
            raise FloatingPointError(what)
        opt.zero_grad()
        loss.backward()
        opt.step()

    def act(self, z: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Deterministic actions (n, act) for normalised observations z (n, d) and w (n, m)."""
        with torch.no_grad():
            return self.actor(torch.as_tensor(z, dtype=torch.float32),
                              torch.as_tensor(w, dtype=torch.float32)).numpy()
