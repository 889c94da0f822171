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
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import torch

from pbmorl.core.moppo.config import MOPPOConfig
from pbmorl.core.moppo.optim import BatchedAdam, clip_grad_norm_per_slot
from pbmorl.core.moppo.policy import PolicyPopulation

__all__ = ["UpdateStats", "NonFiniteLossError", "TransitionBatch", "ENVELOPE_WEIGHT",
           "gradient_step", "ppo_update", "adapted_lr"]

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

    def get(self, num_minibatches: int, generator: torch.Generator | list[torch.Generator]
            ) -> Iterator[TransitionBatch]:
        """One epoch of minibatches: each slot draws its own permutation of its N rows (one
        ``torch.rand(K, N)`` from ``generator``, or one ``torch.rand(1, N)`` from each slot's
        generator of a list; argsorted, drawn when the first minibatch is asked for), cut into
        ``num_minibatches`` consecutive runs of N // num_minibatches rows. Each minibatch is a
        single indexed copy from one (K, N, F) table."""
        K, N = self.old_log_probs.shape
        mb = N // num_minibatches
        parts = self._parts()
        widths = [p.shape[-1] for p in parts]
        if self._table is None:
            self._table = torch.cat(parts, dim=-1)
        table = self._table.view(K * N, -1)  # row k·N + i: slot k's transition i
        if isinstance(generator, list):
            keys = torch.cat([torch.rand(1, N, generator=g) for g in generator])
        else:
            keys = torch.rand(K, N, generator=generator)
        perm = torch.argsort(keys, dim=1)
        base = (torch.arange(K) * N)[:, None]
        for start in range(0, N, mb):
            idx = perm[:, start:start + mb]
            # the gather of each slot's rows as one index_select of whole rows (a tenth of
            # torch.gather's time here; the same values)
            rows = table.index_select(0, (idx + base).reshape(-1)).view(K, mb, -1)
            o, a, old_lp, adv, ret, old_v, *ex = torch.split(rows, widths, dim=-1)
            extra = {name: (x[..., 0] if src.dim() == 2 else x)
                     for (name, src), x in zip(self.extra.items(), ex, strict=True)}
            yield TransitionBatch(o, a, old_lp[..., 0], adv[..., 0], ret, old_v, extra, idx)


def gradient_step(policy: PolicyPopulation, optimizer: BatchedAdam, loss: torch.Tensor,
                  max_grad_norm: float, lr: float | torch.Tensor) -> None:
    """One optimiser step on ``loss`` (K,), one loss per slot: slots share no parameters, so the
    gradient of the sum is each slot's own; gradients clipped per slot to ``max_grad_norm``.

    Raises:
        NonFiniteLossError: some slot's loss is NaN or infinite (nothing is changed).
    """
    check_finite(loss)
    optimizer.zero_grad()
    loss.sum().backward()
    clip_grad_norm_per_slot(list(policy.parameters()), max_grad_norm)
    optimizer.step(lr)


def check_finite(loss: torch.Tensor) -> None:
    """Raise :class:`NonFiniteLossError` naming the slots whose loss (K,) is NaN or infinite."""
    finite = torch.isfinite(loss)
    if not bool(finite.all()):
        raise NonFiniteLossError(torch.nonzero(~finite).flatten().tolist())


def adapted_lr(optimizer: BatchedAdam, cfg: MOPPOConfig, kl: torch.Tensor,
               lr: float) -> float | torch.Tensor:
    """The rate of this minibatch's step: ``lr``, or with ``cfg.desired_kl`` the per-slot rates
    after rsl_rl's rule on this minibatch's KL estimate ``kl`` (K,) (Schulman's k3 estimate of
    KL(π_old ‖ π) on the minibatch's actions, an unbiased stand-in for rsl_rl's closed form)."""
    if cfg.desired_kl is None:
        return lr
    return optimizer.adapt_lr(kl, cfg.desired_kl)


def _ppo_loss(policy: PolicyPopulation, cfg: MOPPOConfig, mb: TransitionBatch,
              envelope_beta: float | None, layers: dict[str, torch.Tensor] | None = None
              ) -> tuple[torch.Tensor, torch.Tensor]:
    """The clipped PPO loss (k,) of a minibatch's slots (``layers``: of a group of slots, as
    :meth:`PolicyPopulation.layers`; None: all) and its statistics (5, k) (policy loss, value
    loss, entropy, Schulman's k3 KL estimate, clip fraction; float64, no autograd)."""
    clip = cfg.clip_coef
    assert clip is not None
    adv, ret, old_v = mb.advantages, mb.returns, mb.old_values
    new_lp = policy.log_prob(policy.mean(mb.obs, layers), mb.actions, layers)
    log_ratio = new_lp - mb.old_log_probs
    ratio = log_ratio.exp()
    surr = torch.minimum(ratio * adv, ratio.clamp(1 - clip, 1 + clip) * adv)
    policy_loss = -surr.mean(dim=1)
    v = policy.value(mb.obs, layers)
    v_clipped = old_v + (v - old_v).clamp(-clip, clip)
    value_loss = 0.5 * torch.maximum((v - ret) ** 2, (v_clipped - ret) ** 2).mean(dim=(1, 2))
    if envelope_beta is not None:  # the scalarised part of the envelope loss
        scalar_err = ((v - ret) * mb.extra[ENVELOPE_WEIGHT]).sum(-1)
        value_loss = (envelope_beta * 0.5 * (scalar_err ** 2).mean(dim=1)
                      + (1 - envelope_beta) * value_loss)
    entropy = policy.entropy(layers)
    loss = policy_loss + cfg.vf_coef * value_loss - cfg.ent_coef * entropy  # (k,)
    with torch.no_grad():
        kl = ((ratio - 1) - log_ratio).mean(dim=1)  # Schulman's k3
        cf = ((ratio - 1).abs() > clip).float().mean(dim=1).double()
        stats = torch.cat([torch.stack([policy_loss, value_loss, entropy, kl]).double(),
                           cf[None]])
    return loss, stats


def _group_gradient(policy: PolicyPopulation, cfg: MOPPOConfig, mb: TransitionBatch,
                    envelope_beta: float | None, slots: slice
                    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(loss (k,), statistics (5, k), ∂ Σ loss / ∂ flat (K, P)) of the slots ``slots`` alone: the
    gradient is returned, not accumulated, so two groups may run in two threads."""
    part = TransitionBatch(mb.obs[slots], mb.actions[slots], mb.old_log_probs[slots],
                           mb.advantages[slots], mb.returns[slots], mb.old_values[slots],
                           {k: x[slots] for k, x in mb.extra.items()})
    loss, stats = _ppo_loss(policy, cfg, part, envelope_beta, policy.layers(slots))
    (grad,) = torch.autograd.grad(loss.sum(), policy.flat)
    return loss.detach(), stats, grad


class _GroupStep:
    """A minibatch step whose forward and backward run as two groups of slots in two threads
    (torch releases the GIL inside its kernels), then one clip and one Adam step over all slots.

    The gradient of each slot is the one of the one-thread step (slots share no parameters; a
    group's gradient is zero outside its rows, and adding zeros is exact), so the parameters
    after a step are the same to the bit.
    """

    def __init__(self, K: int) -> None:
        self.groups = (slice(0, K // 2), slice(K // 2, K))
        self.pool = ThreadPoolExecutor(max_workers=1)

    def __call__(self, policy: PolicyPopulation, optimizer: BatchedAdam, cfg: MOPPOConfig,
                 lr: float, mb: TransitionBatch, envelope_beta: float | None) -> torch.Tensor:
        far = self.pool.submit(_group_gradient, policy, cfg, mb, envelope_beta, self.groups[1])
        near = _group_gradient(policy, cfg, mb, envelope_beta, self.groups[0])
        (loss_a, stats_a, grad_a), (loss_b, stats_b, grad_b) = near, far.result()
        check_finite(torch.cat([loss_a, loss_b]))
        policy.flat.grad = grad_a + grad_b
        clip_grad_norm_per_slot(list(policy.parameters()), cfg.max_grad_norm)
        stats = torch.cat([stats_a, stats_b], dim=1)
        optimizer.step(adapted_lr(optimizer, cfg, stats[3], lr))
        return stats

    def close(self) -> None:
        self.pool.shutdown()


def ppo_update(policy: PolicyPopulation, optimizer: BatchedAdam, cfg: MOPPOConfig, lr: float,
               batch: TransitionBatch, generator: torch.Generator | list[torch.Generator],
               envelope_beta: float | None = None, threads: int = 1) -> UpdateStats:
    """Run ``update_epochs`` epochs of minibatch updates over ``batch`` (N = num_envs ×
    num_steps transitions per slot; advantages standardised, returns and values normalised).

    Args:
        lr: the learning rate of this iteration.
        generator: the minibatches' (one per slot: :meth:`TransitionBatch.get`).
        envelope_beta: β of the envelope critic loss of Yang et al. (2019),
            β·½(ŵ·V − ŵ·R)² + (1 − β)·(the clipped vector loss above), with ŵ (K, N, m) each
            transition's preference in normalised units in ``batch.extra[ENVELOPE_WEIGHT]``.
            None: the vector loss alone.
        threads: 2 (and K ≥ 2): each minibatch's forward and backward run as two groups of
            slots in two threads (:class:`_GroupStep`; the same numbers); 1: in this thread.
    """
    K = batch.old_log_probs.shape[0]
    sums = torch.zeros(5, K, dtype=torch.float64)  # policy, value loss, entropy, KL, clip share
    count = 0
    grouped = _GroupStep(K) if threads >= 2 and K >= 2 else None
    try:
        for _ in range(cfg.update_epochs):
            for mb in batch.get(cfg.num_minibatches, generator):
                if grouped is not None:
                    sums += grouped(policy, optimizer, cfg, lr, mb, envelope_beta)
                else:
                    loss, stats = _ppo_loss(policy, cfg, mb, envelope_beta)
                    check_finite(loss)  # before the rate adapts: a failed step changes nothing
                    gradient_step(policy, optimizer, loss, cfg.max_grad_norm,
                                  adapted_lr(optimizer, cfg, stats[3], lr))
                    sums += stats
                count += 1
    finally:
        if grouped is not None:
            grouped.close()
    return UpdateStats(*(sums.numpy() / count))
