"""Preference translation (paper §3.2.3, steps 1–5): the next round's MOPPO tasks.

The paper's "current set of candidate policies Π_c" is read as the authors' code reads it
(``morl/population.py``, ``preference_learning``; method.md "Preference translation", corrected
2026-12-17): the **population** of stored policies kept by PGMORL's performance buffers
(:mod:`pbmorl.core.buffers`), not only the K policies being trained. The tasks are K slots' worth:

1. ψ(π) = μ(π) + β·σ(π) over the population Π_c (σ the predictive std).
2. The top κ1 = floor(κ1_share·K) policies by ψ (4 of 6, 16 of 21 at 0.8) are the promising set
   Π̃, with their weights Ẇ; they become exploitation tasks that continue from the stored
   policies.
3. A denser Das–Dennis set W̃ (H̃ = 20: 21 weights for m = 2, 231 for m = 3).
4. Each w̃ ∈ W̃ moves toward its nearest promising weight w^r: w̌ = w̃ + η(w^r − w̃); a convex
   combination of simplex points, so it stays on the simplex (renormalised against roundoff).
5. κ2 = K − κ1 exploration tasks: κ2 biased weights drawn without replacement, each starting
   from the promising policy whose weight is nearest (the paper's "closest original weight"
   option; the authors' code starts them from a random promising policy).

With fewer candidates than κ1, every candidate is promising and exploration fills the rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbmorl.core.weights import das_dennis

__all__ = ["Task", "promising_count", "biased_weights", "translate"]


@dataclass(frozen=True)
class Task:
    """One MOPPO task of the next round: start from candidate ``source`` with ``weight``."""

    source: int
    weight: np.ndarray
    kind: str  # "exploit" or "explore"


def promising_count(n_tasks: int, share: float) -> int:
    """κ1 = floor(share·K) for K = ``n_tasks`` tasks and a share in (0, 1], kept in [1, K] (the
    authors' ``int(num_search·(1 − population_ratio))``)."""
    if not 0.0 < share <= 1.0:
        raise ValueError(f"kappa1 share must be in (0, 1], got {share}")
    return int(min(n_tasks, max(1, np.floor(share * n_tasks + 1e-9))))


def biased_weights(dense: np.ndarray, promising: np.ndarray, eta: float) -> np.ndarray:
    """Step 4: each dense weight (N, m) moved toward its nearest promising weight (k, m)."""
    if not 0.0 < eta <= 1.0:
        raise ValueError(f"eta must be in (0, 1], got {eta}")
    d = np.linalg.norm(dense[:, None, :] - promising[None, :, :], axis=2)
    nearest = promising[np.argmin(d, axis=1)]
    w = dense + eta * (nearest - dense)
    return w / w.sum(axis=1, keepdims=True)


def translate(mean: np.ndarray, var: np.ndarray, weights: np.ndarray, beta: float,
              kappa1_share: float, eta: float, dense_divisions: int,
              rng: np.random.Generator, n_tasks: int | None = None) -> list[Task]:
    """K = ``n_tasks`` (default: the number of candidates n) tasks for the next round from the
    predictions (n,) on the candidates Π_c and their weights (n, m). Exploitation tasks come
    first, in decreasing ψ; a task's ``source`` indexes the candidates."""
    mean, var = np.asarray(mean, dtype=np.float64), np.asarray(var, dtype=np.float64)
    weights = np.asarray(weights, dtype=np.float64)
    n, m = weights.shape
    if n < 1:
        raise ValueError("translation needs at least one candidate policy")
    if mean.shape != (n,) or var.shape != (n,):
        raise ValueError("mean and var must have one entry per candidate")
    K = n if n_tasks is None else int(n_tasks)
    if K < 1:
        raise ValueError(f"n_tasks must be >= 1, got {n_tasks}")
    psi = mean + beta * np.sqrt(np.maximum(var, 0.0))
    k1 = min(n, promising_count(K, kappa1_share))
    order = np.argsort(-psi, kind="stable")
    top = order[:k1]
    tasks = [Task(int(i), weights[i].copy(), "exploit") for i in top]
    k2 = K - k1
    if k2:
        dense = das_dennis(m, dense_divisions)
        biased = biased_weights(dense, weights[top], eta)
        picks = rng.choice(len(biased), size=k2, replace=k2 > len(biased))
        for w in biased[picks]:
            near = top[int(np.argmin(np.linalg.norm(weights[top] - w, axis=1)))]
            tasks.append(Task(int(near), w, "explore"))
    return tasks
