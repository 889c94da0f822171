"""Running normalisers, one set of statistics per population slot (PGMORL's VecNormalize).

- Observations: running mean/std, ``(x − mean)/sqrt(var + ε)`` clipped to ±10.
- Objectives: each reward component is divided by the running std of its own discounted return,
  with no mean subtracted, clipped to ±10 (tasks.md §7).

Statistics follow OpenAI baselines' ``RunningMeanStd`` (initial count 1e-4) and the parallel
variance update of Chan et al. (1979).
"""

from __future__ import annotations

import numpy as np

__all__ = ["RunningMeanStd", "ObsNormalizer", "ReturnNormalizer"]


class RunningMeanStd:
    """K independent running means and variances over vectors of size d.

    Attributes:
        mean, var: (K, d) float64. count: (K,) float64.
    """

    def __init__(self, K: int, d: int, epsilon: float = 1e-4) -> None:
        self.mean = np.zeros((K, d))
        self.var = np.ones((K, d))
        self.count = np.full(K, epsilon)

    def update(self, x: np.ndarray) -> None:
        """Fold a batch x (K, n, d) into each slot's statistics."""
        n = x.shape[1]
        batch_mean = x.mean(axis=1)
        batch_var = x.var(axis=1)
        delta = batch_mean - self.mean
        total = self.count + n
        self.mean = self.mean + delta * (n / total)[:, None]
        m2 = (self.var * self.count[:, None] + batch_var * n
              + delta**2 * (self.count * n / total)[:, None])
        self.var = m2 / total[:, None]
        self.count = total

    def copy_slot(self, src: int, dst: int) -> None:
        self.mean[dst] = self.mean[src]
        self.var[dst] = self.var[src]
        self.count[dst] = self.count[src]

    def state(self, k: int) -> dict[str, np.ndarray]:
        return {"mean": self.mean[k].copy(), "var": self.var[k].copy(),
                "count": np.array(self.count[k])}

    def load_state(self, k: int, state: dict[str, np.ndarray]) -> None:
        self.mean[k], self.var[k], self.count[k] = state["mean"], state["var"], state["count"]


class ObsNormalizer:
    """Per-slot observation normalisation; ``normalize`` optionally updates the statistics."""

    def __init__(self, K: int, obs_dim: int, clip: float = 10.0, eps: float = 1e-8) -> None:
        self.rms = RunningMeanStd(K, obs_dim)
        self.clip, self.eps = clip, eps

    def normalize(self, obs: np.ndarray, update: bool = False) -> np.ndarray:
        """obs (K, n, d) raw → normalised, clipped; updates the statistics first if ``update``."""
        if update:
            self.rms.update(obs)
        z = (obs - self.rms.mean[:, None]) / np.sqrt(self.rms.var[:, None] + self.eps)
        return np.clip(z, -self.clip, self.clip)


class ReturnNormalizer:
    """Per-slot, per-objective reward scaling by the running std of the discounted return.

    Args:
        K: slots; n: env copies per slot; m: objectives; gamma: discount of the running return.
    """

    def __init__(self, K: int, n: int, m: int, gamma: float, clip: float = 10.0,
                 eps: float = 1e-8) -> None:
        self.rms = RunningMeanStd(K, m)
        self.ret = np.zeros((K, n, m))
        self.gamma, self.clip, self.eps = gamma, clip, eps

    @property
    def std(self) -> np.ndarray:
        """(K, m) the scale rewards are divided by: sqrt(var + ε)."""
        return np.sqrt(self.rms.var + self.eps)

    def __call__(self, rewards: np.ndarray, done: np.ndarray) -> np.ndarray:
        """Scale raw rewards (K, n, m); ``done`` (K, n) ends each copy's running return."""
        self.ret = self.ret * self.gamma + rewards
        self.rms.update(self.ret)
        scaled = np.clip(rewards / self.std[:, None], -self.clip, self.clip)
        self.ret[done] = 0.0
        return scaled
