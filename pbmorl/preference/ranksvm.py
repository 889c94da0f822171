"""RSMORL's preference model: a ranking SVM (Joachims, KDD 2002), baselines.md §9.

u(f) = vᵀf̂ with f̂ the objectives min-max normalised by the bounds of the fitted points. Each
strict answer a ≻ b asks vᵀ(f̂_a − f̂_b) ≥ 1 − ξ; minimising ½‖v‖² + CΣξ is a linear SVM without
intercept on the ± difference vectors (scikit-learn's ``LinearSVC(fit_intercept=False)``).
Ties are dropped. The model has no uncertainty: the predicted variance is 0.
"""

from __future__ import annotations

import numpy as np
from sklearn.svm import LinearSVC

from pbmorl.preference.gp import check_comparisons

__all__ = ["RankSVM"]


class RankSVM:
    """Args: C: the SVM's penalty (1.0, the suite's choice)."""

    def __init__(self, C: float = 1.0) -> None:
        if not C > 0:
            raise ValueError(f"C must be > 0, got {C}")
        self.C = float(C)
        self.v: np.ndarray | None = None

    def fit(self, X: np.ndarray, comparisons: np.ndarray,
            bounds: tuple[np.ndarray, np.ndarray] | None = None) -> RankSVM:
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or not np.isfinite(X).all():
            raise ValueError("X must be a finite (n, m) array")
        c = check_comparisons(comparisons, len(X))
        lo, hi = X.min(axis=0), X.max(axis=0)
        if bounds is not None:  # the bounds of every vector seen so far, as for the GP
            lo, hi = np.minimum(lo, bounds[0]), np.maximum(hi, bounds[1])
        self._lo = lo
        span = hi - self._lo
        self._span = np.where(span > 0, span, 1.0)
        Xs = (X - self._lo) / self._span
        strict = c[c[:, 2] != 0]
        if len(strict) == 0:
            self.v = np.zeros(X.shape[1])
            return self
        diff = (Xs[strict[:, 0]] - Xs[strict[:, 1]]) * strict[:, 2:3]  # winner − loser
        data = np.concatenate([diff, -diff])
        labels = np.concatenate([np.ones(len(diff)), -np.ones(len(diff))])
        svm = LinearSVC(C=self.C, fit_intercept=False, loss="hinge", dual=True,
                        max_iter=100_000, random_state=0)
        svm.fit(data, labels)
        self.v = svm.coef_[0].copy()
        return self

    def predict(self, Xq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.v is None:
            raise RuntimeError("RankSVM: call fit() first")
        Xq = np.asarray(Xq, dtype=np.float64)
        u = ((Xq - self._lo) / self._span) @ self.v
        return u, np.zeros(len(Xq))
