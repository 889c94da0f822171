"""RSMORL's preference model: a ranking SVM (Joachims, KDD 2002), baselines.md §9.

u(f) = vᵀf̂ with f̂ the objectives min-max normalised by the bounds of the fitted points. Each
strict answer a ≻ b asks vᵀ(f̂_a − f̂_b) ≥ 1 − ξ; minimising ½‖v‖² + CΣξ is a linear SVM without
intercept on the ± difference vectors (scikit-learn's ``LinearSVC(fit_intercept=False)``).
Ties are dropped. The model has no uncertainty: the predicted variance is 0.
"""

from __future__ import annotations

import numpy as np
from sklearn.svm import LinearSVC

from pbmorl.preference.common import UnitBox, check_comparisons, check_points, strict_differences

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
        X = check_points(X)
        c = check_comparisons(comparisons, len(X))
        self._box = UnitBox(X, bounds)  # widened to every vector seen so far, as for the GP
        Xs = self._box(X)
        diff = strict_differences(Xs, c)  # ties carry no ranking constraint
        if len(diff) == 0:
            self.v = np.zeros(X.shape[1])
            return self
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
        u = self._box(Xq) @ self.v
        return u, np.zeros(len(Xq))
