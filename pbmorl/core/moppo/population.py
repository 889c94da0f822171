"""Population-batched MOPPO: K tasks (policy, weight) trained in one process.

Each slot has its own actor-critic parameters, Adam state, observation and return normalisers,
and weight; rollouts of all slots go through one batched simulator and one forward pass per step.
A slot can be cloned into another (parameters, normalisers and optimiser state: PGMORL copies the
optimiser with the policy) or re-initialised; a slot's whole state saves to and loads from a
plain ``.npz`` file (no pickle) (:mod:`pbmorl.core.moppo.slots`).

MOPPO is a template with public extension points (its class docstring lists them) in the manner
of Stable-Baselines3's ``OnPolicyAlgorithm`` (learn → collect_rollouts → ``train()``): the peers
built on it (MOMPO, MORL-Adaptation, META-MORL, MORAL, scalarised PPO) subclass or configure it.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch

import envs
from pbmorl.core.moppo.config import MOPPOConfig
from pbmorl.core.moppo.evaluate import Evaluator
from pbmorl.core.moppo.execution import update_threads
from pbmorl.core.moppo.gae import gae, scalarize_advantages, tchebycheff_weights
from pbmorl.core.moppo.normalize import ObsNormalizer, ReturnNormalizer
from pbmorl.core.moppo.optim import BatchedAdam
from pbmorl.core.moppo.policy import Conditioned, PolicyPopulation
from pbmorl.core.moppo.results import IterationResult, MOPPODivergedError, Rollout
from pbmorl.core.moppo.rollout import NonFiniteActionError, RolloutCollector
from pbmorl.core.moppo.slots import SlotState
from pbmorl.core.moppo.streams import make_streams
from pbmorl.core.moppo.update import (
    NonFiniteLossError,
    TransitionBatch,
    UpdateStats,
    gradient_step,
)
from pbmorl.core.moppo.update import ppo_update as _ppo_update
from pbmorl.core.weights import check_weights

__all__ = ["MOPPO", "MOPPODivergedError", "IterationResult", "Rollout"]

class MOPPO(SlotState):
    """K MOPPO tasks on one environment, trained as a template in the manner of Stable-Baselines3's
    ``OnPolicyAlgorithm``: :meth:`step` is :meth:`train_iteration` (:meth:`collect_rollouts`, GAE,
    then :meth:`update`) followed by :meth:`evaluate`.

    Args:
        task_id: the environment.
        weights: (K, m) one weight vector per slot, on the simplex.
        config: hyperparameters (task defaults filled in).
        seed: seeds initialisation, action noise, minibatches and the env copies; or one seed
            per slot, each slot then a one-slot trainer's twin (:mod:`~.streams`).
        total_iterations: length of the linear learning-rate schedule, in iterations.
        env_options: options passed to the simulator (e.g. MMSD preset fields).
        nthread: physics threads of the simulator (default: all usable CPUs).
        condition_dim: size of an extra network input per env copy (0: none); see below.
        keep_next_obs: keep each step's next observation in the rollout (``buffer.next_obs``).
        eval_env_options: the evaluation simulator's options (default: ``env_options`` less
            ``nthread``); e.g. ``{}`` evaluates on the task's own objectives a policy trained on a
            simulator option's scalar reward.
        eval_seed: seed of the evaluation copies (default: ``seed`` + 1,000,003).
    ``update_threads`` (attribute; default the process's setting, 1 unless a run on the whole
    machine set 2: :mod:`pbmorl.core.moppo.execution`): 2 runs PPO's minibatches as two groups
    of slots in two threads, the same numbers (:func:`pbmorl.core.moppo.update.ppo_update`).

    Extension points (public; peers subclass or configure MOPPO through these, never through its
    parts ``policy``, ``optimizer``, ``obs_norm``, ``ret_norm``, ``collector``, ``evaluator``):

    - **The update step**: override :meth:`update` (``Rollout`` → :class:`UpdateStats`). Its tools:
      :meth:`transitions` (a rollout as per-slot tensors, :class:`TransitionBatch`),
      :meth:`minibatches` (the one minibatch iterator, one epoch per call: the default update
      draws the same permutations in the same order), :meth:`ppo_update` (the default clipped
      PPO over all epochs, with an optional envelope critic loss), :meth:`log_prob`,
      :meth:`value` and :meth:`gradient_step` (the network and the per-slot optimiser step),
      :meth:`learning_rate`, :attr:`reward_scale`, :meth:`to_slots`.
    - **Conditioning inputs**: with ``condition_dim`` c > 0 the networks read [normalised obs, c]:
      ``conditions`` (K, n, c) in training and ``eval_conditions`` (K, 1, c) in evaluation, both
      zero until set (:meth:`set_conditions`, :meth:`set_eval_condition`);
      :meth:`value_np` gives the critic at other conditions.
    - **Next observations**: ``keep_next_obs``.
    - **The evaluation protocol's options**: ``eval_env_options`` and ``eval_seed`` (the episodes
      are ``config.eval_episodes``); :meth:`evaluate_on` runs the policies through another
      :class:`~pbmorl.core.moppo.evaluate.Evaluator`; :meth:`act` is the protocol's action;
      :attr:`last_measures`, :attr:`eval_seed`, :attr:`eval_episodes`.
    - **Loading a state into a slot**: :meth:`slot_state` / :meth:`load_slot_state`
      (parameters and normalisers, fresh Adam state), :meth:`snapshot` / :meth:`restore`,
      :meth:`clone`, :meth:`reinitialize`, :meth:`set_weight`.
    - **Episode statistics** of training: :meth:`episode_count`, :meth:`recent_returns`,
      :meth:`returns_since`, :attr:`episode_lengths`.
    """

    def __init__(self, task_id: str, weights: np.ndarray, config: MOPPOConfig | None = None,
                 seed: int | list[int] = 0, total_iterations: int = 1,
                 env_options: dict | None = None, nthread: int | None = None,
                 condition_dim: int = 0, keep_next_obs: bool = False,
                 eval_env_options: dict | None = None, eval_seed: int | None = None) -> None:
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
        self.streams = make_streams(seed, K)
        self.generator = self.streams.generator
        options = dict(env_options or {})
        if self.spec.mujoco_physics and nthread is not None:
            options["nthread"] = nthread
        n = self.cfg.num_envs
        assert n is not None and self.cfg.gamma is not None
        self.n = n
        sim = envs.make_batched(task_id, K * n, seed=self.streams.seeds[0], **options)
        self.m = m = sim.n_obj
        self.weights = check_weights(weights, m).reshape(-1, m)
        self.obs_dim = sim.obs_dim
        if condition_dim < 0:
            raise ValueError(f"condition_dim must be >= 0, got {condition_dim}")
        self.condition_dim = int(condition_dim)
        self.conditions = np.zeros((K, n, self.condition_dim))
        self.eval_conditions = np.zeros((K, 1, self.condition_dim))
        self.policy = PolicyPopulation(K, self.obs_dim + self.condition_dim, self.spec.act_dim,
                                       m, self.cfg.hidden, self.streams.init_generators(K),
                                       self.dtype, self.cfg.activation, self.cfg.init)
        self.optimizer = BatchedAdam(
            list(self.policy.parameters()), eps=self.cfg.adam_eps,
            adaptive_lr=self.cfg.learning_rate if self.cfg.desired_kl is not None else None)
        self.obs_norm = ObsNormalizer(K, self.obs_dim, self.cfg.obs_clip, self.cfg.norm_eps)
        self.ret_norm = ReturnNormalizer(K, n, m, self.cfg.gamma, self.cfg.reward_clip,
                                         self.cfg.norm_eps)
        self.rng = self.streams.rng
        self.collector = RolloutCollector(sim, K, n, self.obs_norm, self.ret_norm, self.rng,
                                          self.streams.copy_seeds(n))
        self.collector.keep_next_obs = bool(keep_next_obs)
        if eval_env_options is None:
            eval_env_options = {k: v for k, v in options.items() if k != "nthread"}
        self.evaluator = Evaluator(task_id, K, self.cfg.eval_episodes or 1,
                                   self.streams.eval_seeds(eval_seed), eval_env_options)
        self.last_objectives: np.ndarray | None = None
        self.scalarization = self.cfg.scalarization  # PBMORL-TCH switches it after seeding
        self.update_threads = update_threads()  # the process's setting (moppo.execution)

    # --- sizes and read-only facts ----------------------------------------------------------
    @property
    def steps_per_iteration(self) -> int:
        """Training env steps of one iteration of all slots (K × num_envs × num_steps)."""
        return self.K * self.cfg.batch_size

    @property
    def keep_next_obs(self) -> bool:
        """Whether rollouts keep each step's next observation (``buffer.next_obs``)."""
        return self.collector.keep_next_obs

    @property
    def reward_scale(self) -> np.ndarray:
        """(K, m) what each slot's rewards are divided by (the return normalisers' std): an
        advantage or value in normalised units × this is in raw objective units."""
        return self.ret_norm.std

    @property
    def eval_seed(self) -> int:
        """Seed of the evaluation copies (copy j of a slot: eval_seed + j)."""
        return int(self.evaluator.seed)

    @property
    def eval_episodes(self) -> int:
        """Evaluation episodes per policy."""
        return int(self.evaluator.episodes)

    @property
    def last_measures(self) -> dict[str, np.ndarray]:
        """The last evaluation's measures, name → (K,) (see :mod:`pbmorl.core.moppo.evaluate`)."""
        return dict(self.evaluator.last_measures)

    def learning_rate(self) -> float:
        """lr_j = lr·(1 − j/T) over the global iteration j (PGMORL), or constant (also the
        starting rate of the adaptive schedule, ``desired_kl``, whose rates per slot are the
        optimiser's :attr:`~pbmorl.core.moppo.optim.BatchedAdam.lr`)."""
        if not self.cfg.anneal_lr or self.cfg.desired_kl is not None:
            return self.cfg.learning_rate
        frac = max(0.0, 1.0 - self.iteration / self.total_iterations)
        return self.cfg.learning_rate * frac

    # --- conditioning -----------------------------------------------------------------------
    def _acting(self, condition: np.ndarray) -> PolicyPopulation | Conditioned:
        """The population as rollouts and evaluations run it (with its conditioning inputs)."""
        return Conditioned(self.policy, condition) if self.condition_dim else self.policy

    def set_conditions(self, k: int, conditions: np.ndarray) -> None:
        """Slot k's env copies read ``conditions`` (n, c) (or (c,) for all) from now on."""
        self.conditions[k] = np.broadcast_to(conditions, self.conditions[k].shape)

    def set_eval_condition(self, k: int, condition: np.ndarray) -> None:
        """Slot k's evaluations read ``condition`` (c,)."""
        self.eval_conditions[k, 0] = condition

    def value_np(self, obs: np.ndarray, condition: np.ndarray | None = None) -> np.ndarray:
        """The critic (K, N, m) on normalised observations ``obs`` (K, N, obs_dim), conditioned
        on ``condition`` (K, N or 1, c) where the networks read one."""
        if not self.condition_dim:
            return self.policy.value_np(obs)
        assert condition is not None, "a conditioned population needs the condition"
        return Conditioned(self.policy, condition).value_np(obs)

    # --- episode statistics -----------------------------------------------------------------
    def episode_count(self, k: int) -> int:
        """Training episodes slot k has ended so far."""
        return int(self.collector.episode_counts[k])

    def recent_returns(self, k: int) -> list[np.ndarray]:
        """Undiscounted raw returns (m,) of slot k's latest ended training episodes (the last
        4,096 kept), oldest first."""
        return list(self.collector.episode_returns[k])

    def returns_since(self, k: int, count: int) -> list[np.ndarray]:
        """Returns of slot k's episodes that ended after its first ``count`` episodes (at most
        the remembered ones)."""
        return self.collector.returns_since(k, count)

    @property
    def episode_lengths(self) -> list[int]:
        """Lengths of the latest ended training episodes of all slots (the last 4,096)."""
        return list(self.collector.episode_lengths)

    # --- training: the template -------------------------------------------------------------
    def _advantage_weights(self, seen: np.ndarray) -> np.ndarray:
        """w for the weighted sum. For Tchebycheff, ∂g/∂J at each slot's running mean return Ĵ:
        the mean undiscounted return of the episodes that ended in this rollout (``seen``: the
        episode counts before it), else the slot's last evaluation, else plain w."""
        if self.scalarization == "ws":
            return self.weights
        out = self.weights.copy()
        for k in range(self.K):
            recent = self.collector.returns_since(k, int(seen[k]))
            if recent:
                J = np.mean(recent, axis=0)
            elif self.last_objectives is not None:
                J = self.last_objectives[k]
            else:
                continue
            out[k] = tchebycheff_weights(self.weights[k:k + 1], J[None],
                                         self.cfg.tch_temperature)[0]
        return out

    def collect_rollouts(self) -> Rollout:
        """One rollout of ``num_steps`` steps of every copy, with per-objective GAE."""
        cfg = self.cfg
        assert cfg.num_steps is not None and cfg.gamma is not None
        seen = self.collector.episode_counts.copy()
        try:
            buf = self.collector.collect(self._acting(self.conditions), cfg.num_steps)
        except NonFiniteActionError as err:
            raise MOPPODivergedError(self.task_id, err.slots, self.iteration, "actions") from err
        if self.condition_dim:  # the update reads the network inputs
            buf.obs = Conditioned(self.policy, self.conditions).inputs(buf.obs)
        adv, ret = gae(buf.rewards, buf.values, buf.next_values, buf.terminated, buf.done,
                       cfg.gamma, cfg.gae_lambda)
        return Rollout(buf, adv, ret, seen)

    def update(self, rollout: Rollout) -> UpdateStats:
        """The policy improvement of one iteration (override for another algorithm's): here PPO
        on the scalarised advantage (``scalarization``: weighted sum or Tchebycheff)."""
        scalar = scalarize_advantages(rollout.advantages, self.ret_norm.std,
                                      self._advantage_weights(rollout.episodes_before),
                                      per_slot=self.streams.per_slot)
        return self.ppo_update(self.transitions(rollout, self.to_slots(scalar)))

    def train_iteration(self) -> UpdateStats:
        """Collect one rollout per slot and update every slot once."""
        rollout = self.collect_rollouts()
        try:
            stats = self.update(rollout)
        except NonFiniteLossError as err:
            raise MOPPODivergedError(self.task_id, err.slots, self.iteration) from err
        self.iteration += 1
        return stats

    # --- tools of an update step ------------------------------------------------------------
    def to_slots(self, x: np.ndarray) -> torch.Tensor:
        """(T, K, n, ...) rollout layout → (K, T·n, ...) tensor in the networks' precision."""
        x = np.swapaxes(x, 0, 1)
        return torch.as_tensor(x.reshape(self.K, -1, *x.shape[3:]), dtype=self.dtype)

    def transitions(self, rollout: Rollout, advantages: torch.Tensor,
                    returns: np.ndarray | None = None, **extra: torch.Tensor
                    ) -> TransitionBatch:
        """The rollout as an update reads it, with the policy loss's per-transition weights
        ``advantages`` (K, N), value targets ``returns`` (T, K, n, m) (default: the rollout's)
        and ``extra`` per-slot tensors (K, N, ...) cut into minibatches with the rest."""
        buf, s = rollout.buffer, self.to_slots
        ret = rollout.returns if returns is None else returns
        return TransitionBatch(s(buf.obs), s(buf.actions), s(buf.log_probs), advantages, s(ret),
                               s(buf.values), dict(extra))

    def minibatches(self, batch: TransitionBatch) -> Iterator[TransitionBatch]:
        """One epoch of ``num_minibatches`` minibatches of ``batch``, each slot's own permutation
        drawn from the trainer's generator (:meth:`TransitionBatch.get`)."""
        return batch.get(self.cfg.num_minibatches,
                         self.streams.slot_generators or self.generator)

    def ppo_update(self, batch: TransitionBatch, envelope_beta: float | None = None
                   ) -> UpdateStats:
        """``update_epochs`` epochs of clipped PPO on ``batch`` at this iteration's learning rate
        (:func:`pbmorl.core.moppo.update.ppo_update`; ``envelope_beta``: its envelope loss)."""
        return _ppo_update(self.policy, self.optimizer, self.cfg, self.learning_rate(), batch,
                           self.streams.slot_generators or self.generator, envelope_beta,
                           self.update_threads)

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """(K, N) log π(a | s) under the current parameters (autograd), network inputs ``obs``
        (K, N, d), ``actions`` (K, N, act_dim)."""
        return self.policy.log_prob(self.policy.mean(obs), actions)

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        """(K, N, m) the vector critic (autograd), in normalised reward units."""
        return self.policy.value(obs)

    def gradient_step(self, loss: torch.Tensor, lr: float) -> None:
        """One Adam step on the per-slot losses (K,), gradients clipped per slot to
        ``max_grad_norm`` (:func:`pbmorl.core.moppo.update.gradient_step`)."""
        gradient_step(self.policy, self.optimizer, loss, self.cfg.max_grad_norm, lr)

    # --- evaluation -------------------------------------------------------------------------
    def act(self, obs: np.ndarray) -> np.ndarray:
        """The evaluation protocol's actions (K, n, act_dim) for raw observations (K, n,
        obs_dim): each slot's own normaliser (not updated), the Gaussian mean, conditioned on
        ``eval_conditions``."""
        z = self.obs_norm.normalize(obs, update=False)
        return self._acting(self.eval_conditions).mean_np(z)

    def evaluate_on(self, evaluator: Evaluator) -> tuple[np.ndarray, int]:
        """(F (K, m), env steps) of the slots' policies under ``evaluator`` (another seed, episode
        count or simulator options); the trainer's state is unchanged."""
        try:
            return evaluator.evaluate(self._acting(self.eval_conditions), self.obs_norm)
        except NonFiniteActionError as err:
            raise MOPPODivergedError(self.task_id, err.slots, self.iteration,
                                     "evaluation actions") from err

    def evaluate(self) -> tuple[np.ndarray, int]:
        """(F (K, m), evaluation env steps) under the evaluation protocol."""
        F, steps = self.evaluate_on(self.evaluator)
        self.last_objectives = F
        return F, steps

    def step(self) -> IterationResult:
        """One training iteration of every slot, then their evaluation."""
        it = self.iteration
        stats = self.train_iteration()
        F, eval_steps = self.evaluate()
        return IterationResult(it, F, self.weights.copy(), self.steps_per_iteration, eval_steps,
                               stats, self.last_measures)
