"""Consultation (paper §3.2.1, eq. 2): which two policies the decision maker compares.

I(π) = μ(π) + α·sqrt(σ²(π)·(ñ + 1)/(ñ_π + 1)), with σ² the predictive variance, ñ the queries so
far and ñ_π the times π was queried. The paper's eq. 2 reads ñ/ñ_π, undefined before the first
query and for never-queried policies; the +1 on both counts is this suite's choice (method.md).
π1 = argmax I, π2 = argmax I over the rest, so the pair is always two distinct policies; ties in
I go to the lower index. The RQ3 ablation draws a seeded random pair instead.
"""

from __future__ import annotations

import numpy as np

__all__ = ["acquisition", "select_pair", "random_pair", "PreferenceData"]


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


class PreferenceData:
    """The queried objective vectors (unique: the preference model's inputs), the comparisons
    among them (index, index, answer), and ñ_π: how often each policy id was queried."""

    def __init__(self) -> None:
        self.X: list[np.ndarray] = []
        self.index: dict[tuple[float, ...], int] = {}
        self.comparisons: list[tuple[int, int, int]] = []
        self.queried: dict[int, int] = {}

    def add(self, F1: np.ndarray, F2: np.ndarray, outcome: int, p1: int, p2: int) -> None:
        """One answered query: the vectors (m,) shown, the answer, the two policies' ids."""
        ids = []
        for F in (F1, F2):
            k = tuple(float(x) for x in F)
            if k not in self.index:
                self.index[k] = len(self.X)
                self.X.append(np.asarray(F, dtype=np.float64))
            ids.append(self.index[k])
        self.comparisons.append((ids[0], ids[1], outcome))
        for p in (p1, p2):
            self.queried[int(p)] = self.queried.get(int(p), 0) + 1

    def counts(self, policies: np.ndarray) -> np.ndarray:
        """ñ_π (n,): times each of the candidate policy ids (n,) took part in a query."""
        return np.array([self.queried.get(int(p), 0) for p in policies], dtype=float)
