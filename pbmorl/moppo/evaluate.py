"""The evaluation protocol (method.md, tasks.md §7), the same for every algorithm of the suite.

Each policy runs ``episodes`` episodes in a fresh, seeded env copy with the registered horizon:
observations normalised with the policy's own statistics (never updated here), the deterministic
action (the Gaussian mean), until termination or truncation. Its objective vector is the mean
over episodes of the undiscounted sum of the raw objectives. Evaluation env steps are counted and
returned separately from training steps.
"""

from __future__ import annotations

import numpy as np

import envs
from pbmorl.moppo.normalize import ObsNormalizer
from pbmorl.moppo.policy import Conditioned, PolicyPopulation
from pbmorl.moppo.rollout import NonFiniteActionError

__all__ = ["Evaluator"]


class Evaluator:
    """Evaluates all K slots of a population in one batched simulator of K × episodes copies.

    Args:
        task_id: the task. K: slots. episodes: episodes per policy. seed: copy j of a slot is
            seeded with seed + j, identically at every evaluation (common random numbers).
        env_options: options of the task's simulator (e.g. MMSD preset fields).
    """

    def __init__(self, task_id: str, K: int, episodes: int, seed: int,
                 env_options: dict | None = None) -> None:
        self.K, self.episodes, self.seed = K, episodes, seed
        self.sim = envs.make_batched(task_id, K * episodes, seed=seed, **(env_options or {}))
        # slot k's episode j uses seed + j: tile the per-episode seeds across slots
        self._seeds = np.tile(np.arange(episodes), K) + seed

    def _reset(self) -> np.ndarray:
        return self.sim.reset(seeds=self._seeds.tolist())  # every slot sees the same seeds

    def evaluate(self, policy: PolicyPopulation | Conditioned, obs_norm: ObsNormalizer
                 ) -> tuple[np.ndarray, int]:
        """Returns (F (K, m) mean undiscounted returns, evaluation env steps used)."""
        K, E = self.K, self.episodes
        m = self.sim.n_obj
        obs = self._reset().reshape(K, E, -1)
        active = np.ones((K, E), dtype=bool)
        totals = np.zeros((K, E, m))
        steps = 0
        while active.any():
            z = obs_norm.normalize(obs, update=False)
            action = policy.mean_np(z)
            finite = np.isfinite(action).all(axis=(1, 2))
            if not finite.all():
                raise NonFiniteActionError(np.flatnonzero(~finite).tolist())
            st = self.sim.step(action.reshape(K * E, -1))
            totals += st.objectives.reshape(K, E, m) * active[..., None]
            steps += int(active.sum())
            active &= ~st.done.reshape(K, E)
            obs = st.obs.reshape(K, E, -1)
        return totals.mean(axis=1), steps
