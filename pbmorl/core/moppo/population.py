"""Population-batched MOPPO: K tasks (policy, weight) trained in one process.

Each slot has its own actor-critic parameters, Adam state, observation and return normalisers,
and weight; rollouts of all slots go through one batched simulator and one forward pass per step.
A slot can be cloned into another (parameters, normalisers and optimiser state: PGMORL copies the
optimiser with the policy) or re-initialised; a slot's whole state saves to and loads from a
plain ``.npz`` file (no pickle).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

import envs
from pbmorl.core.atomic import atomic_write
from pbmorl.core.moppo.config import MOPPOConfig
from pbmorl.core.moppo.evaluate import Evaluator
from pbmorl.core.moppo.gae import gae, scalarize_advantages, tchebycheff_weights
from pbmorl.core.moppo.normalize import ObsNormalizer, ReturnNormalizer
from pbmorl.core.moppo.optim import BatchedAdam
from pbmorl.core.moppo.policy import PARAM_NAMES, Conditioned, PolicyPopulation
from pbmorl.core.moppo.rollout import NonFiniteActionError, RolloutCollector
from pbmorl.core.moppo.update import NonFiniteLossError, UpdateStats, ppo_update
from pbmorl.core.weights import check_weights

__all__ = ["MOPPO", "MOPPODivergedError", "IterationResult"]

_EVAL_SEED_OFFSET = 1_000_003  # evaluation copies draw from a stream apart from training's


class MOPPODivergedError(FloatingPointError):
    """A PPO loss or a policy's actions became non-finite; the message names the task, the slots
    and the iteration."""

    def __init__(self, task_id: str, slots: list[int], iteration: int,
                 what: str = "PPO loss") -> None:
        super().__init__(f"{task_id}: non-finite {what} in slot(s) {slots} at iteration "
                         f"{iteration}; the run stops here")
        self.task_id, self.slots, self.iteration = task_id, slots, iteration


@dataclass(frozen=True)
class IterationResult:
    """One MOPPO iteration of every slot followed by their evaluation.

    Attributes:
        iteration: index of the iteration just completed (0-based).
        objectives: (K, m) evaluated objective vectors after the update.
        weights: (K, m) the weights the slots trained on.
        train_env_steps, eval_env_steps: steps this iteration used.
        stats: per-slot update statistics.
        measures: the task's evaluation measures, name → (K,) (the Go2's speed, torque and
            survived share; empty for the other tasks; see :mod:`pbmorl.core.moppo.evaluate`).
    """

    iteration: int
    objectives: np.ndarray
    weights: np.ndarray
    train_env_steps: int
    eval_env_steps: int
    stats: UpdateStats
    measures: dict[str, np.ndarray] = field(default_factory=dict)


class MOPPO:
    """K MOPPO tasks on one environment.

    Args:
        task_id: the environment.
        weights: (K, m) one weight vector per slot, on the simplex.
        config: hyperparameters (task defaults filled in).
        seed: seeds initialisation, action noise, minibatches and the env copies.
        total_iterations: length of the linear learning-rate schedule, in iterations.
        env_options: options passed to the simulator (e.g. MMSD preset fields).
        nthread: physics threads of the simulator (default: all usable CPUs).
        condition_dim: size of an extra network input per env copy (0: none). With c > 0 the
            networks read [normalised obs, c]: ``conditions`` (K, n, c) in training and
            ``eval_conditions`` (K, 1, c) in evaluation, both zero until set (MORL-Adaptation
            conditions on the preference).
    """

    def __init__(self, task_id: str, weights: np.ndarray, config: MOPPOConfig | None = None,
                 seed: int = 0, total_iterations: int = 1, env_options: dict | None = None,
                 nthread: int | None = None, condition_dim: int = 0) -> None:
        self.task_id = task_id
        self.spec = envs.task_spec(task_id)
        self.cfg = (config or MOPPOConfig()).resolve(task_id)
        w = np.asarray(weights, dtype=np.float64)
        if w.ndim not in (1, 2) or w.size == 0:
            check_weights(w, self.spec.n_obj)  # raises, before a simulator is built
        # K from the shape; the length m is checked against the simulator's reward below (the
        # task's objectives, or fewer where a simulator option scalarises the reward)
        self.K = K = 1 if w.ndim == 1 else len(w)
        if total_iterations < 1:
            raise ValueError(f"total_iterations must be >= 1, got {total_iterations}")
        self.total_iterations = int(total_iterations)
        self.iteration = 0
        torch.set_num_threads(self.cfg.torch_threads)
        self.dtype = torch.float32 if self.cfg.dtype == "float32" else torch.float64
        self.generator = torch.Generator().manual_seed(int(seed))
        options = dict(env_options or {})
        if self.spec.kind in ("mujoco", "go2") and nthread is not None:
            options["nthread"] = nthread
        n = self.cfg.num_envs
        assert n is not None and self.cfg.gamma is not None
        self.n = n
        sim = envs.make_batched(task_id, K * n, seed=int(seed), **options)
        self.m = m = sim.n_obj
        self.weights = check_weights(weights, m).reshape(-1, m)
        self.obs_dim = sim.obs_dim
        if condition_dim < 0:
            raise ValueError(f"condition_dim must be >= 0, got {condition_dim}")
        self.condition_dim = int(condition_dim)
        self.conditions = np.zeros((K, n, self.condition_dim))
        self.eval_conditions = np.zeros((K, 1, self.condition_dim))
        self.policy = PolicyPopulation(K, self.obs_dim + self.condition_dim, self.spec.act_dim,
                                       m, self.cfg.hidden, self.generator, self.dtype)
        self.optimizer = BatchedAdam(list(self.policy.parameters()), eps=self.cfg.adam_eps)
        self.obs_norm = ObsNormalizer(K, self.obs_dim, self.cfg.obs_clip, self.cfg.norm_eps)
        self.ret_norm = ReturnNormalizer(K, n, m, self.cfg.gamma, self.cfg.reward_clip,
                                         self.cfg.norm_eps)
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), 1]))
        self.collector = RolloutCollector(sim, K, n, self.obs_norm, self.ret_norm, self.rng)
        eval_options = {k: v for k, v in options.items() if k != "nthread"}
        self.evaluator = Evaluator(task_id, K, self.cfg.eval_episodes or 1,
                                   int(seed) + _EVAL_SEED_OFFSET, eval_options)
        self.last_objectives: np.ndarray | None = None
        self.scalarization = self.cfg.scalarization  # PBMORL-TCH switches it after seeding
        # None: PPO on the scalarised advantage. An algorithm may set its own rule, called as
        # rule(trainer, buffer, advantages (T, K, n, m), returns, per_slot) -> UpdateStats.
        self.update_rule = None

    # --- sizes ------------------------------------------------------------------------------
    @property
    def steps_per_iteration(self) -> int:
        """Training env steps of one iteration of all slots (K × num_envs × num_steps)."""
        return self.K * self.cfg.batch_size

    def learning_rate(self) -> float:
        """lr_j = lr·(1 − j/T) over the global iteration j (PGMORL), or constant."""
        if not self.cfg.anneal_lr:
            return self.cfg.learning_rate
        frac = max(0.0, 1.0 - self.iteration / self.total_iterations)
        return self.cfg.learning_rate * frac

    def _acting(self, condition: np.ndarray) -> PolicyPopulation | Conditioned:
        """The population as rollouts and evaluations run it (with its conditioning inputs)."""
        return Conditioned(self.policy, condition) if self.condition_dim else self.policy

    # --- training ---------------------------------------------------------------------------
    def _advantage_weights(self, seen: list[int]) -> np.ndarray:
        """w for the weighted sum. For Tchebycheff, ∂g/∂J at each slot's running mean return Ĵ:
        the mean undiscounted return of the episodes that ended in this rollout (``seen``: the
        episode counts before it), else the slot's last evaluation, else plain w."""
        if self.scalarization == "ws":
            return self.weights
        out = self.weights.copy()
        for k in range(self.K):
            recent = self.collector.returns_since(k, seen[k])
            if recent:
                J = np.mean(recent, axis=0)
            elif self.last_objectives is not None:
                J = self.last_objectives[k]
            else:
                continue
            out[k] = tchebycheff_weights(self.weights[k:k + 1], J[None],
                                         self.cfg.tch_temperature)[0]
        return out

    def train_iteration(self) -> UpdateStats:
        """Collect one rollout per slot and update every slot once."""
        cfg = self.cfg
        assert cfg.num_steps is not None and cfg.gamma is not None
        seen = self.collector.episode_counts.tolist()
        try:
            buf = self.collector.collect(self._acting(self.conditions), cfg.num_steps)
        except NonFiniteActionError as err:
            raise MOPPODivergedError(self.task_id, err.slots, self.iteration, "actions") from err
        if self.condition_dim:  # the update reads the network inputs
            buf.obs = Conditioned(self.policy, self.conditions).inputs(buf.obs)
        adv, ret = gae(buf.rewards, buf.values, buf.next_values, buf.terminated, buf.done,
                       cfg.gamma, cfg.gae_lambda)

        def per_slot(x: np.ndarray) -> torch.Tensor:  # (T, K, n, ...) → (K, T·n, ...)
            x = np.swapaxes(x, 0, 1)
            return torch.as_tensor(x.reshape(self.K, -1, *x.shape[3:]), dtype=self.dtype)

        try:
            if self.update_rule is not None:  # an algorithm's own policy improvement
                stats = self.update_rule(self, buf, adv, ret, per_slot)
            else:
                scalar = scalarize_advantages(adv, self.ret_norm.std,
                                              self._advantage_weights(seen))
                stats = ppo_update(self.policy, self.optimizer, cfg, self.learning_rate(),
                                   per_slot(buf.obs), per_slot(buf.actions),
                                   per_slot(buf.log_probs), per_slot(scalar), per_slot(ret),
                                   per_slot(buf.values), self.generator)
        except NonFiniteLossError as err:
            raise MOPPODivergedError(self.task_id, err.slots, self.iteration) from err
        self.iteration += 1
        return stats

    def evaluate(self) -> tuple[np.ndarray, int]:
        """(F (K, m), evaluation env steps) under the evaluation protocol."""
        try:
            F, steps = self.evaluator.evaluate(self._acting(self.eval_conditions),
                                               self.obs_norm)
        except NonFiniteActionError as err:
            raise MOPPODivergedError(self.task_id, err.slots, self.iteration,
                                     "evaluation actions") from err
        self.last_objectives = F
        return F, steps

    def step(self) -> IterationResult:
        """One training iteration of every slot, then their evaluation."""
        it = self.iteration
        stats = self.train_iteration()
        F, eval_steps = self.evaluate()
        return IterationResult(it, F, self.weights.copy(), self.steps_per_iteration, eval_steps,
                               stats, dict(self.evaluator.last_measures))

    # --- slots ------------------------------------------------------------------------------
    def set_weight(self, k: int, weight: np.ndarray) -> None:
        self.weights[k] = check_weights(weight, self.m)

    def clone(self, src: int, dst: int) -> None:
        """Slot dst becomes a copy of slot src: parameters, normalisers, optimiser state, weight
        and last evaluation; dst's env copies start new episodes."""
        if src == dst:
            return
        self.policy.copy_slot(src, dst)
        self.optimizer.copy_slot(src, dst)
        self.obs_norm.rms.copy_slot(src, dst)
        self.ret_norm.rms.copy_slot(src, dst)
        self.weights[dst] = self.weights[src]
        if self.last_objectives is not None:
            self.last_objectives[dst] = self.last_objectives[src]
        self.collector.reset_slot(dst)

    def reinitialize(self, k: int) -> None:
        """Slot k gets a fresh random policy, fresh normalisers and optimiser state."""
        self.policy.reinitialize(k, self.generator)
        self.optimizer.reset_slot(k)
        for rms in (self.obs_norm.rms, self.ret_norm.rms):
            rms.mean[k], rms.var[k], rms.count[k] = 0.0, 1.0, 1e-4
        self.collector.reset_slot(k)

    def snapshot(self, k: int) -> dict[str, Any]:
        """Slot k's complete state as plain arrays and metadata (what :meth:`save_slot` writes)."""
        arrays: dict[str, Any] = {f"policy/{n}": a for n, a in self.policy.slot_state(k).items()}
        for name, rms in (("obs_rms", self.obs_norm.rms), ("ret_rms", self.ret_norm.rms)):
            arrays.update({f"{name}/{key}": v for key, v in rms.state(k).items()})
        adam = self.optimizer.slot_state(k)
        for i, (m1, m2) in enumerate(zip(adam["exp_avg"], adam["exp_avg_sq"], strict=True)):
            arrays[f"adam/m/{i}"], arrays[f"adam/v/{i}"] = m1, m2
        meta = {"task_id": self.task_id, "weight": self.weights[k].tolist(),
                "obs_dim": self.obs_dim, "condition_dim": self.condition_dim,
                "act_dim": self.spec.act_dim, "m": self.m,
                "hidden": self.cfg.hidden, "adam_steps": adam["steps"],
                "format": "pbmorl-policy-v1"}
        arrays["meta"] = np.array(json.dumps(meta))
        return arrays

    def restore(self, k: int, arrays: Any, source: str = "snapshot") -> dict:
        """Load a :meth:`snapshot` (or an opened ``.npz`` of one) into slot k; returns its
        metadata. Slot k's env copies start new episodes."""
        meta = json.loads(str(arrays["meta"]))
        meta.setdefault("condition_dim", 0)  # written before conditioning existed
        expect = {"task_id": self.task_id, "obs_dim": self.obs_dim,
                  "condition_dim": self.condition_dim,
                  "act_dim": self.spec.act_dim, "m": self.m, "hidden": self.cfg.hidden}
        for key, value in expect.items():
            if meta.get(key) != value:
                raise ValueError(f"policy {source}: {key} is {meta.get(key)!r}, this "
                                 f"population has {value!r}")
        self.policy.load_slot_state(k, {n: arrays[f"policy/{n}"] for n in PARAM_NAMES})
        for name, rms in (("obs_rms", self.obs_norm.rms), ("ret_rms", self.ret_norm.rms)):
            rms.load_state(k, {key: arrays[f"{name}/{key}"] for key in ("mean", "var", "count")})
        n_params = len(self.optimizer.exp_avg)
        self.optimizer.load_slot_state(k, {
            "exp_avg": [arrays[f"adam/m/{i}"] for i in range(n_params)],
            "exp_avg_sq": [arrays[f"adam/v/{i}"] for i in range(n_params)],
            "steps": meta["adam_steps"]})
        self.weights[k] = np.asarray(meta["weight"])
        self.collector.reset_slot(k)
        return meta

    def save_slot(self, k: int, path: str | os.PathLike) -> None:
        """Write slot k's complete state to ``path`` (.npz, loadable without pickle)."""
        arrays = self.snapshot(k)
        atomic_write(path, lambda fh: np.savez(fh, **arrays), binary=True)

    def load_slot(self, k: int, path: str | os.PathLike) -> dict:
        """Load a state written by :meth:`save_slot` into slot k; returns its metadata."""
        with np.load(path, allow_pickle=False) as data:
            return self.restore(k, data, source=f"file {path}")
