"""The PPO update of every slot at once (Schulman et al. 2017; PGMORL's MOPG, tasks.md §7).

Per slot: clipped surrogate on the standardised scalar advantage, clipped value loss over all m
critic outputs in normalised units (coefficient vf_coef × ½ as in ikostrikov's PPO), no entropy
bonus by default, gradient-norm clip, Adam. Each slot draws its own minibatch permutation.

The pieces other updates share: :class:`TransitionBatch` holds one rollout per slot as the update
reads it, and its :meth:`~TransitionBatch.get` is the one minibatch iterator (one epoch, in the
manner of Stable-Baselines3's ``RolloutBuffer.get``); :func:`gradient_step` is one optimiser step
on a per-slot loss.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import torch

from pbmorl.core.moppo.config import MOPPOConfig
from pbmorl.core.moppo.optim import BatchedAdam, clip_grad_norm_per_slot
from pbmorl.core.moppo.policy import PolicyPopulation

__all__ = ["UpdateStats", "NonFiniteLossError", "TransitionBatch", "ENVELOPE_WEIGHT",
           "gradient_step", "ppo_update"]

ENVELOPE_WEIGHT = "envelope_weight"  # the extra tensor ŵ of the envelope critic loss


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


@dataclass
class TransitionBatch:
    """One rollout per slot as an update reads it: K slots, N transitions each (a minibatch: N =
    its size), in the trainer's precision.

    Attributes:
        obs: (K, N, d) network inputs (normalised observations, with any conditioning inputs).
        actions: (K, N, act_dim). old_log_probs: (K, N) under the policy that acted.
        advantages: (K, N) the per-transition weight of the policy loss (PPO: the standardised
            scalar advantage; MOMPO: the improved distribution's sample weights).
        returns, old_values: (K, N, m) value targets and the values at collection (normalised).
        extra: name → (K, N) or (K, N, c) further per-transition tensors, cut into minibatches
            with the rest (e.g. :data:`ENVELOPE_WEIGHT`).
        indices: (K, N) for a minibatch, the rows of each slot's full batch it holds; else None.
    """

    obs: torch.Tensor
    actions: torch.Tensor
    old_log_probs: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    old_values: torch.Tensor
    extra: dict[str, torch.Tensor] = field(default_factory=dict)
    indices: torch.Tensor | None = None
    _table: torch.Tensor | None = field(default=None, init=False, repr=False)

    @property
    def size(self) -> int:
        """N, the transitions per slot."""
        return int(self.old_log_probs.shape[1])

    def _parts(self) -> list[torch.Tensor]:
        ex = [x[..., None] if x.dim() == 2 else x for x in self.extra.values()]
        return [self.obs, self.actions, self.old_log_probs[..., None], self.advantages[..., None],
                self.returns, self.old_values, *ex]

    def get(self, num_minibatches: int, generator: torch.Generator
            ) -> Iterator[TransitionBatch]:
        """One epoch of minibatches: each slot draws its own permutation of its N rows (one
        ``torch.rand(K, N)`` from ``generator``, argsorted, drawn when the first minibatch is
        asked for) and it is cut into ``num_minibatches`` consecutive runs of N // num_minibatches
        rows. Each minibatch is a single gather from one (K, N, F) table."""
        K, N = self.old_log_probs.shape
        mb = N // num_minibatches
        parts = self._parts()
        widths = [p.shape[-1] for p in parts]
        if self._table is None:
            self._table = torch.cat(parts, dim=-1)
        table = self._table
        perm = torch.argsort(torch.rand(K, N, generator=generator), dim=1)
        for start in range(0, N, mb):
            idx = perm[:, start:start + mb]
            rows = torch.gather(table, 1, idx[..., None].expand(-1, -1, table.shape[-1]))
            o, a, old_lp, adv, ret, old_v, *ex = torch.split(rows, widths, dim=-1)
            extra = {name: (x[..., 0] if src.dim() == 2 else x)
                     for (name, src), x in zip(self.extra.items(), ex, strict=True)}
            yield TransitionBatch(o, a, old_lp[..., 0], adv[..., 0], ret, old_v, extra, idx)


def gradient_step(policy: PolicyPopulation, optimizer: BatchedAdam, loss: torch.Tensor,
                  max_grad_norm: float, lr: float) -> None:
    """One optimiser step on ``loss`` (K,), one loss per slot: slots share no parameters, so the
    gradient of the sum is each slot's own; gradients clipped per slot to ``max_grad_norm``.

    Raises:
        NonFiniteLossError: some slot's loss is NaN or infinite (nothing is changed).
    """
    finite = torch.isfinite(loss)
    if not bool(finite.all()):
        raise NonFiniteLossError(torch.nonzero(~finite).flatten().tolist())
    optimizer.zero_grad()
    loss.sum().backward()
    clip_grad_norm_per_slot(list(policy.parameters()), max_grad_norm)
    optimizer.step(lr)


def ppo_update(policy: PolicyPopulation, optimizer: BatchedAdam, cfg: MOPPOConfig, lr: float,
               batch: TransitionBatch, generator: torch.Generator,
               envelope_beta: float | None = None) -> UpdateStats:
    """Run ``update_epochs`` epochs of minibatch updates over ``batch`` (N = num_envs ×
    num_steps transitions per slot; advantages standardised, returns and values normalised).

    Args:
        lr: the learning rate of this iteration.
        envelope_beta: β of the envelope critic loss of Yang et al. (2019),
            β·½(ŵ·V − ŵ·R)² + (1 − β)·(the clipped vector loss above), with ŵ (K, N, m) each
            transition's preference in normalised units in ``batch.extra[ENVELOPE_WEIGHT]``.
            None: the vector loss alone.
    """
    clip = cfg.clip_coef
    assert clip is not None
    K = batch.old_log_probs.shape[0]
    sums = {k: torch.zeros(K, dtype=torch.float64) for k in ("pl", "vl", "ent", "kl", "cf")}
    count = 0
    for _ in range(cfg.update_epochs):
        for mb in batch.get(cfg.num_minibatches, generator):
            adv, ret, old_v = mb.advantages, mb.returns, mb.old_values
            new_lp = policy.log_prob(policy.mean(mb.obs), mb.actions)
            log_ratio = new_lp - mb.old_log_probs
            ratio = log_ratio.exp()
            surr = torch.minimum(ratio * adv, ratio.clamp(1 - clip, 1 + clip) * adv)
            policy_loss = -surr.mean(dim=1)
            v = policy.value(mb.obs)
            v_clipped = old_v + (v - old_v).clamp(-clip, clip)
            value_loss = 0.5 * torch.maximum((v - ret) ** 2,
                                             (v_clipped - ret) ** 2).mean(dim=(1, 2))
            if envelope_beta is not None:  # the scalarised part of the envelope loss
                scalar_err = ((v - ret) * mb.extra[ENVELOPE_WEIGHT]).sum(-1)
                value_loss = (envelope_beta * 0.5 * (scalar_err ** 2).mean(dim=1)
                              + (1 - envelope_beta) * value_loss)
            entropy = policy.entropy()
            loss = policy_loss + cfg.vf_coef * value_loss - cfg.ent_coef * entropy  # (K,)
            gradient_step(policy, optimizer, loss, cfg.max_grad_norm, lr)
            with torch.no_grad():
                sums["pl"] += policy_loss.double()
                sums["vl"] += value_loss.double()
                sums["ent"] += entropy.double()
                sums["kl"] += ((ratio - 1) - log_ratio).mean(dim=1).double()  # Schulman's k3
                sums["cf"] += ((ratio - 1).abs() > clip).float().mean(dim=1).double()
            count += 1
    return UpdateStats(*(sums[k].numpy() / count for k in ("pl", "vl", "ent", "kl", "cf")))
