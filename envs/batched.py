"""Batched simulators: B copies of one task stepped per call, with auto-reset.

``BatchedEnv`` holds what every task shares (action checks, per-copy seeding, episode
bookkeeping, horizon truncation, auto-reset); subclasses supply the physics. The MuJoCo one runs
all copies through ``mujoco.batch.Batch`` (MuJoCo's threaded C stepping of many ``MjData``,
bit-identical to a loop over single ``MjData``), and computes observations, objectives and
termination vectorised in numpy with the same rules the single env uses (``envs.kernels``).

Seeding follows gymnasium's vector envs: copy i is seeded with ``seed + i`` and later resets of
that copy draw from the same generator, so copy i reproduces a single env reset with
``seed + i`` and then reset without a seed after every episode.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import mujoco.batch
import numpy as np
from gymnasium.utils import seeding

from envs.kernels import divergence_warnings, make_kernel
from envs.mujoco_models import build_model
from envs.registry import TaskSpec, UnknownTaskError, task_spec
from envs.validation import check_actions, check_num_envs

__all__ = ["BatchStep", "EpisodeStats", "BatchedEnv", "BatchedMujocoEnv", "BatchPickling",
           "default_threads"]


_MAX_STATE = 1e10  # MuJoCo's mjMAXVAL: larger state values count as diverged


def default_threads() -> int:
    """Threads for physics: the CPUs this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class EpisodeStats:
    """Episodes that ended in one step.

    Attributes:
        index: (k,) copy indices.
        returns: (k, m) undiscounted sums of the raw objectives.
        lengths: (k,) episode lengths in env steps.
    """

    index: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray


@dataclass(frozen=True)
class BatchStep:
    """Result of one batched step (B copies, m objectives).

    Attributes:
        obs: (B, obs_dim) next observations; for copies whose episode ended this step, the first
            observation of the new episode (auto-reset).
        objectives: (B, m) float64 objective vectors of this step.
        terminated: (B,) bool, the task's termination rule fired (or the state diverged).
        truncated: (B,) bool, the horizon was reached (as gymnasium's TimeLimit, this can be
            True together with ``terminated``; bootstrap only where truncated and not terminated).
        final_obs: (B, obs_dim) the observation reached by this step before any auto-reset
            (equal to ``obs`` where the episode goes on); PPO bootstraps truncations from it.
        episodes: statistics of the episodes that ended.
        measures: per-step quantities a task reports besides its objectives, name → (B,)
            (the Go2's speed and torque; empty for the other tasks).
    """

    obs: np.ndarray
    objectives: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    final_obs: np.ndarray
    episodes: EpisodeStats
    measures: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def done(self) -> np.ndarray:
        """(B,) bool, terminated or truncated."""
        return self.terminated | self.truncated


class BatchedEnv(ABC):
    """B copies of one task. Subclasses implement :meth:`_reset_copies` and :meth:`_advance`.

    Args:
        spec: the task's spec.
        num_envs: B ≥ 1.
        seed: copy i is seeded with ``seed + i``.
        n_obj: size of the reward vector (default the task's objectives; a training reward of
            the task may be smaller, e.g. the Go2's scalar rewards).
    """

    def __init__(self, spec: TaskSpec, num_envs: int, seed: int = 0,
                 n_obj: int | None = None) -> None:
        self.spec = spec
        self.num_envs = check_num_envs(num_envs)
        self.obs_dim = spec.obs_dim  # a configurable task may change these two
        # TimeLimit truncation (MuJoCo); None where the task terminates its episodes itself
        self.time_limit: int | None = spec.horizon if spec.kind == "mujoco" else None
        self.n_obj = spec.n_obj if n_obj is None else int(n_obj)
        # per-step measures of the last step, name → (B,); filled by tasks that have them
        self.measures: dict[str, np.ndarray] = {}
        self.action_low = np.full(spec.act_dim, -np.inf)
        self.action_high = np.full(spec.act_dim, np.inf)
        self._returns = np.zeros((self.num_envs, self.n_obj))
        self._lengths = np.zeros(self.num_envs, dtype=np.int64)
        self._seed = int(seed)
        self._rngs: list[np.random.Generator] = []
        self._obs: np.ndarray | None = None

    # --- to implement -----------------------------------------------------------------------
    @abstractmethod
    def _reset_copies(self, ids: np.ndarray) -> np.ndarray:
        """Reset copies ``ids`` (drawing from ``self._rngs[i]``); return their obs (k, obs_dim)."""

    @abstractmethod
    def _advance(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Step every copy with checked float64 actions (B, act_dim).

        Returns obs (B, obs_dim), objectives (B, m), terminated (B,) bool, all finite.
        """

    # --- public API -------------------------------------------------------------------------
    @property
    def act_dim(self) -> int:
        return self.spec.act_dim

    def reset(self, seed: int | None = None, *, seeds: Sequence[int] | None = None) -> np.ndarray:
        """Reset every copy; with ``seed``, copy i is re-seeded with ``seed + i``; with ``seeds``,
        copy i is re-seeded with ``seeds[i]``.

        Returns:
            (B, obs_dim) first observations.
        """
        if seeds is not None:
            if seed is not None or len(seeds) != self.num_envs:
                raise ValueError(f"seeds must list one seed per copy ({self.num_envs}), "
                                 "without seed")
            self._rngs = [seeding.np_random(int(s))[0] for s in seeds]
        elif seed is not None or not self._rngs:
            base = self._seed if seed is None else int(seed)
            self._rngs = [seeding.np_random(base + i)[0] for i in range(self.num_envs)]
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self._obs = self._reset_copies(np.arange(self.num_envs))
        return self._obs.copy()

    def reset_copies(self, ids: np.ndarray) -> np.ndarray:
        """Start a new episode in copies ``ids`` only; returns their first observations (k, d)."""
        if self._obs is None:
            raise RuntimeError(f"{self.spec.task_id}: call reset() before reset_copies()")
        ids = np.asarray(ids, dtype=np.int64)
        if ids.ndim != 1 or (ids < 0).any() or (ids >= self.num_envs).any():
            raise ValueError(f"copy indices must be a 1-D array in [0, {self.num_envs})")
        obs = self._reset_copies(ids)
        self._returns[ids] = 0.0
        self._lengths[ids] = 0
        self._obs[ids] = obs
        return obs.copy()

    def step(self, actions: np.ndarray) -> BatchStep:
        """Step all copies with ``actions`` (B, act_dim) and auto-reset the finished ones."""
        if self._obs is None:
            raise RuntimeError(f"{self.spec.task_id}: call reset() before step()")
        a = check_actions(actions, (self.num_envs, self.spec.act_dim), self.spec.task_id)
        obs, obj, terminated = self._advance(a)
        self._returns += obj
        self._lengths += 1
        if self.time_limit is None:
            truncated = np.zeros(self.num_envs, dtype=bool)
        else:
            truncated = self._lengths >= self.time_limit  # as gymnasium's TimeLimit
        done = terminated | truncated
        final_obs = obs
        ids = np.flatnonzero(done)
        episodes = EpisodeStats(ids, self._returns[ids].copy(), self._lengths[ids].copy())
        if ids.size:
            obs = obs.copy()
            obs[ids] = self._reset_copies(ids)
            self._returns[ids] = 0.0
            self._lengths[ids] = 0
        self._obs = obs
        measures = dict(self.measures)  # subclasses write fresh arrays every step
        return BatchStep(obs, obj, terminated, truncated, final_obs, episodes, measures)

    def close(self) -> None:  # noqa: B027  (optional hook; nothing to release by default)
        """Release resources (threads); the env cannot be stepped afterwards."""


# mjSTATE_INTEGRATION's parts (MuJoCo's mjtState docs), as mujoco.batch fields: each simulation of
# a Batch is its mjSTATE_INTEGRATION row, so these fields are the whole state of the batch
_INTEGRATION_FIELDS = ("time", "qpos", "qvel", "act", "history", "qacc_warmstart",
                       "plugin_state", "ctrl", "qfrc_applied", "xfrc_applied", "eq_active",
                       "mocap_pos", "mocap_quat", "userdata", "plastic")


class BatchPickling:
    """Pickling for an env that runs its copies on a ``mujoco.batch.Batch`` (a checkpoint).

    The batch itself cannot be pickled: :meth:`__getstate__` keeps every other attribute and
    the batch's integration state (:data:`_INTEGRATION_FIELDS`, warm starts included), and
    :meth:`__setstate__` rebuilds the batch with the subclass's :meth:`_bind_batch` and writes the
    state back, so the restored env continues bit for bit. The attributes :meth:`_bind_batch`
    sets (the batch and its live views) are not pickled. Derived fields (positions of bodies,
    sensors, forces) are recomputed by the next step, as after any write to the state.
    An env whose physics threads were left to the default takes the default of the process that
    restores it (a checkpoint resumed in a pool worker keeps to that worker's CPUs); threads do
    not change the results.
    """

    batch: mujoco.batch.Batch
    _BOUND: tuple[str, ...] = ("batch",)  # attributes _bind_batch sets

    def _bind_batch(self) -> None:
        raise NotImplementedError

    def _set_threads(self, nthread: int | None) -> None:
        """Physics threads: ``nthread``, or (None) the CPUs this process may use, at most one
        per copy; a default is re-derived by the process that restores the env."""
        self._nthread_auto = nthread is None
        nthread = default_threads() if nthread is None else check_num_envs(nthread)
        self.nthread = min(nthread, self.num_envs)

    def __getstate__(self) -> dict:
        state = {k: v for k, v in self.__dict__.items() if k not in self._BOUND}
        state["_batch_rows"] = {f: np.array(self.batch.bind(f)) for f in _INTEGRATION_FIELDS}
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        rows = state.pop("_batch_rows")
        if state.get("_nthread_auto", False):
            state["nthread"] = min(default_threads(), state["num_envs"])
        self.__dict__.update(state)
        self._bind_batch()
        for name, value in rows.items():
            self.batch.bind(name)[...] = value


class BatchedMujocoEnv(BatchPickling, BatchedEnv):
    """B copies of a PGMORL MuJoCo task on ``mujoco.batch.Batch``.

    Args:
        task_id: one of ``envs.MUJOCO_TASK_IDS``.
        num_envs: B ≥ 1.
        seed: copy i is seeded with ``seed + i`` (only Humanoid's reset is random).
        nthread: physics threads; default: the CPUs this process may use.
    """

    def __init__(
        self, task_id: str, num_envs: int, seed: int = 0, nthread: int | None = None
    ) -> None:
        spec = task_spec(task_id)
        if spec.kind != "mujoco":
            raise UnknownTaskError(f"{task_id!r} is not a MuJoCo task")
        super().__init__(spec, num_envs, seed)
        assert spec.frame_skip is not None
        self.frame_skip = spec.frame_skip
        self.model = build_model(task_id)
        self.kernel = make_kernel(task_id, self.model, spec.frame_skip)
        self.action_low = self.kernel.action_low.copy()
        self.action_high = self.kernel.action_high.copy()
        self._set_threads(nthread)
        self._bind_batch()
        lo, hi = min(divergence_warnings), max(divergence_warnings) + 1
        assert list(range(lo, hi)) == sorted(divergence_warnings)
        self._divergence = slice(lo, hi)  # contiguous: a view, no fancy indexing per step
        self._position = self.kernel.position(self._sim).copy()  # speed reference, (B, k)

    _BOUND = ("batch", "_ctrl", "_sim", "_warnings")

    def _bind_batch(self) -> None:
        self.batch = mujoco.batch.Batch(self.model, self.num_envs, nthread=self.nthread)
        self._ctrl = self.batch.bind("ctrl")
        self._sim = {name: self.batch.bind(name) for name in ("qpos", "qvel", *self.kernel.derived)}
        self._warnings = self.batch.warning  # live (B, nwarning, 2) counters

    def _divergence_counts(self) -> np.ndarray:
        return self._warnings[:, self._divergence, 1].sum(axis=1)

    def _subset(self, ids: np.ndarray) -> dict[str, np.ndarray]:
        return {name: arr[ids] for name, arr in self._sim.items()}

    def _reset_copies(self, ids: np.ndarray) -> np.ndarray:
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)  # as mj_resetData
        qpos, qvel = self._sim["qpos"], self._sim["qvel"]
        for i in ids:  # per-copy generators; only runs at episode boundaries
            qpos[i], qvel[i] = self.kernel.initial_state(self._rngs[i])
        return self._after_state_write(ids)

    def _after_state_write(self, ids: np.ndarray) -> np.ndarray:
        self.batch.forward(ids)  # as mj_forward in gymnasium's set_state
        sub = self._subset(ids)
        self._position[ids] = self.kernel.position(sub)
        return self.kernel.observe(sub)

    def set_state(self, ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Overwrite the state of copies ``ids`` (as gymnasium's ``set_state``); return their obs.

        Args:
            ids: (k,) copy indices.
            qpos: (k, nq) positions; qvel: (k, nv) velocities.
        """
        ids = np.asarray(ids, dtype=np.int64)
        qpos, qvel = np.asarray(qpos, dtype=np.float64), np.asarray(qvel, dtype=np.float64)
        for name, arr in (("qpos", qpos), ("qvel", qvel)):
            expected = (len(ids), self._sim[name].shape[1])
            if arr.shape != expected:
                raise ValueError(f"set_state: {name} must have shape {expected}, got {arr.shape}")
            if not (np.isfinite(arr).all() and np.abs(arr).max(initial=0.0) < _MAX_STATE):
                raise ValueError(f"set_state: {name} must be finite and below {_MAX_STATE:g}")
        self._sim["qpos"][ids] = qpos
        self._sim["qvel"][ids] = qvel
        obs = self._after_state_write(ids)
        if self._obs is not None:
            self._obs[ids] = obs
        return obs

    def _advance(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = self.kernel.prepare_action(actions)
        before = self._divergence_counts()
        self._ctrl[:] = a
        failed = np.zeros(self.num_envs, dtype=bool)
        try:
            self.batch.step(nstep=self.frame_skip)
        except mujoco.batch.SimulationError as err:  # mju_error in some copies: they diverged
            failed[err.ids] = True
        diverged = failed | (self._divergence_counts() > before)
        obs, obj, terminated = self.kernel.step_outputs(self._position, self._sim, a, diverged)
        self._position = self.kernel.position(self._sim).copy()
        return obs, obj, terminated

    def close(self) -> None:
        self.batch = None  # type: ignore[assignment]
