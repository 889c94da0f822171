"""The MMSD golden point (envs/mmsd_golden.py) against methods that do not share its derivation:
black-box search and a different optimiser over raw action schedules run through the env."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from envs import make_batched
from envs.mmsd_golden import golden_point, golden_points
from pbmorl.core.metrics import eps_bar, eps_star

T = 12
TOL = 1e-9


_SIMS: dict[int, object] = {}


def returns(actions: np.ndarray) -> np.ndarray:
    """Episode returns of open-loop schedules (n, T, 3) on MMSD-v1, one batch."""
    actions = np.asarray(actions, dtype=float).reshape(-1, T, 3)
    n = len(actions)
    if n not in _SIMS:
        _SIMS[n] = make_batched("MMSD-v1", n, seed=0)
    env = _SIMS[n]
    env.reset(seed=0)
    total = np.zeros((n, 3))
    for t in range(T):
        total += env.step(actions[:, t]).objectives
    return total


def beats(F: np.ndarray, golden: np.ndarray, order: tuple[int, ...]) -> np.ndarray:
    """Rows of F lexicographically better than ``golden`` in ``order`` (ties within TOL)."""
    better = np.zeros(len(F), bool)
    tied = np.ones(len(F), bool)
    for j in order:
        better |= tied & (F[:, j] > golden[j] + TOL)
        tied &= np.abs(F[:, j] - golden[j]) <= TOL
    return better


def test_golden_points_reach_the_hyperplanes_and_replay_in_the_env():
    g1, g2, g3 = golden_points()
    # f1 = 1 and f3 = 1 (the spec's golden hyperplanes) are attained; f2 = 1 is not attainable
    assert g1.objectives[0] == pytest.approx(1.0, abs=1e-12)
    assert g3.objectives[2] == pytest.approx(1.0, abs=1e-12)
    assert g3.objectives[0] == pytest.approx(1.0, abs=1e-12)  # lowest price: f1 = 1 too
    assert 0.7 < g2.objectives[1] < 1.0 and g2.objectives[0] == pytest.approx(0.0, abs=1e-12)
    # the values reported for the small Table 6 (3 decimals)
    np.testing.assert_allclose(g1.objectives, [1.0, 0.456, 0.0], atol=5e-4)
    np.testing.assert_allclose(g2.objectives, [0.0, 0.714, 0.0], atol=5e-4)
    np.testing.assert_allclose(g3.objectives, [1.0, 0.380, 1.0], atol=5e-4)
    for g in (g1, g2, g3):
        assert g.gap <= 1e-10 and g.actions.shape == (T, 3)
        assert (np.abs(g.actions) <= 1).all()
        # the stored schedule replays to the point through the batched simulator
        np.testing.assert_allclose(returns(g.actions[None])[0], g.objectives, atol=1e-12)
        # and its own ε is 0
        F = np.array([g.objectives])
        assert eps_star(F, g.objective, g.objectives) == pytest.approx(0.0, abs=1e-12)
    assert golden_point(0) is g1  # cached


@pytest.mark.parametrize("i", [0, 1, 2])
def test_no_random_or_nearby_schedule_beats_the_golden_point(i):
    g = golden_point(i)
    G = np.array(g.objectives)
    rng = np.random.default_rng(i)
    uniform = rng.uniform(-1, 1, size=(3000, T, 3))
    near = np.clip(g.actions[None] + rng.normal(0, 0.02, size=(3000, T, 3)), -1, 1)
    near_small = np.clip(g.actions[None] + rng.normal(0, 0.002, size=(1000, T, 3)), -1, 1)
    cand = np.concatenate([uniform, near, near_small])
    # the nearby schedules keep the golden price (a move off the band edge only loses f1 or f2)
    edge = -1.0 if i in (0, 2) else 1.0
    cand[3000:, :, 0] = edge
    F = returns(cand)
    assert not beats(F, G, g.order).any()
    assert (F[:, i] <= G[i] + TOL).all()  # nobody exceeds the preferred objective's maximum


def test_a_different_optimiser_converges_to_the_golden_value_and_not_beyond():
    """L-BFGS-B on raw actions, with the env as a black box (forward differences in one batch),
    from a random start: maximise f2 with the price free (preference f2); at λ_min (preference
    f1, where f1 = 1 forces the lowest price); and f2 + 10·f3 at λ_min (preference f3, the
    weight fills the stores). Each approaches the golden point from below."""
    rng = np.random.default_rng(5)
    h = 1e-7
    for i, free_price, w3 in ((1, True, 0.0), (0, False, 0.0), (2, False, 10.0)):
        g = golden_point(i)
        dims = 3 if free_price else 2

        def schedules(x, dims=dims):
            a = x.reshape(-1, T, dims)
            if dims == 2:
                a = np.concatenate([-np.ones(a.shape[:2] + (1,)), a], axis=2)
            return a

        def fun_grad(x, w3=w3):
            X = np.concatenate([x[None], x[None] + h * np.eye(len(x))])
            F = returns(schedules(X))
            u = F[:, 1] + w3 * F[:, 2]
            return -u[0], -(u[1:] - u[0]) / h

        x0 = rng.uniform(-0.5, 0.5, size=T * dims)
        res = minimize(fun_grad, x0, jac=True, method="L-BFGS-B",
                       bounds=[(-1, 1 - h)] * (T * dims), options={"maxiter": 500})
        F = returns(schedules(res.x))[0]
        assert not beats(F[None], np.array(g.objectives), g.order).any()
        assert F[1] <= g.objectives[1] + TOL
        if i == 2:
            assert F[2] == pytest.approx(1.0, abs=1e-6)
        assert F[1] >= g.objectives[1] - 5e-4  # it found the neighbourhood


def test_point_distance_metric_by_hand():
    F = np.array([[1.0, 0.456, 0.0], [1.0, 0.156, 0.4], [0.7, 0.456, 0.0]])
    golden = [1.0, 0.456, 0.0]
    # distances 0, sqrt(0.3² + 0.4²) = 0.5, 0.3
    assert eps_star(F, 0, golden) == pytest.approx(0.0)
    assert eps_bar(F, 0, golden) == pytest.approx((0.0 + 0.5 + 0.3) / 3)
    assert eps_star(F[1:], 0, golden) == pytest.approx(0.3)
    # a scalar golden value is still the hyperplane |g − f_i|
    assert eps_bar(F, 0, 1.0) == pytest.approx(0.1)
    with pytest.raises(ValueError, match="golden point"):
        eps_star(F, 0, [1.0, 0.5])


def test_golden_point_refuses_undefined_settings():
    with pytest.raises(ValueError, match="mmsd-v1"):
        golden_point(0, "MMSD-v1", action_mode="delta")
    with pytest.raises(ValueError, match="mmsd-v1"):
        golden_point(0, "MMSD-ref-v1")
    with pytest.raises(ValueError, match="objective"):
        golden_point(3)
    short = golden_points(horizon=3)  # other horizons are supported
    assert short[0].objectives[0] == pytest.approx(1.0) and short[0].actions.shape == (3, 3)


@pytest.mark.parametrize("objective", [0, 1, 2])
def test_polish_and_certificate_of_the_storage_qp(objective):
    """The active-set polish lands on the QP's optimum from a point near it, and the Frank–Wolfe
    certificate is inf off the polytope and bounds f2* − f2(y) from above at a feasible y."""
    from envs.mmsd import MMSDCore, _config_for
    from envs.mmsd_golden import _StorageQP

    cfg = _config_for("MMSD-v1", None, {})
    lam = cfg.lambda_band[1] if objective == 1 else cfg.lambda_band[0]
    qp = _StorageQP.build(MMSDCore(cfg, 1), cfg, lam, objective == 2)
    y_opt = np.clip(qp.solve(), qp.lb, qp.ub)
    assert qp.certify(y_opt) <= 1e-10
    # polish from the optimum nudged along the free directions keeps the active set
    rng = np.random.default_rng(objective)
    A_all, b_all = qp._rows()
    slack = b_all - A_all @ y_opt
    nudge = 1e-6 * rng.standard_normal(len(y_opt))
    active = slack <= 1e-7 * np.linalg.norm(A_all, axis=1)
    A_act = A_all[active] if qp.A_eq is None else np.concatenate([A_all[active], qp.A_eq])
    nudge -= np.linalg.pinv(A_act) @ (A_act @ nudge)  # stay on the active constraints
    y_pol = qp.polish(y_opt + nudge)
    assert qp.certify(y_pol) <= 1e-10
    assert qp.f2(y_pol) == pytest.approx(qp.f2(y_opt), abs=1e-12)
    # a feasible interior-ish point: its gap is at least the f2 it lacks
    y_mid = 0.5 * (y_opt + np.clip(qp.y0, qp.lb, qp.ub))
    if qp.certify(y_mid) < np.inf:
        assert qp.certify(y_mid) >= qp.f2(y_opt) - qp.f2(y_mid) - 1e-12
    assert qp.certify(y_opt + 10.0) == np.inf
