"""Quality metrics of an output set Π (all objectives maximised).

- ε*(Π) and ε̄(Π) (paper eq. 15, App. C.5): distance of each F(π) to the golden policy π*,
  divided by the task's ``eps_scale`` (1000 for MuJoCo: the paper reports thousands, tasks.md §5);
  ε* is the minimum and ε̄ the mean over Π. π* is either the hyperplane f_i = g of the preferred
  objective i (a scalar golden value: the distance is |g − f_i|; MuJoCo) or a golden point
  g ∈ R^m (a vector golden value: the Euclidean distance ‖F(π) − g‖₂, the paper's ‖π − π*‖₂; MMSD,
  where the hyperplanes are reached by every method, see :mod:`envs.mmsd_golden`).
- Hypervolume with the origin as reference point (PGMORL), computed by moocore.
- Sparsity as PGMORL defines it (tasks.md §7).
- The decision maker's best utility in Π.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import moocore
import numpy as np

__all__ = ["epsilon", "eps_star", "eps_bar", "hypervolume", "sparsity", "best_utility"]


def _front(F: np.ndarray) -> np.ndarray:
    F = np.asarray(F, dtype=np.float64)
    if F.ndim != 2:
        raise ValueError(f"expected an (n, m) array of objective vectors, got shape {F.shape}")
    if not np.isfinite(F).all():
        raise ValueError("objective vectors must be finite")
    return F


Golden = float | Sequence[float] | np.ndarray


def epsilon(F: np.ndarray, objective: int, golden: Golden, scale: float = 1.0) -> np.ndarray:
    """Distance of every row of F (n, m) to the golden policy, divided by ``scale``: shape (n,).

    A scalar ``golden`` is the hyperplane f_objective = golden: |golden − f_objective|. A vector
    of length m is the golden point: ‖F − golden‖₂ (``objective`` is then only range-checked).
    """
    F = _front(F)
    if not 0 <= objective < F.shape[1]:
        raise ValueError(f"objective index {objective} out of range for m = {F.shape[1]}")
    g = np.asarray(golden, dtype=np.float64)
    if g.ndim == 0:
        return np.abs(g - F[:, objective]) / scale
    if g.shape != (F.shape[1],) or not np.isfinite(g).all():
        raise ValueError(f"a golden point must be {F.shape[1]} finite values, got {golden!r}")
    return np.linalg.norm(F - g, axis=1) / scale


def eps_star(F: np.ndarray, objective: int, golden: Golden, scale: float = 1.0) -> float:
    """ε*(Π): the smallest distance to the golden hyperplane or point (eq. 15)."""
    e = epsilon(F, objective, golden, scale)
    if e.size == 0:
        raise ValueError("ε* of an empty set is undefined")
    return float(e.min())


def eps_bar(F: np.ndarray, objective: int, golden: Golden, scale: float = 1.0) -> float:
    """ε̄(Π): the mean distance to the golden hyperplane or point (eq. 15)."""
    e = epsilon(F, objective, golden, scale)
    if e.size == 0:
        raise ValueError("ε̄ of an empty set is undefined")
    return float(e.mean())


def hypervolume(F: np.ndarray, ref: np.ndarray | None = None) -> float:
    """Hypervolume dominated by F (n, m) above ``ref`` (default: the origin)."""
    F = _front(F)
    ref = np.zeros(F.shape[1]) if ref is None else np.asarray(ref, dtype=np.float64)
    above = F[(F > ref).all(axis=1)]
    if len(above) == 0:
        return 0.0
    return float(moocore.hypervolume(above, ref=ref, maximise=True))


def sparsity(F: np.ndarray) -> float:
    """PGMORL's sparsity: 1/(|P| − 1) Σ_j Σ_i (P̃_j(i+1) − P̃_j(i))², P̃_j the sorted j-th objective;
    0 for fewer than two points."""
    F = _front(F)
    if len(F) < 2:
        return 0.0
    s = np.sort(F, axis=0)
    return float((np.diff(s, axis=0) ** 2).sum() / (len(F) - 1))


def best_utility(F: np.ndarray, utility: Callable[[np.ndarray], np.ndarray]) -> float:
    """max over Π of the decision maker's utility; ``utility`` maps (n, m) to (n,)."""
    F = _front(F)
    if len(F) == 0:
        raise ValueError("best utility of an empty set is undefined")
    return float(np.max(utility(F)))
