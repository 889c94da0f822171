"""The evaluation protocol (method.md, tasks.md §7), the same for every algorithm of the suite.

Each policy runs ``episodes`` episodes in a fresh, seeded env copy with the registered horizon:
observations normalised with the policy's own statistics (never updated here), the deterministic
action (the Gaussian mean), until termination or truncation. Its objective vector is the mean
over episodes of the undiscounted sum of the raw objectives. Evaluation env steps are counted and
returned separately from training steps.

Tasks that report per-step measures (the Go2's speed and torque, ``BatchStep.measures``) get them
averaged too, in ``Evaluator.last_measures``: for each measure, the mean over every step of the
policy's test episodes pooled (so the speed is total distance / total time, and the torque the
mean over all steps, go2.md §7), plus ``survived``, the mean episode length over the horizon.
"""

from __future__ import annotations

import numpy as np

import envs
from pbmorl.core.moppo.normalize import ObsNormalizer
from pbmorl.core.moppo.policy import Conditioned, PolicyPopulation
from pbmorl.core.moppo.rollout import NonFiniteActionError

__all__ = ["Evaluator"]


class Evaluator:
    """Evaluates all K slots of a population in one batched simulator of K × episodes copies.

    Args:
        task_id: the task. K: slots. episodes: episodes per policy. seed: copy j of a slot is
            seeded with seed + j, identically at every evaluation (common random numbers); or
            one seed per slot (slot k's copy j: seed_k + j, as a one-slot evaluator seeded
            seed_k).
        env_options: options of the task's simulator (e.g. MMSD preset fields).
    """

    def __init__(self, task_id: str, K: int, episodes: int, seed: int | list[int],
                 env_options: dict | None = None) -> None:
        seeds = np.broadcast_to(np.asarray(seed, dtype=np.int64), (K,))
        self.K, self.episodes = K, episodes
        self.seed = int(seeds[0])  # slot 0's (every slot's with one seed)
        self.sim = envs.make_batched(task_id, K * episodes, seed=self.seed,
                                     **(env_options or {}))
        # slot k's episode j uses seed_k + j
        self._seeds = (seeds[:, None] + np.arange(episodes)).reshape(-1)
        self.last_measures: dict[str, np.ndarray] = {}  # name → (K,), see the module docstring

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
        sums: dict[str, np.ndarray] = {}
        lengths = np.zeros((K, E))
        steps = 0
        while active.any():
            z = obs_norm.normalize(obs, update=False)
            action = policy.mean_np(z)
            finite = np.isfinite(action).all(axis=(1, 2))
            if not finite.all():
                raise NonFiniteActionError(np.flatnonzero(~finite).tolist())
            st = self.sim.step(action.reshape(K * E, -1))
            totals += st.objectives.reshape(K, E, m) * active[..., None]
            for name, value in st.measures.items():
                sums[name] = sums.get(name, 0.0) + value.reshape(K, E) * active
            lengths += active
            steps += int(active.sum())
            active &= ~st.done.reshape(K, E)
            obs = st.obs.reshape(K, E, -1)
        self.last_measures = {}
        if sums:
            pooled = lengths.sum(axis=1)
            self.last_measures = {k: v.sum(axis=1) / pooled for k, v in sums.items()}
            horizon = self.sim.time_limit or self.sim.spec.horizon
            self.last_measures["survived"] = lengths.mean(axis=1) / horizon
        return totals.mean(axis=1), steps
