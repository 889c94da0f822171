"""B copies of the Unitree Go2 on ``mujoco.batch.Batch``, with the rules of :mod:`envs.go2`.

Each env step runs the 4 physics substeps as 4 batched ``step(nstep=1)`` calls so that Στ² (and
the torque metrics) are averaged over the substeps as :class:`envs.go2.Go2Env` does; copy i
reproduces a single ``Go2Env`` seeded with ``seed + i`` (physics bit for bit; objectives and
measures to 1e-9, the torque sums being taken in actuator order; the tests check it).

Besides the objective vector every step reports per-copy ``measures`` (see :data:`MEASURES`);
the evaluation protocol averages them over the test episodes
(:mod:`pbmorl.core.moppo.evaluate`), which is where Table 1's average speed and torque come from.

Training rewards (``reward``): ``"objectives"`` (default) gives the task's objective vector;
``"basic"`` and ``"complex"`` give the one-objective scalar rewards of the scalarised-PPO
baselines, C_v·r_v + C_e·r_e (eq. 5 weighted) and eq. 7 (App. B.1), with ``reward_weights``
(C_v, C_e). Measures are the same in every mode.
"""

from __future__ import annotations

from typing import Literal

import mujoco
import mujoco.batch
import numpy as np

from envs.batched import BatchedEnv, BatchPickling
from envs.go2 import (
    ACT_DIM,
    ACTION_SCALE,
    CLIP,
    DECIMATION,
    GO2_TASKS,
    INIT_Z,
    Go2Layout,
    base_floor_contact,
    base_velocities,
    complex_reward,
    complex_terms,
    leg_contact_forces,
    objectives_2,
    objectives_5,
    observe,
    projected_gravity,
)
from envs.go2_model import DEFAULT_Q, build_go2
from envs.kernels import divergence_warnings
from envs.registry import UnknownTaskError, task_spec

__all__ = ["BatchedGo2Env", "MEASURES", "GO2_REWARDS"]

# per-step measures of every step, each (B,): what Table 1's metrics average (go2.md §7)
MEASURES: dict[str, str] = {
    "speed": "world-x base velocity v_x at the end of the step (m/s)",
    "torque": "‖τ‖₂ of the 12 applied (clipped) torques, mean over the 4 substeps (N·m)",
    "torque_abs_mean": "mean_i |τ_i|, mean over the substeps (N·m)",
    "torque_abs_sum": "Σ_i |τ_i|, mean over the substeps (N·m)",
}
GO2_REWARDS = ("objectives", "basic", "complex")


class BatchedGo2Env(BatchPickling, BatchedEnv):
    """B copies of ``Go2-v0`` or ``Go2-5obj-v0``.

    Args:
        task_id: ``"Go2-v0"`` or ``"Go2-5obj-v0"``.
        num_envs: B ≥ 1. seed: copy i is seeded with ``seed + i``.
        nthread: physics threads (default: the CPUs this process may use).
        menagerie_root: a MuJoCo Menagerie checkout to load ``unitree_go2`` from (default: the
            built primitive-geom model, :mod:`envs.go2_model`).
        reward: ``"objectives"``, ``"basic"`` or ``"complex"`` (module docstring); the scalar
            rewards make ``n_obj`` 1 and need ``Go2-v0`` and ``reward_weights``.
        reward_weights: (C_v, C_e) of the scalar rewards.
    """

    def __init__(self, task_id: str, num_envs: int, seed: int = 0, nthread: int | None = None,
                 menagerie_root: str | None = None,
                 reward: Literal["objectives", "basic", "complex"] = "objectives",
                 reward_weights: tuple[float, float] | list[float] | None = None) -> None:
        spec = task_spec(task_id)
        if spec.kind != "go2":
            raise UnknownTaskError(f"{task_id!r} is not a Go2 task")
        if reward not in GO2_REWARDS:
            raise ValueError(f"reward must be one of {GO2_REWARDS}, got {reward!r}")
        super().__init__(spec, num_envs, seed, n_obj=spec.n_obj if reward == "objectives" else 1)
        self.reward = reward
        if reward == "objectives":
            if reward_weights is not None:
                raise ValueError("reward_weights only apply to reward='basic' or 'complex'")
            self.weights = None
        else:
            if task_id != "Go2-v0":
                raise ValueError(f"reward={reward!r} is built on eq. 5: it needs Go2-v0")
            w = np.asarray(reward_weights if reward_weights is not None else (), dtype=float)
            if w.shape != (2,) or not np.isfinite(w).all() or (w < 0).any():
                raise ValueError(f"reward={reward!r} needs reward_weights (C_v, C_e), two "
                                 f"finite non-negative numbers; got {reward_weights!r}")
            self.weights = (float(w[0]), float(w[1]))
        self.time_limit = spec.horizon
        self.task_objectives = GO2_TASKS[task_id]  # 2 or 5, whatever the training reward
        self.model = build_go2(menagerie_root)
        lay = Go2Layout.of(self.model)
        self.dt, self.act_index, self.qadr, self.dadr = lay.dt, lay.act_index, lay.qadr, lay.dadr
        self.soft_limits, self.base_sensor, self.leg_sensors = (lay.soft_limits, lay.base_sensor,
                                                                lay.leg_sensors)
        self.action_low = np.full(ACT_DIM, -CLIP)
        self.action_high = np.full(ACT_DIM, CLIP)
        self._set_threads(nthread)
        self._bind_batch()
        lo, hi = min(divergence_warnings), max(divergence_warnings) + 1
        assert list(range(lo, hi)) == sorted(divergence_warnings)
        self._divergence = slice(lo, hi)  # contiguous: a view, no fancy indexing per step
        self.prev_action = np.zeros((self.num_envs, ACT_DIM))
        self.measures: dict[str, np.ndarray] = {k: np.zeros(self.num_envs) for k in MEASURES}

    # --- helpers ----------------------------------------------------------------------------
    _BOUND = ("batch", "_ctrl", "_qpos", "_qvel", "_force", "_sensor", "_warnings")

    def _bind_batch(self) -> None:
        self.batch = mujoco.batch.Batch(self.model, self.num_envs, nthread=self.nthread)
        self._ctrl = self.batch.bind("ctrl")
        self._qpos = self.batch.bind("qpos")
        self._qvel = self.batch.bind("qvel")
        self._force = self.batch.bind("actuator_force")
        self._sensor = self.batch.bind("sensordata")
        self._warnings = self.batch.warning

    def _divergence_counts(self) -> np.ndarray:
        return self._warnings[:, self._divergence, 1].sum(axis=1)

    def _observe(self, ids: np.ndarray | slice) -> np.ndarray:
        qpos, qvel = self._qpos[ids], self._qvel[ids]
        return observe(qpos, qvel, qpos[:, self.qadr], qvel[:, self.dadr], self.prev_action[ids])

    def _reset_copies(self, ids: np.ndarray) -> np.ndarray:
        """legged_gym reset per copy: q = q_default·U(0.5, 1.5), q̇ = 0, root velocities U(±0.5)
        (the draws of :meth:`envs.go2.Go2Env.reset`, in its order)."""
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        for i in ids:  # per-copy generators; only at episode boundaries
            rng = self._rngs[i]
            self._qpos[i, :7] = [0.0, 0.0, INIT_Z, 1.0, 0.0, 0.0, 0.0]
            self._qpos[i, self.qadr] = DEFAULT_Q * rng.uniform(0.5, 1.5, size=ACT_DIM)
            self._qvel[i, self.dadr] = 0.0
            self._qvel[i, :6] = rng.uniform(-0.5, 0.5, size=6)
        self.batch.forward(ids)
        self.prev_action[ids] = 0.0
        return self._observe(ids)

    # --- the step ---------------------------------------------------------------------------
    def _advance(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = np.clip(actions, -CLIP, CLIP)
        qd_prev = self._qvel[:, self.dadr].copy()
        self._ctrl[:, self.act_index] = DEFAULT_Q + ACTION_SCALE * a
        before = self._divergence_counts()
        failed = np.zeros(self.num_envs, dtype=bool)
        b = self.num_envs
        tau_sq, tau_norm, abs_sum = np.zeros(b), np.zeros(b), np.zeros(b)
        force = self._force  # actuator order; the sums below do not depend on the order
        for _ in range(DECIMATION):
            try:
                self.batch.step(nstep=1)
            except mujoco.batch.SimulationError as err:  # mju_error in some copies
                failed[err.ids] = True
            sq = np.einsum("ij,ij->i", force, force)
            tau_sq += sq
            tau_norm += np.sqrt(sq)
            abs_sum += np.abs(force).sum(axis=1)
        tau_sq /= DECIMATION
        tau_norm /= DECIMATION
        abs_sum /= DECIMATION
        qpos, qvel = self._qpos, self._qvel
        v_base, w_base = base_velocities(qpos, qvel)
        vx = qvel[:, 0].copy()
        if self.task_objectives == 2:
            obj = objectives_2(vx, tau_sq, self.dt)
        else:
            obj = objectives_5(vx, tau_sq, v_base, w_base, self.prev_action, a, self.dt)
        if self.reward == "basic":
            obj = (obj @ np.asarray(self.weights))[:, None]
        elif self.reward == "complex":
            forces = leg_contact_forces(self._sensor, self.leg_sensors)
            tau = force[:, self.act_index]  # the last substep's, in joint order
            terms = complex_terms(v_base, w_base, projected_gravity(qpos), qd_prev,
                                  qvel[:, self.dadr], self.prev_action, a, forces,
                                  qpos[:, self.qadr], self.soft_limits, tau, self.dt)
            assert self.weights is not None
            obj = complex_reward(obj[:, 0], obj[:, 1], terms, self.weights, self.dt)[:, None]
        self.prev_action = a.copy()
        obs = self._observe(slice(None))
        finite = (np.isfinite(obs).all(axis=1) & np.isfinite(obj).all(axis=1)
                  & np.isfinite(vx) & np.isfinite(tau_norm))
        bad = failed | (self._divergence_counts() > before) | ~finite
        terminated = bad | base_floor_contact(self._sensor, self.base_sensor)
        self.measures = {"speed": vx, "torque": tau_norm, "torque_abs_mean": abs_sum / ACT_DIM,
                         "torque_abs_sum": abs_sum}
        if bad.any():  # as the single env: a diverged copy ends with zeros
            obs[bad] = 0.0
            obj[bad] = 0.0
            for value in self.measures.values():
                value[bad] = 0.0
        return obs, obj, terminated

    def close(self) -> None:
        self.batch = None  # type: ignore[assignment]
