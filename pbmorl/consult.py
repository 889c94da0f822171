"""Consultation (paper §3.2.1, eq. 2): which two policies the decision maker compares.

I(π) = μ(π) + α·sqrt(σ²(π)·(ñ + 1)/(ñ_π + 1)), with σ² the predictive variance, ñ the queries so
far and ñ_π the times π was queried. The paper's eq. 2 reads ñ/ñ_π, undefined before the first
query and for never-queried policies; the +1 on both counts is this suite's choice (method.md).
π1 = argmax I, π2 = argmax I over the rest, so the pair is always two distinct policies; ties in
I go to the lower index. The RQ3 ablation draws a seeded random pair instead.
"""

from __future__ import annotations

import numpy as np

__all__ = ["acquisition", "select_pair", "random_pair"]


def acquisition(mean: np.ndarray, var: np.ndarray, counts: np.ndarray, n_queries: int,
                alpha: float) -> np.ndarray:
    """I(π) per candidate; ``mean``, ``var``, ``counts`` are (n,)."""
    mean, var = np.asarray(mean, dtype=np.float64), np.asarray(var, dtype=np.float64)
    counts = np.asarray(counts, dtype=np.float64)
    if not (mean.shape == var.shape == counts.shape and mean.ndim == 1):
        raise ValueError("mean, var and counts must be (n,) arrays of one length")
    if (var < 0).any() or (counts < 0).any() or n_queries < 0:
        raise ValueError("variances, counts and the query count must be non-negative")
    return mean + alpha * np.sqrt(var * (n_queries + 1) / (counts + 1))


def select_pair(mean: np.ndarray, var: np.ndarray, counts: np.ndarray, n_queries: int,
                alpha: float) -> tuple[int, int]:
    """(π1, π2): the two distinct candidates of highest I."""
    score = acquisition(mean, var, counts, n_queries, alpha)
    if len(score) < 2:
        raise ValueError("consultation needs at least two candidate policies")
    first = int(np.argmax(score))
    rest = score.copy()
    rest[first] = -np.inf
    return first, int(np.argmax(rest))


def random_pair(n: int, rng: np.random.Generator) -> tuple[int, int]:
    """Two distinct candidates drawn uniformly (the first query, and the RQ3 ablation)."""
    if n < 2:
        raise ValueError("consultation needs at least two candidate policies")
    i, j = rng.choice(n, size=2, replace=False)
    return int(i), int(j)
