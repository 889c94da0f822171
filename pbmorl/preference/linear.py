"""WLMORL's preference model: a Bayesian posterior over linear utility weights (Wirth,
Fürnkranz & Neumann, AAAI 2016), as baselines.md §9 chooses it.

u(f) = wᵀf̂, w on the simplex, f̂ min-max normalised by the fitted points' bounds. Likelihood of
a ≻ b: Φ(wᵀ(f̂_a − f̂_b)/σ), σ = 0.1; ties are dropped; prior Dirichlet(1). The posterior is
sampled by Metropolis–Hastings with Dirichlet proposals centred on the current state
(concentration ``step``, with the Hastings correction), ``n_samples`` kept after ``burn_in``.
μ(π) = E[w]ᵀf̂ and σ²(π) = Var[wᵀf̂] over the samples.
"""

from __future__ import annotations

import numpy as np
from scipy.special import log_ndtr
from scipy.stats import dirichlet

from pbmorl.preference.common import UnitBox, check_comparisons, check_points, strict_differences

__all__ = ["LinearWeightPosterior"]


class LinearWeightPosterior:
    def __init__(self, sigma: float = 0.1, n_samples: int = 2000, burn_in: int = 500,
                 step: float = 200.0, seed: int = 0) -> None:
        if sigma <= 0 or n_samples < 1 or burn_in < 0 or step <= 0:
            raise ValueError("sigma and step must be > 0, n_samples >= 1, burn_in >= 0")
        self.sigma, self.n_samples, self.burn_in, self.step = sigma, n_samples, burn_in, step
        self.seed = seed
        self.samples: np.ndarray | None = None

    def _log_post(self, w: np.ndarray, diff: np.ndarray) -> float:
        if (w <= 0).any():
            return -np.inf
        return float(log_ndtr(diff @ w / self.sigma).sum())  # flat Dirichlet(1) prior

    def fit(self, X: np.ndarray, comparisons: np.ndarray,
            bounds: tuple[np.ndarray, np.ndarray] | None = None) -> LinearWeightPosterior:
        X = check_points(X)
        c = check_comparisons(comparisons, len(X))
        m = X.shape[1]
        self._box = UnitBox(X, bounds)  # widened to every vector seen so far, as for the GP
        Xs = self._box(X)
        diff = strict_differences(Xs, c)
        rng = np.random.default_rng(self.seed)
        w = np.full(m, 1.0 / m)
        lp = self._log_post(w, diff)
        out = np.empty((self.n_samples, m))
        for t in range(self.burn_in + self.n_samples):
            prop = rng.dirichlet(self.step * w)
            prop = np.maximum(prop, 1e-12)
            prop /= prop.sum()
            lp_prop = self._log_post(prop, diff)
            # Hastings ratio for the asymmetric Dirichlet proposal q(w'|w) = Dir(step·w)
            log_q = dirichlet.logpdf(w, self.step * prop) - dirichlet.logpdf(prop, self.step * w)
            if np.log(rng.random()) < lp_prop - lp + log_q:
                w, lp = prop, lp_prop
            if t >= self.burn_in:
                out[t - self.burn_in] = w
        self.samples = out
        return self

    def predict(self, Xq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.samples is None:
            raise RuntimeError("LinearWeightPosterior: call fit() first")
        Xq = np.asarray(Xq, dtype=np.float64)
        u = self._box(Xq) @ self.samples.T  # (q, S)
        return u.mean(axis=1), u.var(axis=1)
