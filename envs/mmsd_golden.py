"""The MMSD golden *point*: the exact lexicographic optimum of ``mmsd-v1``, per preferred objective.

Why a point. On ``MMSD-v1`` the golden hyperplanes f1 = 1 and f3 = 1 of ``shared/spec/mmsd.md``
§7 are reached by every method at the small budget (the lowest price at every step gives f1 = 1,
charging both stores full gives f3 = 1), so ε measured against them is 0.000 everywhere and the
rows do not discriminate. The golden policy π* of a DM preferring f_i is therefore taken as the
attainable objective vector that maximises f_i, then the other objectives in index order
(i = 1: f1, f2, f3; i = 2: f2, f1, f3; i = 3: f3, f1, f2): the extreme Pareto point on the
preferred side. :func:`golden_point` computes it exactly on the deterministic model.

How (``mmsd.md`` §6, level actions, s(0) = l):

- Reachable set. Write Δ_k(t) = p_k^g(t) − n_k(t) for the stores k = 1, 2. The action maps onto
  p_k^g ∈ [lo_k, hi_k] exactly, and that interval is Δ_k ∈ [max(l_k − s_k, −c_k, −n_k),
  min(u_k − s_k, c_k)], so the attainable trajectories are the schedules (λ(t), Δ(t)) with λ in
  the band, |Δ_k| ≤ c_k, Δ_k ≥ −n_k and l ≤ s ≤ u: a polytope in Δ for every price schedule. The
  model is deterministic, so closed-loop policies reach nothing an open-loop schedule cannot.
- f1 depends on the price only, through C_t(λ), which is strictly decreasing in λ on the band
  (checked on a fine grid for the configuration at hand): f1 = 1 exactly when λ(t) = λ_min at
  every t, and f1 = 0 at λ_max (both are grid points of the normalisation bounds).
- f2 = Σ_t (G(λ, P_t) − G_lo(t)) / (G_hi(t) − G_lo(t)) / T with P_t = N_t(λ) + Δ_1 + Δ_2 and
  G = λP − βP². With λ fixed at a band edge the clip in the reward never acts (the bounds are
  attained there), so f2 is a strictly concave quadratic in (P_t) and maximising it over the
  polytope is a convex QP. dG/dλ = P + (λ − 2βP)·N'(λ) > 0 whenever P > λ_max/(2β) and N is
  non-increasing in λ (checked), and the Δ-polytope does not depend on λ while n_k ≥ c_k
  (checked), so the f2-optimum has λ = λ_max at every step.
- f3 = (S(T) − S_l)/(S_u − S_l) is linear in Δ; its maximum fills each store as far as the ramp
  allows (s_k(T) = l_k + min(u_k − l_k, T·c_k)), at any price.

Hence, per preference: i = 1: λ ≡ λ_min, then max f2 (QP); i = 2: λ ≡ λ_max (f1 = 0), then
max f2 (QP); i = 3: stores full at T, λ ≡ λ_min (f1 = 1), then max f2 (QP with the terminal
equality). The last key is then determined: f2 is strictly concave in P, so the optimal P_t and
with them S(T) are unique. The QP is solved by SLSQP and certified: the Frank–Wolfe gap
max_x ∇f(x̂)·(x − x̂) over the polytope (an LP, HiGHS) bounds f2* − f2(x̂) from above because f2 is
concave; it is required to be below 1e-10. The schedule is replayed through
:class:`envs.mmsd.MMSDCore`, and the replayed returns are the golden point.

Units. The point is in the objectives' own units, the episode returns of ``MMSD-v1``, each of
which lies in [0, 1] by construction (§6 step 5): the returns are already normalised by their
ranges, so no further scaling is applied. The ε of a policy is its Euclidean distance to the point
(:func:`pbmorl.core.metrics.epsilon` with a vector golden value), the paper's ε* = min ‖π − π*‖₂.

Only ``MMSD-v1`` (preset ``mmsd-v1``) with level actions and deterministic s(0) is covered; the
``mmsd-ref`` preset has no ε (its golden value is None in :mod:`envs.registry`), and the delta
action mode and a random s(0) change the reachable set (ValueError).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import linprog, minimize

from envs.mmsd import L_STORE, U_STORE, MMSDConfig, MMSDCore, _config_for, _h

__all__ = ["GoldenPoint", "golden_point", "golden_points", "GAP_TOLERANCE"]

GAP_TOLERANCE = 1e-10  # certified bound on the QP's suboptimality (f2 units)
_ORDERS = {0: (0, 1, 2), 1: (1, 0, 2), 2: (2, 0, 1)}


@dataclass(frozen=True)
class GoldenPoint:
    """The golden point of one preference.

    Attributes:
        objective: the preferred objective i (0-based).
        order: the lexicographic order of the objectives (i first, then the others).
        objectives: F(π*), the replayed episode returns (each in [0, 1]).
        actions: the open-loop action schedule (T × 3, in [−1, 1]) that attains it.
        price: λ(t), t = 1..T.
        storage: s_1(t), s_2(t) after each step (T × 2, in the spec's storage units).
        gap: the certified Frank–Wolfe gap of the f2 QP (an upper bound on how much f2 could
            still improve given the earlier keys).
    """

    objective: int
    order: tuple[int, ...]
    objectives: tuple[float, ...]
    actions: np.ndarray
    price: tuple[float, ...]
    storage: np.ndarray
    gap: float


def _hashable(value: Any) -> Any:
    if isinstance(value, list | tuple):
        return tuple(_hashable(v) for v in value)
    return value


def golden_point(objective: int, task_id: str = "MMSD-v1", **options: Any) -> GoldenPoint:
    """The golden point of a DM preferring objective ``objective`` (0-based) on ``task_id``.

    Args:
        objective: 0, 1 or 2.
        task_id: an MMSD task whose preset is ``mmsd-v1`` (``"MMSD-v1"``).
        **options: :class:`envs.mmsd.MMSDConfig` fields, as a run's ``env_options``.

    Raises:
        ValueError: another preset, delta actions, a random s(0), an objective out of range, or a
            configuration for which the structural checks of the module docstring fail.
    """
    key = tuple(sorted((k, _hashable(v)) for k, v in options.items()))
    return _golden_cached(int(objective), task_id, key)


def golden_points(task_id: str = "MMSD-v1", **options: Any) -> tuple[GoldenPoint, ...]:
    """The golden points of the three preferences, f1..f3."""
    return tuple(golden_point(i, task_id, **options) for i in range(3))


@functools.lru_cache(maxsize=64)
def _golden_cached(objective: int, task_id: str, key: tuple) -> GoldenPoint:
    options = {k: (tuple(v) if isinstance(v, tuple) else v) for k, v in key}
    cfg = _config_for(task_id, None, options)
    if cfg.preset != "mmsd-v1" or cfg.action_mode != "level" or cfg.random_initial_storage:
        raise ValueError(f"{task_id}: the golden point is defined for preset mmsd-v1 with level "
                         "actions and s(0) = l only")
    if objective not in _ORDERS:
        raise ValueError(f"objective must be 0, 1 or 2, got {objective}")
    if not cfg.beta > 0:
        raise ValueError("the golden point needs β > 0 (a strictly concave grid value)")
    core = MMSDCore(cfg, 1)
    _check_structure(core, cfg, need_price_argument=objective == 1)
    T = cfg.horizon
    lam = cfg.lambda_band[1] if objective == 1 else cfg.lambda_band[0]
    full = objective == 2
    delta, gap = _max_grid_value(core, cfg, lam, full)
    if gap > GAP_TOLERANCE:
        raise ValueError(f"the f2 QP is certified only to a gap of {gap:.3g} "
                         f"(> {GAP_TOLERANCE:g})")
    actions, F, storage = _replay(cfg, lam, delta)
    return GoldenPoint(objective, _ORDERS[objective], tuple(float(f) for f in F), actions,
                       (float(lam),) * T, storage, float(gap))


def _demand(core: MMSDCore, t: np.ndarray, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """p^d and n = p^d − v, shape (len(lam), len(t), 3)."""
    pd = (1.0 + _h(lam.ravel()))[:, None, :] * core.base[t][None]
    return pd, pd - core.renew[t][None]


def _check_structure(core: MMSDCore, cfg: MMSDConfig, need_price_argument: bool) -> None:
    """The monotonicity facts the module docstring relies on, on a 2001-point price grid."""
    t = np.arange(1, cfg.horizon + 1)
    lo, hi = cfg.lambda_band
    grid = np.linspace(lo, hi, 2001)
    pd, n = _demand(core, t, grid)
    consumer = (core.utility_v1(pd) - grid[:, None, None] * pd).sum(axis=2)
    if not (np.diff(consumer, axis=0) < 0).all():
        raise ValueError("C_t(λ) is not strictly decreasing on the band: f1's maximiser is not "
                         "λ_min at every step")
    if need_price_argument:
        ramp = np.array(cfg.ramp)
        N = n[:, :, 0] + n[:, :, 1] + np.maximum(n[:, :, 2], 0.0)
        if not (np.diff(N, axis=0) <= 1e-12).all():
            raise ValueError("the net load N_t(λ) is not non-increasing in λ")
        if not (n[:, :, :2] >= ramp).all():
            raise ValueError("n_k < c_k somewhere: the feasible storage moves depend on λ")
        if not (N[-1] - ramp.sum() > hi / (2 * cfg.beta)).all():
            raise ValueError("P can fall below λ_max/(2β): G need not increase with λ")


def _max_grid_value(core: MMSDCore, cfg: MMSDConfig, lam: float, full: bool
                    ) -> tuple[np.ndarray, float]:
    """max f2 over the storage moves Δ (T × 2) at a constant price; returns Δ and the gap."""
    qp = _StorageQP.build(core, cfg, lam, full)
    y = np.clip(qp.solve(), qp.lb, qp.ub)
    best, gap = y, qp.certify(y)
    for _ in range(3):
        if gap <= GAP_TOLERANCE * 1e-3:
            break
        cand = qp.polish(best)
        cand_gap = qp.certify(cand)
        if cand_gap >= gap:
            break
        best, gap = cand, cand_gap
    T, c = cfg.horizon, qp.c
    return np.stack([best[:T] * c[0], best[T:] * c[1]], axis=1), gap


@dataclass(frozen=True)
class _StorageQP:
    """max f2 at a constant price as a QP in y = Δ_k / c_k, stacked (k = 1 then k = 2), each
    y_j in [max(−1, −n_k/c_k), 1]: A_ub y ≤ b_ub keeps each store within [l_k, u_k], and with
    ``full`` A_eq y = b_eq fills the stores as far as the ramp allows. Shapes: y (2T,)."""

    lam: float
    beta: float
    N: np.ndarray  # net load N_t(λ), (T,)
    w: np.ndarray  # 1 / ((G_hi − G_lo) T), (T,)
    g_lo: np.ndarray  # G_lo(t), (T,)
    c: np.ndarray  # ramp c_k, (2,)
    A_ub: np.ndarray
    b_ub: np.ndarray
    A_eq: np.ndarray | None
    b_eq: np.ndarray | None
    bounds: list[tuple[float, float]]
    y0: np.ndarray

    @classmethod
    def build(cls, core: MMSDCore, cfg: MMSDConfig, lam: float, full: bool) -> _StorageQP:
        T = cfg.horizon
        t = np.arange(1, T + 1)
        c = np.array(cfg.ramp)
        cap = U_STORE - L_STORE
        _, n = _demand(core, t, np.array([lam]))
        n = n[0]
        N = n[:, 0] + n[:, 1] + np.maximum(n[:, 2], 0.0)
        g_lo, g_hi = core.g_lo[t], core.g_hi[t]
        w = 1.0 / ((g_hi - g_lo) * T)
        lower = np.tril(np.ones((T, T)))
        blocks_ub, rhs_ub = [], []  # A_ub y ≤ b_ub: s_k − l_k ≥ 0 and ≤ u_k − l_k
        for k in range(2):
            sel = np.zeros((T, 2 * T))
            sel[:, k * T:(k + 1) * T] = c[k] * lower
            rows = T - 1 if full else T  # with the terminal equality the last upper row is implied
            blocks_ub += [-sel, sel[:rows]]
            rhs_ub += [np.zeros(T), np.full(rows, cap[k])]
        bounds = [(max(-1.0, -n[j % T, j // T] / c[j // T]), 1.0) for j in range(2 * T)]
        A_eq = b_eq = None
        y0 = np.zeros(2 * T)
        if full:
            target = np.minimum(cap, T * c)  # as full as the ramp allows
            A_eq = np.zeros((2, 2 * T))
            A_eq[0, :T], A_eq[1, T:] = c[0], c[1]
            b_eq = target
            y0 = np.concatenate([np.full(T, target[0] / (T * c[0])),
                                 np.full(T, target[1] / (T * c[1]))])
        return cls(lam, cfg.beta, N, w, g_lo, c, np.concatenate(blocks_ub),
                   np.concatenate(rhs_ub), A_eq, b_eq, bounds, y0)

    @property
    def T(self) -> int:
        return len(self.N)

    @property
    def lb(self) -> np.ndarray:
        return np.array([b[0] for b in self.bounds])

    @property
    def ub(self) -> np.ndarray:
        return np.ones(2 * self.T)

    def f2(self, y: np.ndarray) -> float:
        P = self.N + y[:self.T] * self.c[0] + y[self.T:] * self.c[1]
        return float(((self.lam * P - self.beta * P * P - self.g_lo) * self.w).sum())

    def grad(self, y: np.ndarray) -> np.ndarray:
        P = self.N + y[:self.T] * self.c[0] + y[self.T:] * self.c[1]
        g = (self.lam - 2.0 * self.beta * P) * self.w
        return np.concatenate([g * self.c[0], g * self.c[1]])

    def solve(self) -> np.ndarray:
        """SLSQP's maximiser (not yet certified)."""
        A_ub, b_ub, A_eq, b_eq = self.A_ub, self.b_ub, self.A_eq, self.b_eq
        cons: list[dict[str, Any]] = [{"type": "ineq", "fun": lambda y: b_ub - A_ub @ y,
                                       "jac": lambda y: -A_ub}]
        if A_eq is not None:
            cons.append({"type": "eq", "fun": lambda y: A_eq @ y - b_eq,
                         "jac": lambda y: A_eq})
        res = minimize(lambda y: -self.f2(y), self.y0, jac=lambda y: -self.grad(y),
                       bounds=self.bounds, constraints=cons, method="SLSQP",
                       options={"ftol": 1e-16, "maxiter": 2000})
        return res.x

    def _rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Every inequality as a row a·y ≤ b (bounds included), for the certificate and polish."""
        eye = np.eye(2 * self.T)
        return (np.concatenate([self.A_ub, eye, -eye]),
                np.concatenate([self.b_ub, self.ub, -self.lb]))

    def certify(self, y: np.ndarray) -> float:
        """The Frank–Wolfe gap at y (inf if y is infeasible)."""
        A_all, b_all = self._rows()
        viol = max(float((A_all @ y - b_all).max()),
                   float(np.abs(self.A_eq @ y - self.b_eq).max()) if self.A_eq is not None
                   else 0.0)
        if viol > 1e-9:
            return np.inf
        g = self.grad(y)
        lp = linprog(-g, A_ub=self.A_ub, b_ub=self.b_ub, A_eq=self.A_eq, b_eq=self.b_eq,
                     bounds=self.bounds, method="highs")
        if lp.status != 0:
            raise ValueError(f"the certificate LP failed: {lp.message}")
        return max(0.0, float(-lp.fun - g @ y))

    def polish(self, y: np.ndarray) -> np.ndarray:
        """Solve the KKT system on the constraints active at y (an exact active-set step)."""
        T, c, w = self.T, self.c, self.w
        M = np.concatenate([c[0] * np.eye(T), c[1] * np.eye(T)], axis=1)  # y → Δ_1 + Δ_2
        hess = 2.0 * self.beta * M.T @ (w[:, None] * M)  # −∇²f2
        g0 = M.T @ (w * (self.lam - 2.0 * self.beta * self.N))  # ∇f2 at y = 0
        A_all, b_all = self._rows()
        norms = np.linalg.norm(A_all, axis=1)
        active = (b_all - A_all @ y) <= 1e-7 * norms
        full = self.A_eq is not None
        rows = [A_all[active]] + ([self.A_eq] if full else [])
        rhs = [b_all[active]] + ([self.b_eq] if full else [])
        A_w, b_w = np.concatenate(rows), np.concatenate(rhs)
        k = len(A_w)
        kkt = np.block([[hess, A_w.T], [A_w, np.zeros((k, k))]])
        sol = np.linalg.lstsq(kkt, np.concatenate([g0, b_w]), rcond=None)[0]
        return sol[:2 * T]


def _replay(cfg: MMSDConfig, lam: float, delta: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run the schedule (constant λ, storage moves Δ) through the env's core: actions, returns,
    storage levels."""
    core = MMSDCore(cfg, 1)
    core.reset(np.array([0]), [np.random.default_rng(0)])
    lo_lam, hi_lam = cfg.lambda_band
    a0 = 2.0 * (lam - lo_lam) / (hi_lam - lo_lam) - 1.0
    ramp = np.array(cfg.ramp)
    actions, storage, total = [], [], np.zeros(3)
    for step in range(cfg.horizon):
        t = step + 1
        pd = (1.0 + _h(np.array([lam]))[0]) * core.base[t]
        n = (pd - core.renew[t])[:2]
        s = core.s[0]
        lo = np.maximum.reduce([L_STORE - s + n, n - ramp, np.zeros(2)])
        hi = np.maximum(lo, np.minimum(U_STORE - s + n, n + ramp))
        p = np.clip(n + delta[step], lo, hi)
        a12 = np.where(hi > lo, 2.0 * (p - lo) / np.where(hi > lo, hi - lo, 1.0) - 1.0, 0.0)
        a = np.concatenate([[a0], np.clip(a12, -1.0, 1.0)])
        _, obj, _, _ = core.step(a[None])
        total += obj[0]
        actions.append(a)
        storage.append(core.s[0].copy())
    return np.array(actions), total, np.array(storage)
