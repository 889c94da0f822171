"""The PPO update of every slot at once (Schulman et al. 2017; PGMORL's MOPG, tasks.md §7).

Per slot: clipped surrogate on the standardised scalar advantage, clipped value loss over all m
critic outputs in normalised units (coefficient vf_coef × ½ as in ikostrikov's PPO), no entropy
bonus by default, gradient-norm clip, Adam. Each slot draws its own minibatch permutation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from pbmorl.core.moppo.config import MOPPOConfig
from pbmorl.core.moppo.optim import BatchedAdam, clip_grad_norm_per_slot
from pbmorl.core.moppo.policy import PolicyPopulation

__all__ = ["UpdateStats", "NonFiniteLossError", "ppo_update"]


class NonFiniteLossError(FloatingPointError):
    """A slot's loss became NaN or infinite; ``slots`` lists them."""

    def __init__(self, slots: list[int]) -> None:
        super().__init__(f"non-finite PPO loss in slot(s) {slots}")
        self.slots = slots


@dataclass(frozen=True)
class UpdateStats:
    """Mean losses per slot over the iteration's minibatches, (K,) each."""

    policy_loss: np.ndarray
    value_loss: np.ndarray
    entropy: np.ndarray
    approx_kl: np.ndarray
    clip_fraction: np.ndarray


def ppo_update(policy: PolicyPopulation, optimizer: BatchedAdam, cfg: MOPPOConfig, lr: float,
               obs: torch.Tensor, actions: torch.Tensor, old_log_probs: torch.Tensor,
               advantages: torch.Tensor, returns: torch.Tensor, old_values: torch.Tensor,
               generator: torch.Generator,
               envelope: tuple[torch.Tensor, float] | None = None) -> UpdateStats:
    """Run ``update_epochs`` epochs of minibatch updates.

    Args:
        obs: (K, N, obs_dim) with N = num_envs × num_steps transitions per slot.
        actions: (K, N, act_dim). old_log_probs: (K, N). advantages: (K, N) standardised.
        returns, old_values: (K, N, m) in normalised units.
        lr: the learning rate of this iteration.
        envelope: (ŵ (K, N, m), β) for the envelope critic loss of Yang et al. (2019):
            β·½(ŵ·V − ŵ·R)² + (1 − β)·(the clipped vector loss above), ŵ each transition's
            preference in normalised units. None: the vector loss alone.
    """
    K, N = old_log_probs.shape
    mb = N // cfg.num_minibatches
    clip = cfg.clip_coef
    assert clip is not None
    params = list(policy.parameters())
    # one (K, N, F) table, so that each minibatch is a single gather
    parts = [obs, actions, old_log_probs[..., None], advantages[..., None], returns, old_values]
    if envelope is not None:
        parts.append(envelope[0])
    widths = [p.shape[-1] for p in parts]
    table = torch.cat(parts, dim=-1)
    sums = {k: torch.zeros(K, dtype=torch.float64) for k in ("pl", "vl", "ent", "kl", "cf")}
    count = 0
    for _ in range(cfg.update_epochs):
        perm = torch.argsort(torch.rand(K, N, generator=generator), dim=1)
        for start in range(0, N, mb):
            idx = perm[:, start:start + mb]
            rows = torch.gather(table, 1, idx[..., None].expand(-1, -1, table.shape[-1]))
            o, a, old_lp, adv, ret, old_v, *w_hat = torch.split(rows, widths, dim=-1)
            old_lp, adv = old_lp[..., 0], adv[..., 0]

            new_lp = policy.log_prob(policy.mean(o), a)
            log_ratio = new_lp - old_lp
            ratio = log_ratio.exp()
            surr = torch.minimum(ratio * adv, ratio.clamp(1 - clip, 1 + clip) * adv)
            policy_loss = -surr.mean(dim=1)
            v = policy.value(o)
            v_clipped = old_v + (v - old_v).clamp(-clip, clip)
            value_loss = 0.5 * torch.maximum((v - ret) ** 2,
                                             (v_clipped - ret) ** 2).mean(dim=(1, 2))
            if envelope is not None:  # the scalarised part of the envelope loss
                beta = envelope[1]
                scalar_err = ((v - ret) * w_hat[0]).sum(-1)
                value_loss = beta * 0.5 * (scalar_err ** 2).mean(dim=1) + (1 - beta) * value_loss
            entropy = policy.entropy()
            loss = policy_loss + cfg.vf_coef * value_loss - cfg.ent_coef * entropy  # (K,)
            finite = torch.isfinite(loss)
            if not bool(finite.all()):
                raise NonFiniteLossError(torch.nonzero(~finite).flatten().tolist())
            optimizer.zero_grad()
            loss.sum().backward()  # slots share no parameters: each gets its own gradient
            clip_grad_norm_per_slot(params, cfg.max_grad_norm)
            optimizer.step(lr)
            with torch.no_grad():
                sums["pl"] += policy_loss.double()
                sums["vl"] += value_loss.double()
                sums["ent"] += entropy.double()
                sums["kl"] += ((ratio - 1) - log_ratio).mean(dim=1).double()  # Schulman's k3
                sums["cf"] += ((ratio - 1).abs() > clip).float().mean(dim=1).double()
            count += 1
    return UpdateStats(*(sums[k].numpy() / count for k in ("pl", "vl", "ent", "kl", "cf")))
