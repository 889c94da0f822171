"""Non-dominated filtering and the external Pareto archive (EP) of PGMORL / PBMORL.

All objectives are maximised. The EP keeps every non-dominated point it was offered; like
PGMORL's, it rejects points with a negative component (the reference point of the hypervolume is
the origin, tasks.md §7) unless ``allow_negative=True``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["nondominated_mask", "ParetoArchive", "prune_by_utility"]


def nondominated_mask(F: np.ndarray) -> np.ndarray:
    """(n,) bool mask of the points of F (n, m) that no other point dominates (maximisation).

    A point dominates another when it is ≥ in every objective and > in one. Duplicates are all
    kept.
    """
    F = np.asarray(F, dtype=np.float64)
    if F.ndim != 2:
        raise ValueError(f"F must be (n, m), got shape {F.shape}")
    if len(F) == 0:
        return np.zeros(0, dtype=bool)
    ge = (F[:, None, :] >= F[None, :, :]).all(axis=2)  # ge[i, j]: i ≥ j everywhere
    gt = (F[:, None, :] > F[None, :, :]).any(axis=2)
    dominated = (ge & gt).any(axis=0)  # some i dominates j
    return ~dominated


def prune_by_utility(mean: np.ndarray, keep_share: float = 0.85) -> np.ndarray:
    """Indices of the EP members to keep, best first: the authors' pruning (``morl/pbmorl.py``,
    every 10 rounds) takes members in decreasing predicted utility ``mean`` (n,) until
    ceil(keep_share·n) are kept, stopping at the first negative mean. Unlike the authors' loop,
    which can empty the EP when every mean is negative, the best member is always kept."""
    mean = np.asarray(mean, dtype=np.float64)
    if mean.ndim != 1:
        raise ValueError(f"mean must be (n,), got shape {mean.shape}")
    if not 0.0 < keep_share <= 1.0:
        raise ValueError(f"keep_share must be in (0, 1], got {keep_share}")
    target = int(np.ceil(keep_share * len(mean) - 1e-9))
    keep: list[int] = []
    for i in np.argsort(-mean, kind="stable"):
        if len(keep) >= target or (keep and mean[i] < 0):
            break
        keep.append(int(i))
    return np.array(keep, dtype=int)


@dataclass
class ParetoArchive:
    """The EP: non-dominated objective vectors with the weight and tag of each.

    Attributes:
        m: number of objectives.
        allow_negative: keep points with a negative component (PGMORL drops them).
    """

    m: int
    allow_negative: bool = False
    objectives: np.ndarray = field(init=False)
    weights: np.ndarray = field(init=False)
    tags: list[dict] = field(init=False, default_factory=list)

    def __post_init__(self) -> None:
        self.objectives = np.zeros((0, self.m))
        self.weights = np.zeros((0, self.m))

    def __len__(self) -> int:
        return len(self.objectives)

    def retain(self, indices: np.ndarray) -> None:
        """Keep only the members at ``indices`` (in archive order)."""
        idx = np.sort(np.asarray(indices, dtype=int))
        self.objectives = self.objectives[idx]
        self.weights = self.weights[idx]
        self.tags = [self.tags[i] for i in idx]

    def offer(self, F: np.ndarray, weights: np.ndarray,
              tags: list[dict] | None = None) -> np.ndarray:
        """Offer points F (k, m) trained on ``weights`` (k, m); returns which were admitted."""
        F = np.atleast_2d(np.asarray(F, dtype=np.float64))
        W = np.atleast_2d(np.asarray(weights, dtype=np.float64))
        if F.shape[1] != self.m or W.shape != F.shape:
            raise ValueError(f"expected F and weights of shape (k, {self.m}), got {F.shape}, "
                             f"{W.shape}")
        if not np.isfinite(F).all():
            raise ValueError("objective vectors must be finite")
        tags = tags if tags is not None else [{} for _ in range(len(F))]
        ok = np.ones(len(F), dtype=bool) if self.allow_negative else (F >= 0).all(axis=1)
        allF = np.concatenate([self.objectives, F[ok]])
        keep = nondominated_mask(allF)
        n_old = len(self.objectives)
        new_tags = [t for t, o in zip(tags, ok, strict=True) if o]
        all_tags = self.tags + new_tags
        self.objectives = allF[keep]
        self.weights = np.concatenate([self.weights, W[ok]])[keep]
        self.tags = [t for t, k in zip(all_tags, keep, strict=True) if k]
        admitted = np.zeros(len(F), dtype=bool)
        admitted[np.flatnonzero(ok)] = keep[n_old:]
        return admitted
