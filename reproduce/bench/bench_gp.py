"""Speed of the preference GP (``python -m reproduce.benchmark gp``).

Fit + predict for 40 comparisons among 80 objective vectors and 200 candidates, ours against
BoTorch's ``PairwiseGP``: its MAP utilities (its own Laplace/Newton solver) with the same fixed
hyperparameters and its posterior on the candidates, and, as BoTorch users run it, the same with
the hyperparameters fitted by ``fit_gpytorch_mll``. Best of ``repeats`` timings each.
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["bench_gp", "problem"]


def problem(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X (80, 2), comparisons (40, 3), candidates (200, 2)) with a linear hidden utility."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(0.0, 1.0, size=(80, 2))
    u = X @ np.array([0.7, 0.3])
    pairs = np.array([rng.choice(80, size=2, replace=False) for _ in range(40)])
    outcome = np.where(u[pairs[:, 0]] > u[pairs[:, 1]], 1, -1)
    return X, np.column_stack([pairs, outcome]), rng.uniform(0.0, 1.0, size=(200, 2))


def _best(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_gp(repeats: int = 20) -> dict:
    from pbmorl.preference.gp import PreferenceGP

    X, C, Xq = problem()

    def ours() -> None:
        PreferenceGP(lengthscale=0.25, outputscale=4.0, tie_margin=0.5, normalize=False
                     ).fit(X, C).predict(Xq)

    rec = {"points": 80, "comparisons": 40, "candidates": 200,
           "ours_ms": round(1e3 * _best(ours, repeats), 3)}
    try:
        import torch
        from botorch.models.pairwise_gp import PairwiseGP
        from gpytorch.kernels import RBFKernel, ScaleKernel
    except ImportError:
        rec["botorch_ms"] = None
        return rec
    winners = np.where(C[:, 2] == 1, C[:, 0], C[:, 1])
    losers = np.where(C[:, 2] == 1, C[:, 1], C[:, 0])
    Xt = torch.tensor(X, dtype=torch.float64)
    comp = torch.tensor(np.stack([winners, losers], 1), dtype=torch.long)
    Xqt = torch.tensor(Xq, dtype=torch.float64)

    def botorch() -> None:
        kernel = ScaleKernel(RBFKernel()).double()
        kernel.base_kernel.lengthscale = 0.25
        kernel.outputscale = 4.0
        model = PairwiseGP(Xt, comp, covar_module=kernel)
        model.eval()
        with torch.no_grad():
            post = model.posterior(Xqt)
            post.mean, post.variance  # noqa: B018  (materialise)

    rec["botorch_ms"] = round(1e3 * _best(botorch, max(3, repeats // 4)), 3)
    rec["speedup"] = round(rec["botorch_ms"] / rec["ours_ms"], 1)

    def botorch_fit_mll() -> None:  # what BoTorch users run: hyperparameters fitted too
        from botorch.fit import fit_gpytorch_mll
        from botorch.models.pairwise_gp import PairwiseLaplaceMarginalLogLikelihood

        model = PairwiseGP(Xt, comp)
        fit_gpytorch_mll(PairwiseLaplaceMarginalLogLikelihood(model.likelihood, model))
        model.eval()
        with torch.no_grad():
            post = model.posterior(Xqt)
            post.mean, post.variance  # noqa: B018

    rec["botorch_fit_mll_ms"] = round(1e3 * _best(botorch_fit_mll, 3), 1)
    return rec
