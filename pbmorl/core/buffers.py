"""PGMORL's performance buffers (Xu et al., ICML 2020, §4.3; ``morl/population_2d.py``): the
population of stored policies that PGMORL and PBMORL's translation draw their next tasks from.

Objective space is cut into directions: for m = 2, ``n_directions`` (100) angular buckets over
[0, π/2]; for m ≥ 3, the Das–Dennis directions of H = 19 (210 for m = 3), a point going to the
direction of largest cosine. Each bucket keeps the ``size`` (2) points farthest from the origin.
Points with a component ≤ 0 are ignored (PGMORL's reference point is the origin). An entry
carries a payload (a policy's snapshot, its weight, its id); :meth:`admits` tells before a
payload is built whether a point would enter, so callers only copy the policies that are kept.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from pbmorl.core.weights import das_dennis

__all__ = ["PerformanceBuffers"]


class PerformanceBuffers:
    """Buckets by direction in objective space, each keeping the ``size`` points farthest from
    the origin, with a payload per entry.

    Args:
        m: number of objectives.
        size: points kept per bucket (PGMORL's ``pbuffer_size``, 2).
        n_directions: buckets for m = 2 (PGMORL's ``pbuffer_num``, 100).
    """

    def __init__(self, m: int, size: int = 2, n_directions: int = 100) -> None:
        if size < 1 or n_directions < 1:
            raise ValueError(f"need size >= 1 and n_directions >= 1, got {size}, {n_directions}")
        self.m, self.size, self.n_directions = m, size, n_directions
        self.directions = None if m == 2 else das_dennis(m, 19)  # 210 for m = 3
        if self.directions is not None:
            self.directions = self.directions / np.linalg.norm(self.directions, axis=1,
                                                               keepdims=True)
        self.buckets: dict[int, list[tuple[np.ndarray, Any]]] = {}

    def __len__(self) -> int:
        return sum(len(v) for v in self.buckets.values())

    def bucket(self, F: np.ndarray) -> int:
        """The bucket of a point F (m,) with positive components."""
        if self.m == 2:
            theta = np.arctan2(F[1], F[0])
            n = self.n_directions
            return int(min(n - 1, max(0, theta / (np.pi / 2) * n)))
        return int(np.argmax(self.directions @ (F / np.linalg.norm(F))))

    def admits(self, F: np.ndarray) -> bool:
        """Whether :meth:`insert` would keep F (m,) now."""
        F = np.asarray(F, float)
        if (F <= 0).any():
            return False
        entries = self.buckets.get(self.bucket(F), [])
        if len(entries) < self.size:
            return True
        return float(np.linalg.norm(F)) > float(np.linalg.norm(entries[-1][0]))

    def insert(self, F: np.ndarray, payload: Any | Callable[[], Any]) -> bool:
        """Insert F (m,) with ``payload`` (or with ``payload()`` when it is callable, called only
        if F is kept); returns whether F was kept."""
        if not self.admits(F):
            return False
        value = payload() if callable(payload) else payload
        entries = self.buckets.setdefault(self.bucket(np.asarray(F, float)), [])
        entries.append((np.asarray(F, float).copy(), value))
        entries.sort(key=lambda e: -float(np.linalg.norm(e[0])))  # stable: older first on ties
        del entries[self.size:]
        return any(e[1] is value for e in entries)

    def entries(self) -> list[tuple[np.ndarray, Any]]:
        """Every (F, payload), bucket by bucket, each bucket farthest first."""
        return [e for k in sorted(self.buckets) for e in self.buckets[k]]
