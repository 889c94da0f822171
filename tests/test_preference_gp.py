"""The probit preference GP against analytic cases and independent numerical checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.stats import norm

from pbmorl.preference.gp import PreferenceGP


def neg_log_posterior(u, X, C, ell, s2, delta, jitter=1e-6):
    """Eq. 4 written out independently (normalize=False)."""
    d2 = ((X[:, None, :] - X[None, :, :]) ** 2).sum(-1)
    K = s2 * np.exp(-0.5 * d2 / ell**2) + jitter * np.eye(len(X))
    nll = 0.0
    for i, j, o in C:
        diff = u[i] - u[j]
        if o == 1:
            nll -= np.log(norm.cdf((diff - delta) / np.sqrt(2)))
        elif o == -1:
            nll -= np.log(norm.cdf((-diff - delta) / np.sqrt(2)))
        else:
            nll -= np.log(norm.cdf((delta - diff) / np.sqrt(2))
                          - norm.cdf((-delta - diff) / np.sqrt(2)))
    return nll + 0.5 * u @ np.linalg.solve(K, u)


def test_two_point_analytic_map():
    """Two points, k(x1, x2) = c, one comparison x1 ≻ x2. By symmetry u2 = −u1 = −t, and the
    stationarity of eq. 4 gives t/(s²(1 − ρ)) = φ(z)/Φ(z)/√2 with z = 2t/√2, ρ = c/s²."""
    ell, s2 = 1.0, 1.0
    X = np.array([[0.0], [1.0]])
    rho = np.exp(-0.5)
    gp = PreferenceGP(lengthscale=ell, outputscale=s2, tie_margin=0.0, normalize=False,
                      jitter=1e-10).fit(X, np.array([[0, 1, 1]]))

    def stationarity(t):
        z = 2 * t / np.sqrt(2)
        return t / (s2 * (1 - rho)) - norm.pdf(z) / norm.cdf(z) / np.sqrt(2)

    t = brentq(stationarity, 1e-9, 10.0)
    np.testing.assert_allclose(gp.map_utilities, [t, -t], rtol=1e-6)


def test_gradient_of_eq4_vanishes_at_the_map():
    rng = np.random.default_rng(0)
    X = rng.uniform(size=(12, 2))
    C = np.array([[0, 1, 1], [2, 3, -1], [4, 5, 0], [1, 6, 1], [7, 8, 0], [9, 10, -1],
                  [11, 0, 1], [3, 4, 1], [5, 6, -1]])
    ell, s2, delta = 0.4, 2.0, 0.3
    gp = PreferenceGP(lengthscale=ell, outputscale=s2, tie_margin=delta, normalize=False)
    u = gp.fit(X, C).map_utilities
    h = 1e-5
    grad = np.zeros_like(u)
    for k in range(len(u)):  # central finite differences of the independent eq. 4
        e = np.zeros_like(u)
        e[k] = h
        grad[k] = (neg_log_posterior(u + e, X, C, ell, s2, delta)
                   - neg_log_posterior(u - e, X, C, ell, s2, delta)) / (2 * h)
    assert np.abs(grad).max() < 1e-4
    # and it is a minimum: random perturbations increase eq. 4
    base = neg_log_posterior(u, X, C, ell, s2, delta)
    for _ in range(5):
        assert neg_log_posterior(u + 1e-2 * rng.normal(size=u.shape), X, C, ell, s2,
                                 delta) > base


def test_tie_pulls_utilities_together():
    X = np.array([[0.0], [0.5], [1.0]])
    strict = np.array([[0, 2, 1], [1, 2, 1]])
    a = PreferenceGP(lengthscale=1.0, normalize=False).fit(X, strict).map_utilities
    with_tie = np.vstack([strict, [[0, 1, 0]] * 3])
    b = PreferenceGP(lengthscale=1.0, normalize=False).fit(X, with_tie).map_utilities
    assert abs(b[0] - b[1]) < abs(a[0] - a[1])


def test_predictions_at_training_points():
    rng = np.random.default_rng(1)
    X = rng.uniform(0, 100, size=(8, 2))
    u_true = X[:, 0]
    C = [[i, j, 1 if u_true[i] > u_true[j] else -1] for i in range(8) for j in range(i + 1, 8)]
    gp = PreferenceGP().fit(X, np.array(C))
    mean, var = gp.predict(X)
    np.testing.assert_allclose(mean, gp.map_utilities, rtol=1e-6, atol=1e-6)
    far_mean, far_var = gp.predict(np.array([[1e4, 1e4]]))  # far outside: back to the prior
    assert (var < far_var[0]).all() and far_var[0] == pytest.approx(4.0, rel=1e-6)
    assert abs(far_mean[0]) < 1e-6
    assert np.argsort(mean).tolist() == np.argsort(u_true).tolist()


def test_variance_formula_matches_the_direct_form_when_lambda_is_regular():
    """σ² = k** − k*ᵀ(K + Λ⁻¹)⁻¹k* where Λ happens to be invertible: with a prior point that is
    linked to every other (a star), Λ is still singular, so add a tiny ridge to compare."""
    rng = np.random.default_rng(2)
    X = rng.uniform(size=(5, 2))
    C = np.array([[0, 1, 1], [1, 2, 1], [2, 3, -1], [3, 4, 1], [0, 4, -1]])
    gp = PreferenceGP(normalize=False, lengthscale=0.5, outputscale=1.0, tie_margin=0.0)
    gp.fit(X, C)
    Xq = rng.uniform(size=(4, 2))
    _, var = gp.predict(Xq)
    K = gp._K
    W = gp._W + 1e-9 * np.eye(5)
    kq = gp._kernel(Xq, X)
    direct = 1.0 - np.einsum("qn,nm,qm->q", kq, np.linalg.inv(K + np.linalg.inv(W)), kq)
    np.testing.assert_allclose(var, direct, atol=1e-6)


@pytest.mark.parametrize(("C", "match"), [
    (np.array([[0, 5, 1]]), "outside"), (np.array([[1, 1, 1]]), "itself"),
    (np.array([[0, 1, 2]]), "outcome"), (np.array([[0, 1]]), "shape"),
    (np.array([[0.5, 1, 1]]), "integers")])
def test_bad_comparisons_are_refused(C, match):
    with pytest.raises(ValueError, match=match):
        PreferenceGP().fit(np.zeros((3, 2)), C)


def test_nan_inputs_and_ties_without_margin_are_refused():
    with pytest.raises(ValueError, match="NaN"):
        PreferenceGP().fit(np.array([[0.0, np.nan], [1.0, 1.0]]), np.array([[0, 1, 1]]))
    with pytest.raises(ValueError, match="tie_margin"):
        PreferenceGP(tie_margin=0.0).fit(np.eye(2), np.array([[0, 1, 0]]))
    with pytest.raises(RuntimeError, match="fit"):
        PreferenceGP().predict(np.zeros((1, 2)))


def test_agrees_with_botorch_pairwise_gp_on_tie_free_data():
    """Same fixed hyperparameters, inputs already in the unit box (normalize=False). BoTorch's
    PairwiseGP writes the probit as Φ(Δ/√2) too, but clamps its argument to ±3 (no effect when
    the utilities stay small, as here) and adds its own jitter."""
    torch = pytest.importorskip("torch")
    botorch_models = pytest.importorskip("botorch.models.pairwise_gp")
    from gpytorch.kernels import RBFKernel, ScaleKernel

    rng = np.random.default_rng(3)
    X = rng.uniform(size=(10, 2))
    u_true = X @ np.array([0.7, 0.3])
    pairs = [(i, j) for i in range(10) for j in range(i + 1, 10)][:15]
    C = np.array([[i, j, 1 if u_true[i] > u_true[j] else -1] for i, j in pairs])
    ell, s2 = 0.5, 1.0
    ours = PreferenceGP(lengthscale=ell, outputscale=s2, tie_margin=0.0, normalize=False,
                        jitter=1e-6).fit(X, C)
    winners = np.where(C[:, 2] == 1, C[:, 0], C[:, 1])
    losers = np.where(C[:, 2] == 1, C[:, 1], C[:, 0])
    kernel = ScaleKernel(RBFKernel(ard_num_dims=None))
    kernel.base_kernel.lengthscale = ell
    kernel.outputscale = s2
    model = botorch_models.PairwiseGP(
        torch.tensor(X, dtype=torch.float64),
        torch.tensor(np.stack([winners, losers], 1), dtype=torch.long),
        covar_module=kernel.double(),
    )
    model.eval()
    utilities = model.utility.detach().numpy()
    # measured: 1.3e-6 on u*, 8e-7 on the mean, 2e-7 on the variance (both add jitter 1e-6)
    np.testing.assert_allclose(ours.map_utilities, utilities, atol=1e-4)
    Xq = rng.uniform(size=(6, 2))
    mean, var = ours.predict(Xq)
    post = model.posterior(torch.tensor(Xq, dtype=torch.float64))
    np.testing.assert_allclose(mean, post.mean.detach().numpy().ravel(), atol=1e-4)
    np.testing.assert_allclose(var, post.variance.detach().numpy().ravel(), atol=1e-4)


def test_laplace_evidence_formula_and_selection():
    rng = np.random.default_rng(4)
    X = rng.uniform(size=(9, 2))
    u = X[:, 0]
    C = np.array([[i, j, 1 if u[i] > u[j] else -1] for i in range(9) for j in range(i + 1, 9)
                  if (i + j) % 2])
    gp = PreferenceGP(lengthscale=0.5, outputscale=2.0, tie_margin=0.0, normalize=False).fit(X, C)
    # independent form: −½ log|K| − ½ log|K⁻¹ + Λ| instead of −½ log|I + KΛ|
    K, W, us = gp._K, gp._W, gp.map_utilities
    ll = sum(np.log(norm.cdf((us[a] - us[b]) * o / np.sqrt(2))) for a, b, o in C)
    expect = (ll - 0.5 * us @ np.linalg.solve(K, us) - 0.5 * np.linalg.slogdet(K)[1]
              - 0.5 * np.linalg.slogdet(np.linalg.inv(K) + W)[1])
    assert gp.log_evidence() == pytest.approx(expect, rel=1e-6)
    grid = {(ell, s2): PreferenceGP(lengthscale=ell, outputscale=s2, tie_margin=0.0,
                                    normalize=False).fit(X, C).log_evidence()
            for ell in (0.1, 0.5) for s2 in (1.0, 8.0)}
    best = PreferenceGP.by_evidence(X, C, (0.1, 0.5), (1.0, 8.0), tie_margin=0.0,
                                    normalize=False)
    assert (best.lengthscale, best.outputscale) == max(grid, key=grid.get)


def test_bounds_widen_the_normalisation_box():
    """One query between two points of a wide front: with the bounds of every vector seen, an
    unqueried candidate far along the preferred objective is ranked above the worst one
    (with the queried points' own box it would sit outside and get the prior mean 0)."""
    front = np.array([[500.0, 2400.0], [900.0, 2000.0], [1300.0, 1600.0], [1700.0, 1200.0],
                      [2100.0, 900.0], [2400.0, 600.0]])
    X = front[[2, 3]]
    C = np.array([[1, 0, 1]])  # (1700, 1200) ≻ (1300, 1600): the DM prefers f1
    narrow = PreferenceGP().fit(X, C)
    wide = PreferenceGP().fit(X, C, bounds=(front.min(0), front.max(0)))
    m_narrow, _ = narrow.predict(front[[0, 5]])
    m_wide, _ = wide.predict(front[[0, 5]])
    assert abs(m_narrow[1]) < 1e-3  # the lookup-table failure the bounds avoid
    assert m_wide[1] > m_wide[0]
