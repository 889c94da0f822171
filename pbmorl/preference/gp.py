"""Preference learning with a probit Gaussian process (paper §3.2.2, eqs. 3–4).

Chu & Ghahramani, "Preference learning with Gaussian processes", ICML 2005: a zero-mean GP prior
over the latent utility u of objective vectors (RBF kernel), a probit likelihood for each
comparison with noise N(0, 1) on each utility, so that P(x_a ≻ x_b) = Φ((u_a − u_b)/√2), and an
ordinal-probit margin δ for ties:

    P(≃) = Φ((δ − Δ)/√2) − Φ((−δ − Δ)/√2),   P(≻) = Φ((Δ − δ)/√2),   Δ = u_a − u_b.

The MAP u* minimises eq. 4 by Newton–Raphson from u = 0 with a backtracking line search (the
posterior is log-concave, so this converges to the unique optimum). The Laplace approximation
gives the predictive mean μ = k*ᵀ K⁻¹ u* and variance σ² = k** − k*ᵀ (K + Λ⁻¹)⁻¹ k*, where Λ is
the Hessian of the negative log-likelihood at u*. Λ is singular (utilities are defined up to a
shift), so it is never inverted: σ² = k** − k*ᵀ (I + ΛK)⁻¹ Λ k*.

With ``normalize=True`` (the suite's choice, method.md) inputs are mapped to the unit box by the
bounds of the fitted points before the kernel is applied; at MuJoCo scale (returns in the
thousands) an RBF kernel on raw returns is meaningless. With ``normalize=False`` the kernel acts on
X as given.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve, lu_factor, lu_solve
from scipy.special import log_ndtr

from pbmorl.preference.common import UnitBox, check_comparisons, check_points

__all__ = ["PreferenceGP", "EvidenceSelectedGP", "check_comparisons"]

_SQRT2 = np.sqrt(2.0)
_LOG_SQRT_2PI = 0.5 * np.log(2.0 * np.pi)


def _log_phi(z: np.ndarray) -> np.ndarray:
    return -0.5 * z * z - _LOG_SQRT_2PI


def _log_diff_ndtr(z1: np.ndarray, z2: np.ndarray) -> np.ndarray:
    """log(Φ(z1) − Φ(z2)) for z1 > z2, computed on the side where the tails are small."""
    flip = z2 > 0  # Φ(z1) − Φ(z2) = Φ(−z2) − Φ(−z1)
    a = np.where(flip, -z2, z1)
    b = np.where(flip, -z1, z2)
    la, lb = log_ndtr(a), log_ndtr(b)
    return la + np.log1p(-np.exp(np.minimum(lb - la, 0.0)))


class PreferenceGP:
    """Probit GP preference model.

    Args:
        lengthscale: RBF lengthscale, in units of the (normalised) inputs.
        outputscale: prior variance of the utility.
        tie_margin: ordinal margin δ ≥ 0 of the likelihood; ties need δ > 0.
        normalize: map inputs to the unit box by the bounds of the fitted points.
        jitter: added to the kernel's diagonal.
        max_iter, tol: Newton–Raphson iterations and tolerance on max |Δu|.
    """

    def __init__(self, lengthscale: float = 0.25, outputscale: float = 4.0,
                 tie_margin: float = 0.5, normalize: bool = True, jitter: float = 1e-6,
                 max_iter: int = 100, tol: float = 1e-9) -> None:
        for name, v in (("lengthscale", lengthscale), ("outputscale", outputscale),
                        ("jitter", jitter), ("tol", tol)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v}")
        if not (np.isfinite(tie_margin) and tie_margin >= 0):
            raise ValueError(f"tie_margin must be >= 0, got {tie_margin}")
        self.lengthscale, self.outputscale = float(lengthscale), float(outputscale)
        self.tie_margin, self.normalize = float(tie_margin), bool(normalize)
        self.jitter, self.max_iter, self.tol = float(jitter), int(max_iter), float(tol)
        self.n_iter_ = 0
        self._fitted = False

    # --- kernel -----------------------------------------------------------------------------
    def _scale(self, X: np.ndarray) -> np.ndarray:
        return self._box(X)

    def _kernel(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        d2 = (A * A).sum(1)[:, None] + (B * B).sum(1)[None, :] - 2.0 * A @ B.T
        return self.outputscale * np.exp(-0.5 * np.maximum(d2, 0.0) / self.lengthscale**2)

    # --- likelihood -------------------------------------------------------------------------
    def _terms(self, u: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(log-likelihood, d/dΔ, d²/dΔ²) per comparison; Δ = u_winner − u_loser, for ties
        u_i − u_j."""
        delta = u[self._a] - u[self._b]
        d = self.tie_margin
        ll = np.zeros_like(delta)
        g = np.zeros_like(delta)
        h = np.zeros_like(delta)
        s = ~self._tie
        if s.any():  # log Φ(z), z = (Δ − δ)/√2
            z = (delta[s] - d) / _SQRT2
            lc = log_ndtr(z)
            lam = np.exp(_log_phi(z) - lc)  # inverse Mills ratio φ/Φ, stable for z ≪ 0
            ll[s], g[s], h[s] = lc, lam / _SQRT2, -0.5 * lam * (z + lam)
        t = self._tie
        if t.any():  # log(Φ(z1) − Φ(z2)), z1 = (δ − Δ)/√2, z2 = (−δ − Δ)/√2
            z1, z2 = (d - delta[t]) / _SQRT2, (-d - delta[t]) / _SQRT2
            ld = _log_diff_ndtr(z1, z2)
            r1, r2 = np.exp(_log_phi(z1) - ld), np.exp(_log_phi(z2) - ld)  # φ(z)/D
            ll[t] = ld
            g[t] = -(r1 - r2) / _SQRT2
            h[t] = -0.5 * ((z1 * r1 - z2 * r2) + (r1 - r2) ** 2)
        return float(ll.sum()), g, h

    def _grad_hess(self, g: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """∇ log p(D|u) (n,) and Λ = −∇² log p(D|u) (n, n), through the (k, n) incidence matrix
        B whose row i is e_a − e_b: ∇ = Bᵀ g and Λ = Bᵀ diag(−h) B."""
        B = self._B
        return B.T @ g, (B.T * -h) @ B

    # --- fit and predict --------------------------------------------------------------------
    def fit(self, X: np.ndarray, comparisons: np.ndarray,
            bounds: tuple[np.ndarray, np.ndarray] | None = None) -> PreferenceGP:
        """Fit the MAP utilities of the n points X (n, m) to comparisons (k, 3).

        Each row (i, j, outcome) says X[i] ≻ X[j] (+1), X[j] ≻ X[i] (−1) or X[i] ≃ X[j] (0).
        ``bounds`` (lo, hi), each (m,), widen the normalisation box beyond X's own bounds: PBMORL
        passes the bounds of every objective vector seen so far (method.md), so that candidates
        that were never queried still fall inside the box.
        """
        X = check_points(X)
        c = check_comparisons(comparisons, len(X))
        if (c[:, 2] == 0).any() and self.tie_margin == 0:
            raise ValueError("indifferent answers need tie_margin > 0 (P(≃) is 0 otherwise)")
        self._n = len(X)
        self._box = UnitBox(X, bounds) if self.normalize else UnitBox.identity(X.shape[1])
        self._Xs = self._scale(X)
        # orient every strict comparison winner-first; ties keep (i, j)
        win_j = c[:, 2] == -1
        self._a = np.where(win_j, c[:, 1], c[:, 0])
        self._b = np.where(win_j, c[:, 0], c[:, 1])
        self._tie = c[:, 2] == 0
        self._B = np.zeros((len(c), self._n))
        rows = np.arange(len(c))
        np.add.at(self._B, (rows, self._a), 1.0)
        np.add.at(self._B, (rows, self._b), -1.0)
        K = self._kernel(self._Xs, self._Xs) + self.jitter * np.eye(self._n)
        self._K = K
        chol = cho_factor(K, lower=True)
        u = self._newton_map(K)
        _, g, h = self._terms(u)
        _, W = self._grad_hess(g, h)
        self._u, self._alpha, self._W = u, cho_solve(chol, u), W
        # predictive covariance factor: (I + ΛK)⁻¹ Λ, never inverting Λ
        self._M = lu_solve(lu_factor(np.eye(self._n) + W @ K), W)
        self._fitted = True
        return self

    def _newton_map(self, K: np.ndarray) -> np.ndarray:
        """The MAP utilities u (n,) under the prior covariance K (n, n): damped Newton steps on
        ψ(u) = −log p(comparisons | u) + ½ uᵀK⁻¹u (Rasmussen & Williams 2006, Alg. 3.1, with a
        halving line search); sets ``n_iter_``."""
        u = np.zeros(self._n)
        a = np.zeros(self._n)  # a = K⁻¹ u

        def objective(u_: np.ndarray, a_: np.ndarray) -> float:
            return -self._terms(u_)[0] + 0.5 * float(u_ @ a_)

        psi = objective(u, a)
        eye = np.eye(self._n)
        for it in range(1, self.max_iter + 1):
            _, g, h = self._terms(u)
            grad, W = self._grad_hess(g, h)
            # Newton: u_new = (K⁻¹ + W)⁻¹ (W u + ∇) = K (I + W K)⁻¹ (W u + ∇)
            a_new = np.linalg.solve(eye + W @ K, W @ u + grad)
            step, da = 1.0, a_new - a
            while True:
                a_try = a + step * da
                u_try = K @ a_try
                psi_try = objective(u_try, a_try)
                if psi_try <= psi + 1e-12 or step < 1e-6:
                    break
                step *= 0.5
            change = float(np.max(np.abs(u_try - u)))
            u, a, psi = u_try, a_try, psi_try
            self.n_iter_ = it
            if change < self.tol:
                break
        return u

    def log_evidence(self) -> float:
        """Laplace approximation of log p(D) at the fitted hyperparameters (Rasmussen & Williams
        2006, eq. 3.32): log p(D|u*) − ½ u*ᵀK⁻¹u* − ½ log det(I + KΛ)."""
        self._check_fitted()
        ll = self._terms(self._u)[0]
        sign, logdet = np.linalg.slogdet(np.eye(self._n) + self._K @ self._W)
        return float(ll - 0.5 * self._u @ self._alpha - 0.5 * logdet)

    @classmethod
    def by_evidence(cls, X: np.ndarray, comparisons: np.ndarray,
                    lengthscales: tuple[float, ...] = (0.1, 0.25, 0.5, 1.0),
                    outputscales: tuple[float, ...] = (1.0, 4.0, 16.0),
                    bounds: tuple[np.ndarray, np.ndarray] | None = None,
                    **kwargs: float) -> PreferenceGP:
        """The model of highest Laplace evidence over a grid of kernel hyperparameters, fitted."""
        best, best_ev = None, -np.inf
        for ell in lengthscales:
            for s2 in outputscales:
                gp = cls(lengthscale=ell, outputscale=s2, **kwargs).fit(X, comparisons, bounds)
                ev = gp.log_evidence()
                if ev > best_ev:
                    best, best_ev = gp, ev
        assert best is not None
        return best

    @property
    def map_utilities(self) -> np.ndarray:
        """The MAP utilities u* at the fitted points, (n,)."""
        self._check_fitted()
        return self._u.copy()

    def _check_fitted(self) -> None:
        if not self._fitted:
            raise RuntimeError("PreferenceGP: call fit() first")

    def predict(self, Xq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predictive mean and variance of the utility at Xq (q, m): two (q,) arrays."""
        self._check_fitted()
        Xq = np.asarray(Xq, dtype=np.float64)
        if Xq.ndim != 2 or Xq.shape[1] != self._Xs.shape[1]:
            raise ValueError(f"Xq must have shape (q, {self._Xs.shape[1]}), got {Xq.shape}")
        if not np.isfinite(Xq).all():
            raise ValueError("Xq contains NaN or inf objective vectors")
        Kq = self._kernel(self._scale(Xq), self._Xs)
        mean = Kq @ self._alpha
        var = self.outputscale - np.einsum("qn,nm,qm->q", Kq, self._M, Kq)
        return mean, np.maximum(var, 0.0)


class EvidenceSelectedGP:
    """A :class:`PreferenceGP` whose kernel hyperparameters are re-chosen by the Laplace evidence
    (:meth:`PreferenceGP.by_evidence`) at every fit; same ``fit``/``predict`` protocol."""

    def __init__(self, **kwargs: float) -> None:
        self.kwargs = kwargs
        self.model: PreferenceGP | None = None

    def fit(self, X: np.ndarray, comparisons: np.ndarray,
            bounds: tuple[np.ndarray, np.ndarray] | None = None) -> EvidenceSelectedGP:
        self.model = PreferenceGP.by_evidence(X, comparisons, bounds=bounds, **self.kwargs)
        return self

    def predict(self, Xq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.model is None:
            raise RuntimeError("EvidenceSelectedGP: call fit() first")
        return self.model.predict(Xq)
