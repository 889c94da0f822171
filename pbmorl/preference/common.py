"""What the preference models share: input checks, the unit box their inputs are scaled to, and
the winner-minus-loser differences of the strict answers."""

from __future__ import annotations

import numpy as np

__all__ = ["check_comparisons", "check_points", "UnitBox", "strict_differences"]


def check_points(X: object) -> np.ndarray:
    """X as a float64 (n, m) array with n ≥ 1 and finite entries, or a ValueError naming why."""
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2 or len(X) == 0:
        raise ValueError(f"X must be a non-empty (n, m) array, got shape {X.shape}")
    if not np.isfinite(X).all():
        raise ValueError("X contains NaN or inf objective vectors")
    return X


def check_comparisons(comparisons: object, n: int) -> np.ndarray:
    """Validate a (k, 3) integer array of rows (i, j, outcome); returns it as int64.

    Raises:
        ValueError: wrong shape or dtype, an index outside [0, n), a self-comparison, or an
            outcome other than +1 (X[i] preferred), −1 (X[j] preferred) or 0 (indifferent).
    """
    c = np.asarray(comparisons)
    if c.size == 0:
        return np.zeros((0, 3), dtype=np.int64)
    if c.ndim != 2 or c.shape[1] != 3:
        raise ValueError(f"comparisons must have shape (k, 3), got {c.shape}")
    if c.dtype.kind not in "iu":
        if c.dtype.kind == "f" and np.isfinite(c).all() and (c == np.round(c)).all():
            c = c.astype(np.int64)
        else:
            raise ValueError(f"comparisons must be integers, got dtype {c.dtype}")
    c = c.astype(np.int64)
    if (c[:, :2] < 0).any() or (c[:, :2] >= n).any():
        bad = int(np.flatnonzero(((c[:, :2] < 0) | (c[:, :2] >= n)).any(axis=1))[0])
        raise ValueError(f"comparison {bad} has an index outside [0, {n}): {c[bad].tolist()}")
    if (c[:, 0] == c[:, 1]).any():
        bad = int(np.flatnonzero(c[:, 0] == c[:, 1])[0])
        raise ValueError(f"comparison {bad} compares point {c[bad, 0]} with itself")
    if not np.isin(c[:, 2], (-1, 0, 1)).all():
        bad = int(np.flatnonzero(~np.isin(c[:, 2], (-1, 0, 1)))[0])
        raise ValueError(f"comparison {bad} has outcome {c[bad, 2]}; expected +1, -1 or 0")
    return c



class UnitBox:
    """Min-max scaling to the unit box by the bounds of X, widened by ``bounds`` (lo, hi) when
    given; a constant coordinate keeps span 1."""

    def __init__(self, X: np.ndarray, bounds: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        lo, hi = X.min(axis=0), X.max(axis=0)
        if bounds is not None:
            lo = np.minimum(lo, np.asarray(bounds[0], dtype=np.float64))
            hi = np.maximum(hi, np.asarray(bounds[1], dtype=np.float64))
        span = hi - lo
        self.lo, self.span = lo, np.where(span > 0, span, 1.0)

    @classmethod
    def identity(cls, m: int) -> UnitBox:
        box = cls.__new__(cls)
        box.lo, box.span = np.zeros(m), np.ones(m)
        return box

    def __call__(self, X: np.ndarray) -> np.ndarray:
        return (np.asarray(X, dtype=np.float64) - self.lo) / self.span


def strict_differences(Xs: np.ndarray, comparisons: np.ndarray) -> np.ndarray:
    """Winner minus loser, (k', m), for the comparisons that are not ties."""
    strict = comparisons[comparisons[:, 2] != 0]
    return (Xs[strict[:, 0]] - Xs[strict[:, 1]]) * strict[:, 2:3]
