"""Weight vectors on the probability simplex.

Das & Dennis (SIAM J. Optim. 8(3), 1998): all w with components in {0, 1/H, ..., 1} summing to 1,
N = C(H + m − 1, m − 1) of them (H = 5: 6 for m = 2, 21 for m = 3; H = 20: 21 and 231).
"""

from __future__ import annotations

from itertools import combinations
from math import comb

import numpy as np

__all__ = ["das_dennis", "check_weights"]


def das_dennis(m: int, H: int) -> np.ndarray:
    """The Das–Dennis simplex lattice, (N, m) float64, rows in lexicographic order (descending w_1).

    Args:
        m: number of objectives, ≥ 1.
        H: divisions per axis, ≥ 1.
    """
    if isinstance(m, bool) or not isinstance(m, int) or m < 1:
        raise ValueError(f"m must be an int >= 1, got {m!r}")
    if isinstance(H, bool) or not isinstance(H, int) or H < 1:
        raise ValueError(f"H must be an int >= 1, got {H!r}")
    # stars and bars: choose m − 1 bar positions among H + m − 1 slots
    rows = []
    for bars in combinations(range(H + m - 1), m - 1):
        edges = (-1, *bars, H + m - 1)
        rows.append([edges[i + 1] - edges[i] - 1 for i in range(m)])
    w = np.array(rows, dtype=np.float64) / H
    assert len(w) == comb(H + m - 1, m - 1)
    return w[np.lexsort(w.T[::-1])[::-1]]


def check_weights(w: object, m: int, *, atol: float = 1e-6) -> np.ndarray:
    """Validate weight vector(s) on the simplex; returns a float64 copy of shape (m,) or (K, m).

    Raises:
        ValueError: wrong length, negative or non-finite entries, or a sum other than 1.
    """
    arr = np.array(w, dtype=np.float64)
    if arr.ndim not in (1, 2) or arr.shape[-1] != m:
        raise ValueError(f"weights must have length {m} (shape (m,) or (K, m)), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("weights must be finite")
    if (arr < 0).any():
        raise ValueError(f"weights must be non-negative, got {arr.tolist()}")
    sums = arr.sum(axis=-1)
    if not np.allclose(sums, 1.0, atol=atol):
        raise ValueError(f"weights must sum to 1, got sums {np.atleast_1d(sums).tolist()}")
    return arr
