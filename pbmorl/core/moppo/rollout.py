"""Rollouts of all slots at once through the batched simulator.

The simulator holds K × n copies; copies k·n … (k+1)·n − 1 belong to slot k. Each step is one
normalisation, one batched forward pass of every slot's actor and critic, and one simulator call.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from envs import BatchedEnv
from pbmorl.core.moppo.normalize import ObsNormalizer, ReturnNormalizer
from pbmorl.core.moppo.policy import PolicyPopulation
from pbmorl.core.moppo.streams import SlotNormal

__all__ = ["RolloutBuffer", "RolloutCollector", "NonFiniteActionError"]

_KEEP = 4096  # ended episodes remembered per slot


class NonFiniteActionError(FloatingPointError):
    """A slot's policy produced NaN or infinite actions; ``slots`` lists them."""

    def __init__(self, slots: list[int]) -> None:
        super().__init__(f"non-finite actions in slot(s) {slots}")
        self.slots = slots


@dataclass
class RolloutBuffer:
    """One iteration's transitions. T steps, K slots, n copies per slot, m objectives.

    Attributes:
        obs: (T, K, n, obs_dim) normalised observations the actions were taken in.
        actions: (T, K, n, act_dim). log_probs: (T, K, n).
        values: (T, K, n, m) and next_values: (T, K, n, m) (V of the state each step reached,
            the final observation where an episode ended).
        rewards: (T, K, n, m) normalised rewards. raw_rewards: (T, K, n, m) raw objectives.
        terminated, done: (T, K, n) bool.
        next_obs: (T, K, n, obs_dim) the normalised observation each step reached (the final
            one where an episode ended), or None unless the collector's ``keep_next_obs`` is set.

    A population with conditioning inputs (:class:`~pbmorl.core.moppo.policy.Conditioned`) extends
    ``obs`` (not ``next_obs``) with them after collection, so that ``obs`` holds the network
    inputs.
    """

    obs: np.ndarray
    actions: np.ndarray
    log_probs: np.ndarray
    values: np.ndarray
    next_values: np.ndarray
    rewards: np.ndarray
    raw_rewards: np.ndarray
    terminated: np.ndarray
    done: np.ndarray
    next_obs: np.ndarray | None = None


class RolloutCollector:
    """Steps the simulator with the population's stochastic policies.

    Args:
        sim: a batched env with K × n copies.
        K, n: slots and copies per slot.
        obs_norm, ret_norm: the population's normalisers (updated during collection).
        rng: numpy generator for the action noise (or a per-slot
            :class:`~pbmorl.core.moppo.streams.SlotNormal`).
        seeds: the K × n copies' seeds (None: the simulator's own).
    """

    def __init__(self, sim: BatchedEnv, K: int, n: int, obs_norm: ObsNormalizer,
                 ret_norm: ReturnNormalizer, rng: np.random.Generator | SlotNormal,
                 seeds: list[int] | None = None) -> None:
        if sim.num_envs != K * n:
            raise ValueError(f"simulator has {sim.num_envs} copies, expected K × n = {K * n}")
        self.sim, self.K, self.n = sim, K, n
        self.obs_norm, self.ret_norm = obs_norm, ret_norm
        self.rng = rng
        self.raw_obs = sim.reset(seeds=seeds).reshape(K, n, -1)
        self.obs = obs_norm.normalize(self.raw_obs, update=True)
        # the latest ended episodes per slot (bounded, so long runs do not grow), and counts
        self.episode_returns: list[deque[np.ndarray]] = [deque(maxlen=_KEEP) for _ in range(K)]
        self.episode_counts = np.zeros(K, dtype=np.int64)
        self.episode_lengths: deque[int] = deque(maxlen=_KEEP)
        self.keep_next_obs = False  # an envelope target needs V(s', w') for other w'

    def returns_since(self, k: int, count: int) -> list[np.ndarray]:
        """Returns of slot k's episodes that ended after its first ``count`` episodes (at most
        the remembered ones)."""
        new = int(self.episode_counts[k]) - count
        if new <= 0:
            return []
        kept = self.episode_returns[k]
        return list(kept)[-min(new, len(kept)):]

    def reset_slot(self, k: int) -> None:
        """Restart slot k's copies (after a clone or re-initialisation)."""
        ids = np.arange(k * self.n, (k + 1) * self.n)
        fresh = self.sim.reset_copies(ids)
        self.raw_obs[k] = fresh
        self.obs[k] = self.obs_norm.normalize(self.raw_obs, update=False)[k]
        self.ret_norm.ret[k] = 0.0

    def collect(self, policy: PolicyPopulation, T: int) -> RolloutBuffer:
        """T steps of every copy."""
        K, n = self.K, self.n
        spec = self.sim.spec
        m, d, a = self.sim.n_obj, self.sim.obs_dim, spec.act_dim
        dt = policy.numpy_view("log_std").dtype  # the network's precision
        buf = RolloutBuffer(
            obs=np.zeros((T, K, n, d), dt), actions=np.zeros((T, K, n, a), dt),
            log_probs=np.zeros((T, K, n), dt), values=np.zeros((T, K, n, m)),
            next_values=np.zeros((T, K, n, m)), rewards=np.zeros((T, K, n, m)),
            raw_rewards=np.zeros((T, K, n, m)), terminated=np.zeros((T, K, n), bool),
            done=np.zeros((T, K, n), bool),
            next_obs=np.zeros((T, K, n, d), dt) if self.keep_next_obs else None,
        )
        for t in range(T):
            act_np, logp, value_np = policy.act_np(self.obs, self.rng)
            finite = np.isfinite(act_np).all(axis=(1, 2))
            if not finite.all():
                raise NonFiniteActionError(np.flatnonzero(~finite).tolist())
            if t > 0:  # V(s_t) is the next value of step t − 1 unless its episode ended there
                keep = buf.done[t - 1][..., None]
                buf.next_values[t - 1] = np.where(keep, buf.next_values[t - 1], value_np)
            buf.obs[t], buf.actions[t] = self.obs, act_np
            buf.log_probs[t], buf.values[t] = logp, value_np
            step = self.sim.step(act_np.reshape(K * n, a))
            raw = step.objectives.reshape(K, n, m)
            done = step.done.reshape(K, n)
            buf.raw_rewards[t] = raw
            buf.rewards[t] = self.ret_norm(raw, done)
            buf.terminated[t], buf.done[t] = step.terminated.reshape(K, n), done
            self.raw_obs = step.obs.reshape(K, n, d)
            self.obs = self.obs_norm.normalize(self.raw_obs, update=True)
            truncated = (step.truncated & ~step.terminated).reshape(K, n)
            final = None
            if truncated.any() or buf.next_obs is not None:  # the state the episode reached
                final = self.obs_norm.normalize(step.final_obs.reshape(K, n, d), update=False)
                final = np.where(done[..., None], final, self.obs)
            if buf.next_obs is not None:
                buf.next_obs[t] = final
            if truncated.any():  # bootstrap from it
                buf.next_values[t][truncated] = policy.value_np(final)[truncated]
            for i, ret in zip(step.episodes.index, step.episodes.returns, strict=True):
                self.episode_returns[i // n].append(ret)
                self.episode_counts[i // n] += 1
            self.episode_lengths.extend(step.episodes.lengths.tolist())
        last = policy.value_np(self.obs)
        keep = buf.done[T - 1][..., None]
        buf.next_values[T - 1] = np.where(keep, buf.next_values[T - 1], last)
        return buf
