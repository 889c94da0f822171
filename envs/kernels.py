"""Observation, objective and termination rules of the seven PGMORL MuJoCo tasks.

Written once, vectorised over a batch, and shared by the single gymnasium env (a batch of one)
and the batched simulator, so the two cannot drift apart.

Source: ``shared/spec/tasks.md`` §1–§2, i.e. mit-gfx/PGMORL ``environments/*.py`` (71fd9ac).
Conventions kept from the originals:

- positions (qpos, ``xpos``, ``xipos``) are read right after the frame_skip × ``mj_step`` calls
  with no extra ``mj_forward``; derived fields therefore describe the state before the last
  substep, exactly as in PGMORL and gymnasium;
- every task but Humanoid clips the action to its bounds before simulating and before its cost;
  Humanoid passes the raw action to ``data.ctrl`` and charges ‖ctrl‖² on it;
- alive bonuses are constants paid on every step, the terminating one included.

A *sim* is a mapping from MjData field names to arrays with a leading batch axis:
``qpos`` (B, nq), ``qvel`` (B, nv) and the derived fields a kernel lists in ``derived``.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

__all__ = ["TaskKernel", "make_kernel", "divergence_warnings"]

Sim = Mapping[str, np.ndarray]

# MuJoCo's warnings for a diverged state; mj_step resets the data when one fires.
divergence_warnings: tuple[int, ...] = (
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
)


def _sq(a: np.ndarray) -> np.ndarray:
    """‖a‖² per row: (B, nu) → (B,)."""
    return np.einsum("ij,ij->i", a, a)


class TaskKernel:
    """Base class: per-task rules over a batch. Subclasses override the four rule methods.

    Args:
        model: the compiled, edited MjModel of the task.
    """

    derived: tuple[str, ...] = ()  # MjData outputs (beyond qpos/qvel) the rules read
    clip_action: bool = True
    reset_noise: float = 0.0  # half-width of the uniform reset noise on qpos and qvel

    def __init__(self, model: mujoco.MjModel, frame_skip: int) -> None:
        self.dt = float(model.opt.timestep) * frame_skip
        self.action_low = model.actuator_ctrlrange[:, 0].copy()
        self.action_high = model.actuator_ctrlrange[:, 1].copy()
        self.init_qpos = model.qpos0.copy()
        self.init_qvel = np.zeros(model.nv)

    # --- rules (B = batch size) -------------------------------------------------------------
    def position(self, sim: Sim) -> np.ndarray:
        """Position whose finite difference is the speed objective, (B, k)."""
        return sim["qpos"][:, :1]

    def observe(self, sim: Sim) -> np.ndarray:
        """Observation, (B, obs_dim)."""
        raise NotImplementedError

    def objectives(self, velocity: np.ndarray, action: np.ndarray, sim: Sim) -> np.ndarray:
        """Per-step objective vector, (B, m); ``action`` is the (clipped) action applied."""
        raise NotImplementedError

    def healthy(self, sim: Sim) -> np.ndarray:
        """(B,) bool: True while the episode goes on (the negation of PGMORL's ``done``)."""
        return np.ones(sim["qpos"].shape[0], dtype=bool)

    # --- shared mechanics -------------------------------------------------------------------
    def prepare_action(self, action: np.ndarray) -> np.ndarray:
        """The control for ``data.ctrl``: clipped to the bounds unless the task never clips."""
        if self.clip_action:
            return np.clip(action, self.action_low, self.action_high)
        return action

    def initial_state(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) at reset; draws from ``rng`` only for tasks with reset noise."""
        if self.reset_noise == 0.0:
            return self.init_qpos.copy(), self.init_qvel.copy()
        c = self.reset_noise  # same order of draws as PGMORL/gymnasium: qpos, then qvel
        qpos = self.init_qpos + rng.uniform(low=-c, high=c, size=self.init_qpos.shape)
        qvel = self.init_qvel + rng.uniform(low=-c, high=c, size=self.init_qvel.shape)
        return qpos, qvel

    def step_outputs(
        self, pos_before: np.ndarray, sim: Sim, action: np.ndarray, diverged: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Observation, objectives and termination after a step.

        Args:
            pos_before: ``position`` before the step, (B, k).
            sim: the state after the step.
            action: the control applied (after :meth:`prepare_action`), (B, nu).
            diverged: (B,) bool, True where MuJoCo flagged the state as unstable.

        Returns:
            obs (B, obs_dim), objectives (B, m), terminated (B,). A diverged or non-finite copy
            terminates with a zero observation and a zero objective vector, so that no NaN ever
            leaves the simulator.
        """
        velocity = (self.position(sim) - pos_before) / self.dt
        obj = self.objectives(velocity, action, sim)
        obs = self.observe(sim)
        bad = diverged | ~np.isfinite(obs).all(axis=1) | ~np.isfinite(obj).all(axis=1)
        terminated = bad | ~self.healthy(sim)
        if bad.any():
            obs[bad] = 0.0
            obj[bad] = 0.0
        return obs, obj, terminated


class AntKernel(TaskKernel):
    """MO-Ant-v2: f1 = vx + 1 − 0.5‖a‖², f2 = vy + 1 − 0.5‖a‖²; done only when non-finite."""

    derived = ("xpos",)

    def __init__(self, model: mujoco.MjModel, frame_skip: int) -> None:
        super().__init__(model, frame_skip)
        self.torso = model.body("torso").id

    def position(self, sim: Sim) -> np.ndarray:
        return sim["xpos"][:, self.torso, :2]  # torso body frame, x and y

    def observe(self, sim: Sim) -> np.ndarray:
        return np.concatenate([sim["qpos"][:, 2:], sim["qvel"]], axis=1)  # 13 + 14, no contacts

    def objectives(self, velocity, action, sim):
        other = 1.0 - 0.5 * _sq(action)
        return velocity + other[:, None]


class HalfCheetahKernel(TaskKernel):
    """MO-HalfCheetah-v2: f1 = min(4, vx) + 1, f2 = 5 − ‖a‖²; done when |pitch| ≥ 50°."""

    def observe(self, sim):
        return np.concatenate([sim["qpos"][:, 1:], sim["qvel"]], axis=1)

    def objectives(self, velocity, action, sim):
        return np.stack([np.minimum(4.0, velocity[:, 0]) + 1.0, 5.0 - _sq(action)], axis=1)

    def healthy(self, sim):
        return np.abs(sim["qpos"][:, 2]) < np.deg2rad(50.0)


class HopperKernel(TaskKernel):
    """MO-Hopper-v2: r_o = 1 − 2e-4‖a‖²; f1 = 1.5 vx + r_o, f2 = 12 Δz + r_o."""

    def observe(self, sim):
        return np.concatenate([sim["qpos"][:, 1:], np.clip(sim["qvel"], -10.0, 10.0)], axis=1)

    def _jump(self, sim: Sim) -> np.ndarray:
        return 12.0 * (sim["qpos"][:, 1] - self.init_qpos[1])  # Δz from the initial height 1.25

    def objectives(self, velocity, action, sim):
        other = 1.0 - 2e-4 * _sq(action)
        return np.stack([1.5 * velocity[:, 0] + other, self._jump(sim) + other], axis=1)

    def healthy(self, sim):
        q = sim["qpos"]
        upright = (np.abs(q[:, 2:6]) < np.deg2rad(90.0)).all(axis=1)
        return (q[:, 1] > 0.4) & upright


class HopperV3Kernel(HopperKernel):
    """MO-Hopper-v3: f1 = 1.5 vx + 1, f2 = 12 Δz + 1, f3 = 5 − ‖a‖²; termination as v2."""

    def objectives(self, velocity, action, sim):
        return np.stack(
            [1.5 * velocity[:, 0] + 1.0, self._jump(sim) + 1.0, 5.0 - _sq(action)], axis=1
        )


class HumanoidKernel(TaskKernel):
    """MO-Humanoid-v2: f1 = 1.25 vx_com + 3, f2 = 6 − 4‖ctrl‖²; done when z ∉ [1, 2].

    The 84 ``cfrc_ext`` entries are explicit zeros (tasks.md §4): under MuJoCo 2.0 they were
    never computed, so the original agents saw zeros.
    """

    derived = ("xipos", "cinert", "cvel", "qfrc_actuator")
    clip_action = False
    reset_noise = 0.01

    def __init__(self, model: mujoco.MjModel, frame_skip: int) -> None:
        super().__init__(model, frame_skip)
        self.mass = model.body_mass.copy()
        self.n_cfrc = 6 * model.nbody

    def position(self, sim):
        # mass-weighted centre of mass x over all bodies' inertial frames
        return (sim["xipos"][:, :, 0] @ self.mass)[:, None] / self.mass.sum()

    def observe(self, sim):
        b = sim["qpos"].shape[0]
        return np.concatenate(
            [
                sim["qpos"][:, 2:],
                sim["qvel"],
                sim["cinert"].reshape(b, -1),
                sim["cvel"].reshape(b, -1),
                sim["qfrc_actuator"],
                np.zeros((b, self.n_cfrc)),
            ],
            axis=1,
        )

    def objectives(self, velocity, action, sim):
        return np.stack([1.25 * velocity[:, 0] + 3.0, 6.0 - 4.0 * _sq(action)], axis=1)

    def healthy(self, sim):
        z = sim["qpos"][:, 2]
        return (z >= 1.0) & (z <= 2.0)


class SwimmerKernel(TaskKernel):
    """MO-Swimmer-v2: f1 = vx (no bonus), f2 = 0.3 − 0.15‖a‖²; never terminates."""

    def observe(self, sim):
        return np.concatenate([sim["qpos"][:, 2:], sim["qvel"]], axis=1)

    def objectives(self, velocity, action, sim):
        return np.stack([velocity[:, 0], 0.3 - 0.15 * _sq(action)], axis=1)


class Walker2dKernel(TaskKernel):
    """MO-Walker2d-v2: f1 = vx + 1, f2 = 5 − ‖a‖²; done unless 0.8 < z < 2 and |pitch| < 1."""

    def observe(self, sim):
        return np.concatenate([sim["qpos"][:, 1:], np.clip(sim["qvel"], -10.0, 10.0)], axis=1)

    def objectives(self, velocity, action, sim):
        return np.stack([velocity[:, 0] + 1.0, 5.0 - _sq(action)], axis=1)

    def healthy(self, sim):
        z, pitch = sim["qpos"][:, 1], sim["qpos"][:, 2]
        return (z > 0.8) & (z < 2.0) & (pitch > -1.0) & (pitch < 1.0)


_KERNELS: dict[str, type[TaskKernel]] = {
    "MO-Ant-v2": AntKernel,
    "MO-HalfCheetah-v2": HalfCheetahKernel,
    "MO-Hopper-v2": HopperKernel,
    "MO-Hopper-v3": HopperV3Kernel,
    "MO-Humanoid-v2": HumanoidKernel,
    "MO-Swimmer-v2": SwimmerKernel,
    "MO-Walker2d-v2": Walker2dKernel,
}


def make_kernel(task_id: str, model: mujoco.MjModel, frame_skip: int) -> TaskKernel:
    """The rule set of a MuJoCo task, bound to its compiled model."""
    return _KERNELS[task_id](model, frame_skip)
