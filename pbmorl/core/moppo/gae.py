"""Per-objective generalised advantage estimation (Schulman et al. 2016) and scalarisation.

Time-limit truncation is bootstrapped from the value of the observation the episode reached
(Pardo et al. 2018), not treated as termination: for a step t with next state s'_t,

    δ_t = r_t + γ (1 − terminated_t) V(s'_t) − V(s_t),   A_t = δ_t + γλ (1 − done_t) A_{t+1},

where s'_t is the auto-reset env's final observation when the episode ended at t, and the next
observation otherwise. PGMORL's code (ikostrikov's ``use_proper_time_limits``) instead sets the
return of a truncated step to its own value; the exact bootstrap is this suite's choice.
"""

from __future__ import annotations

import numpy as np

__all__ = ["gae", "scalarize_advantages", "tchebycheff_weights"]


def gae(rewards: np.ndarray, values: np.ndarray, next_values: np.ndarray,
        terminated: np.ndarray, done: np.ndarray, gamma: float, lam: float
        ) -> tuple[np.ndarray, np.ndarray]:
    """Advantages and returns per objective.

    Args:
        rewards: (T, ..., m) rewards of each step.
        values: (T, ..., m) V(s_t).
        next_values: (T, ..., m) V(s'_t) (see the module docstring).
        terminated: (T, ...) bool, the episode terminated at t (no bootstrap).
        done: (T, ...) bool, the episode ended at t (terminated or truncated: no carry-over).
        gamma, lam: discount and GAE λ.

    Returns:
        advantages (T, ..., m) and returns = advantages + values.
    """
    T = rewards.shape[0]
    not_term = (~terminated)[..., None].astype(rewards.dtype)
    not_done = (~done)[..., None].astype(rewards.dtype)
    delta = rewards + gamma * not_term * next_values - values
    adv = np.zeros_like(rewards)
    carry = np.zeros_like(rewards[0])
    for t in range(T - 1, -1, -1):
        carry = delta[t] + gamma * lam * not_done[t] * carry
        adv[t] = carry
    return adv, adv + values


def scalarize_advantages(adv: np.ndarray, ret_std: np.ndarray, weights: np.ndarray,
                         per_slot: bool = False) -> np.ndarray:
    """PGMORL's scalar advantage: de-normalise per objective, weight, then standardise per slot.

    Args:
        adv: (T, K, n, m) per-objective advantages in normalised units (R − V).
        ret_std: (K, m) the reward scales sqrt(var + ε) of the return normalisers.
        weights: (K, m) advantage weights (the task weights, or Tchebycheff weights).
        per_slot: compute each slot on its own contiguous (T, 1, n, m) copy, as a one-slot
            trainer does (the same bits as that trainer; the summation order of the batched
            reduction may differ from it in the last place).

    Returns:
        (T, K, n) standardised scalar advantages: A = w·(R − V)·std, then (A − mean)/(std + 1e-5)
        over each slot's batch.
    """
    if per_slot:
        return np.concatenate([
            scalarize_advantages(np.ascontiguousarray(adv[:, k:k + 1]), ret_std[k:k + 1],
                                 weights[k:k + 1]) for k in range(adv.shape[1])], axis=1)
    scalar = np.einsum("tknm,km->tkn", adv, ret_std * weights)
    mean = scalar.mean(axis=(0, 2), keepdims=True)
    std = scalar.std(axis=(0, 2), keepdims=True)
    return (scalar - mean) / (std + 1e-5)


def tchebycheff_weights(weights: np.ndarray, mean_return: np.ndarray, temperature: float,
                        nadir: np.ndarray | None = None) -> np.ndarray:
    """Advantage weights of the weighted Tchebycheff scalarisation g = min_i w_i (J_i − z_i).

    ∂g/∂J at the slot's mean return Ĵ is w_{i*} on i* = argmin_i w_i (Ĵ_i − z_i); smoothed by a
    softmin at ``temperature`` over the values normalised by their absolute sum, and renormalised
    to sum to 1 (baselines.md §9; zero weights are replaced by 1e-6, z = 0 the nadir).

    Args:
        weights: (K, m) task weights. mean_return: (K, m) Ĵ. nadir: (m,) z, default 0.
    """
    w = np.where(weights <= 0, 1e-6, weights)
    z = np.zeros(weights.shape[1]) if nadir is None else nadir
    g = w * (mean_return - z)
    g = g / (np.abs(g).sum(axis=1, keepdims=True) + 1e-12)
    logits = -g / temperature
    p = np.exp(logits - logits.max(axis=1, keepdims=True))
    p /= p.sum(axis=1, keepdims=True)
    eff = p * w
    return eff / eff.sum(axis=1, keepdims=True)
