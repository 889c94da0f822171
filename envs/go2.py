"""Unitree Go2 locomotion: ``Go2-v0`` (2 objectives, eq. 5) and ``Go2-5obj-v0`` (App. C.1).

Source: ``shared/spec/go2.md`` §4 (observation, control, episode; legged_gym / unitree_rl_gym Go2
config) and §5 (objectives, complex reward of App. B.1). The rules are written once as functions
over a batch (leading axis B), like :mod:`envs.kernels`, so the single env below and a batched
simulator share them.

Conventions:

- state fields (qpos, qvel, contact ``sensordata``, ``actuator_force``) are read right after the
  4 × ``mj_step`` calls with no extra ``mj_forward``, as in :mod:`envs.kernels`: contacts and the
  last torque therefore describe the state before the last substep;
- Στ² in the objectives is the mean over the 4 substeps of the applied (clipped) torques
  (go2.md §5); the ``torque_limits`` term uses the last substep's torques (legged_gym);
- the episode length (1000 steps, 20 s) is the TimeLimit the registry adds; ``step`` never
  truncates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces

from envs.go2_model import (
    DEFAULT_Q,
    JOINT_NAMES,
    TORQUE_LIMITS,
    actuator_order,
    build_go2,
    contact_sensor_layout,
)
from envs.kernels import divergence_warnings
from envs.registry import UnknownTaskError
from envs.validation import check_actions

__all__ = [
    "GO2_TASKS", "OBS_DIM", "ACT_DIM", "DECIMATION", "HORIZON", "ACTION_SCALE", "COMPLEX_SCALES",
    "COMPLEX_WEIGHTS", "quat_rotate_inverse", "observe", "objectives_2", "objectives_5",
    "complex_terms", "complex_reward", "base_floor_contact", "leg_contact_forces", "Go2Layout",
    "Go2Env",
]

GO2_TASKS: dict[str, int] = {"Go2-v0": 2, "Go2-5obj-v0": 5}  # task id → objectives
OBS_DIM, ACT_DIM = 48, 12
DECIMATION = 4  # policy step = 4 × 0.005 s = 0.02 s (go2.md §4 "Control")
HORIZON = 1000  # 20 s (go2.md §4 "Episode and reset")
ACTION_SCALE = 0.25  # q* = q_default + 0.25 a (go2.md §4)
CLIP = 100.0  # obs and action clip (go2.md §4)
INIT_Z = 0.42  # legged_gym init height (go2.md §1 "Poses")
# obs scales (go2.md §4 table)
LIN_VEL_SCALE, ANG_VEL_SCALE, DOF_VEL_SCALE = 2.0, 0.25, 0.05
# App. C.1 constants (go2.md §5)
C_TAU, C_Z, C_OMEGA, C_A = 5e-3, 5.0, 0.15, 0.01
# App. B.1 term scales (go2.md §5 table; orientation and torque_limits are the spec's choices)
COMPLEX_SCALES: dict[str, float] = {
    "lin_vel_z": -2.0,
    "ang_vel_xy": -0.05,
    "orientation": -5.0,
    "dof_acc": -2.5e-7,
    "action_rate": -0.01,
    "collision": -1.0,
    "dof_pos_limits": -10.0,
    "torque_limits": -0.01,
}
SOFT_DOF_LIMIT, SOFT_TORQUE_LIMIT = 0.9, 0.9  # go2.md §5 table
COLLISION_FORCE = 0.1  # N (go2.md §5 table)
# scalarised-PPO weights (C_v, C_e) (go2.md §5)
COMPLEX_WEIGHTS = ((0.1, 0.9), (0.3, 0.7), (0.5, 0.5), (0.7, 0.3), (0.9, 0.1))


# --- rules over a batch -----------------------------------------------------------------------
def quat_rotate_inverse(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate world vectors into the body frame: (B, 4) wxyz unit quaternions, (B, 3) → (B, 3)."""
    w, u = quat[:, :1], quat[:, 1:]
    return (v * (2.0 * w**2 - 1.0) - 2.0 * w * np.cross(u, v)
            + 2.0 * u * np.einsum("ij,ij->i", u, v)[:, None])


def base_velocities(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Base-frame linear and angular velocity, (B, 3) each (qvel[0:3] is world-frame, qvel[3:6]
    body-frame in MuJoCo; go2.md §4)."""
    return quat_rotate_inverse(qpos[:, 3:7], qvel[:, 0:3]), qvel[:, 3:6]


def projected_gravity(qpos: np.ndarray) -> np.ndarray:
    """World (0, 0, −1) in the base frame, (B, 3)."""
    g = np.zeros((qpos.shape[0], 3))
    g[:, 2] = -1.0
    return quat_rotate_inverse(qpos[:, 3:7], g)


def observe(qpos: np.ndarray, qvel: np.ndarray, q: np.ndarray, qd: np.ndarray,
            prev_action: np.ndarray, default_q: np.ndarray = DEFAULT_Q) -> np.ndarray:
    """The 48-dim observation (go2.md §4 table), clipped to ±100; commands are fixed at 0.

    Args:
        qpos, qvel: (B, nq), (B, nv) for the free joint; q, qd: (B, 12) joint angles and speeds
            in ``JOINT_NAMES`` order; prev_action: (B, 12) raw (clipped ±100) last action.
    """
    v, w = base_velocities(qpos, qvel)
    b = qpos.shape[0]
    obs = np.concatenate([
        v * LIN_VEL_SCALE, w * ANG_VEL_SCALE, projected_gravity(qpos), np.zeros((b, 3)),
        q - default_q, qd * DOF_VEL_SCALE, prev_action,
    ], axis=1)
    return np.clip(obs, -CLIP, CLIP)


def objectives_2(vx: np.ndarray, tau_sq: np.ndarray, dt: float) -> np.ndarray:
    """Eq. 5 with the spec's constants: r_v = (v_x + 1)dt, r_e = (5 − C_τΣτ²)dt; (B, 2).

    ``vx`` is the world-x base velocity, ``tau_sq`` Στ² averaged over the substeps (go2.md §5).
    """
    return np.stack([(vx + 1.0) * dt, (5.0 - C_TAU * tau_sq) * dt], axis=1)


def objectives_5(vx: np.ndarray, tau_sq: np.ndarray, v_base: np.ndarray, w_base: np.ndarray,
                 prev_action: np.ndarray, action: np.ndarray, dt: float) -> np.ndarray:
    """App. C.1 objectives (go2.md §5): f₁ = v_x·dt, f₂..f₅ undiscounted per-step values; (B, 5)."""
    return np.stack([
        vx * dt,
        -C_TAU * tau_sq + 0.1,
        -C_Z * v_base[:, 2] ** 2 + 0.1,
        -C_OMEGA * (w_base[:, 0] ** 2 + w_base[:, 1] ** 2) + 0.1,
        -C_A * np.sum((prev_action - action) ** 2, axis=1) + 0.1,
    ], axis=1)


def soft_dof_limits(joint_range: np.ndarray, soft: float = SOFT_DOF_LIMIT) -> np.ndarray:
    """legged_gym soft limits mid ± 0.5·range·soft, (12, 2)."""
    mid = joint_range.mean(axis=1)
    half = 0.5 * (joint_range[:, 1] - joint_range[:, 0]) * soft
    return np.stack([mid - half, mid + half], axis=1)


def complex_terms(v_base: np.ndarray, w_base: np.ndarray, gravity: np.ndarray,
                  qd_prev: np.ndarray, qd: np.ndarray, prev_action: np.ndarray,
                  action: np.ndarray, leg_forces: np.ndarray, q: np.ndarray,
                  soft_limits: np.ndarray, tau: np.ndarray, dt: float) -> dict[str, np.ndarray]:
    """The unscaled App. B.1 terms (legged_gym formulas, go2.md §5 table), each (B,).

    Args:
        leg_forces: (B, 8) norms of the net contact force on each thigh and calf body.
        soft_limits: (12, 2) soft joint limits; tau: (B, 12) applied torques.
    """
    return {
        "lin_vel_z": v_base[:, 2] ** 2,
        "ang_vel_xy": w_base[:, 0] ** 2 + w_base[:, 1] ** 2,
        "orientation": gravity[:, 0] ** 2 + gravity[:, 1] ** 2,
        "dof_acc": np.sum(((qd_prev - qd) / dt) ** 2, axis=1),
        "action_rate": np.sum((prev_action - action) ** 2, axis=1),
        "collision": np.sum(leg_forces > COLLISION_FORCE, axis=1).astype(np.float64),
        "dof_pos_limits": np.sum(np.maximum(0.0, soft_limits[:, 0] - q)
                                 + np.maximum(0.0, q - soft_limits[:, 1]), axis=1),
        "torque_limits": np.sum(np.maximum(0.0, np.abs(tau) - TORQUE_LIMITS * SOFT_TORQUE_LIMIT),
                                axis=1),
    }


def complex_reward(r_v: np.ndarray, r_e: np.ndarray, terms: dict[str, np.ndarray],
                   weights: tuple[float, float], dt: float,
                   only_positive: bool = True) -> np.ndarray:
    """Eq. 7: C_v·r_v + C_e·(r_e + Σ_k scale_k·term_k·dt), clipped ≥ 0 like legged_gym; (B,)."""
    r_add = sum(COMPLEX_SCALES[k] * terms[k] for k in COMPLEX_SCALES) * dt
    r = weights[0] * r_v + weights[1] * (r_e + r_add)
    return np.maximum(r, 0.0) if only_positive else r


@dataclass(frozen=True)
class Go2Layout:
    """Where the rules read a compiled Go2 model: joint addresses in ``JOINT_NAMES`` order,
    actuators by joint (:func:`envs.go2_model.actuator_order`), soft limits, contact sensors and
    the policy period ``dt`` (s)."""

    dt: float
    act_index: np.ndarray
    qadr: np.ndarray
    dadr: np.ndarray
    soft_limits: np.ndarray
    base_sensor: int
    leg_sensors: list[np.ndarray]

    @classmethod
    def of(cls, model: mujoco.MjModel) -> Go2Layout:
        jids = [model.joint(n).id for n in JOINT_NAMES]
        base, legs = contact_sensor_layout(model)
        return cls(float(model.opt.timestep) * DECIMATION, actuator_order(model),
                   model.jnt_qposadr[jids], model.jnt_dofadr[jids],
                   soft_dof_limits(model.jnt_range[jids]), base, legs)


# --- contact readouts from sensordata (envs.go2_model contact sensors) ----------------------
def base_floor_contact(sensordata: np.ndarray, base_adr: int) -> np.ndarray:
    """(B,) bool: some base geom touches the floor (go2.md §4 "Termination")."""
    return sensordata[:, base_adr] > 0.0


def leg_contact_forces(sensordata: np.ndarray, legs: list[np.ndarray]) -> np.ndarray:
    """(B, 8) norms of the net contact force on each thigh and calf, feet excluded."""
    return np.stack([np.linalg.norm(sensordata[:, idx].sum(axis=1), axis=1) for idx in legs],
                    axis=1)


class Go2Env(gymnasium.Env):
    """One Go2; ``step`` returns the objective vector as the reward (MO-Gymnasium convention).

    Args:
        task_id: ``"Go2-v0"`` (2 objectives) or ``"Go2-5obj-v0"`` (5 objectives).
        menagerie_root: passed to :func:`envs.go2_model.go2_spec`.
        complex_weights: (C_v, C_e); where given, ``info['complex']`` is eq. 7's scalar reward.
        render_mode: ``"rgb_array"`` for :meth:`render` (offscreen; needs ``MUJOCO_GL=egl`` or
            ``osmesa`` set before MuJoCo is imported); width, height: its frame size in pixels.

    ``info`` carries ``obj``, the unscaled ``terms`` of App. B.1, ``tau_norm`` (mean ‖τ‖₂ over the
    substeps, the average-torque metric of go2.md §7) and ``vx``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, task_id: str = "Go2-v0", menagerie_root: str | None = None,
                 complex_weights: tuple[float, float] | None = None,
                 render_mode: str | None = None, width: int = 320, height: int = 240) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"Go2Env renders 'rgb_array' only, got render_mode={render_mode!r}")
        self.render_mode, self.width, self.height = render_mode, int(width), int(height)
        self._renderer: mujoco.Renderer | None = None
        if task_id not in GO2_TASKS:
            raise UnknownTaskError(f"unknown Go2 task {task_id!r}; known: {', '.join(GO2_TASKS)}")
        n_obj = GO2_TASKS[task_id]
        self.n_obj = n_obj
        self.task_id = task_id
        self.complex_weights = complex_weights
        self.model = build_go2(menagerie_root)
        self.data = mujoco.MjData(self.model)
        lay = Go2Layout.of(self.model)
        self.dt, self.act_index, self.qadr, self.dadr = lay.dt, lay.act_index, lay.qadr, lay.dadr
        self.soft_limits, self.base_sensor, self.leg_sensors = (lay.soft_limits, lay.base_sensor,
                                                                lay.leg_sensors)
        self.observation_space = spaces.Box(-CLIP, CLIP, shape=(OBS_DIM,), dtype=np.float64)
        self.action_space = spaces.Box(-CLIP, CLIP, shape=(ACT_DIM,), dtype=np.float64)
        self.reward_space = spaces.Box(-np.inf, np.inf, shape=(n_obj,), dtype=np.float64)
        self.reward_dim = n_obj
        self.prev_action = np.zeros(ACT_DIM)

    # --- rendering -------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        """The current frame (height, width, 3) uint8 from a camera tracking the base, with a
        brighter headlight and a pale floor (rendering only; the physics is untouched)."""
        if self.render_mode is None:
            return None
        if self._renderer is None:
            vis = self.model.vis
            vis.headlight.ambient[:] = 0.45
            vis.headlight.diffuse[:] = 0.65
            self.model.geom_rgba[self.model.geom("floor").id] = (0.78, 0.82, 0.86, 1.0)
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            cam.trackbodyid = self.model.body("base").id
            cam.distance, cam.azimuth, cam.elevation = 1.4, 120.0, -15.0
            self._camera = cam
        self._renderer.update_scene(self.data, camera=self._camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # --- state views (batch of one) --------------------------------------------------------
    def _q(self) -> np.ndarray:
        return self.data.qpos[self.qadr][None]

    def _qd(self) -> np.ndarray:
        return self.data.qvel[self.dadr][None]

    def _obs(self) -> np.ndarray:
        return observe(self.data.qpos[None], self.data.qvel[None], self._q(), self._qd(),
                       self.prev_action[None])[0]

    def _divergence_count(self) -> int:
        return sum(int(self.data.warning[w].number) for w in divergence_warnings)

    def base_contact(self) -> bool:
        """True where a base geom touches the floor (go2.md §4 "Termination")."""
        return bool(base_floor_contact(self.data.sensordata[None], self.base_sensor)[0])

    def set_joint_state(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Write joint angles/speeds given in ``JOINT_NAMES`` order."""
        self.data.qpos[self.qadr] = q
        self.data.qvel[self.dadr] = qd

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """legged_gym reset: q = q_default·U(0.5, 1.5), q̇ = 0, root velocities U(±0.5)."""
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        rng = self.np_random
        self.data.qpos[:7] = [0.0, 0.0, INIT_Z, 1.0, 0.0, 0.0, 0.0]
        self.set_joint_state(DEFAULT_Q * rng.uniform(0.5, 1.5, size=ACT_DIM), np.zeros(ACT_DIM))
        self.data.qvel[:6] = rng.uniform(-0.5, 0.5, size=6)
        mujoco.mj_forward(self.model, self.data)
        self.prev_action = np.zeros(ACT_DIM)
        return self._obs(), {}

    def step(self, action: np.ndarray):  # type: ignore[override]
        """Clip ``action`` to ±100, servo to q* = q_default + 0.25a for 4 substeps.

        Returns obs (48,), objective vector (n_obj,), terminated (base–floor contact, or a
        diverged or non-finite state, which also zeroes obs and objectives), truncated (always
        False), info.
        """
        a = np.clip(check_actions(action, (ACT_DIM,), self.task_id), -CLIP, CLIP)
        qd_prev = self._qd().copy()
        self.data.ctrl[self.act_index] = DEFAULT_Q + ACTION_SCALE * a
        warnings_before = self._divergence_count()
        tau_sq = 0.0
        tau_norm = 0.0
        for _ in range(DECIMATION):
            mujoco.mj_step(self.model, self.data)
            tau = self.data.actuator_force[self.act_index]
            tau_sq += float(tau @ tau) / DECIMATION
            tau_norm += float(np.linalg.norm(tau)) / DECIMATION
        qpos, qvel = self.data.qpos[None], self.data.qvel[None]
        v_base, w_base = base_velocities(qpos, qvel)
        vx, ts = qvel[:, 0], np.array([tau_sq])
        a_b, prev_b = a[None], self.prev_action[None]
        if self.n_obj == 2:
            obj = objectives_2(vx, ts, self.dt)
        else:
            obj = objectives_5(vx, ts, v_base, w_base, prev_b, a_b, self.dt)
        forces = leg_contact_forces(self.data.sensordata[None], self.leg_sensors)
        terms = complex_terms(v_base, w_base, projected_gravity(qpos), qd_prev, self._qd(),
                              prev_b, a_b, forces, self._q(),
                              self.soft_limits, tau[None], self.dt)
        self.prev_action = a
        obs = self._obs()
        # MuJoCo resets a diverged state itself; treat it, or any non-finite value, as an end
        finite = bool(np.isfinite(obs).all() and np.isfinite(obj).all()
                      and self._divergence_count() == warnings_before)
        terminated = (not finite) or self.base_contact()
        if not finite:
            obs, obj = np.zeros_like(obs), np.zeros_like(obj)
        info: dict[str, Any] = {
            "obj": obj[0].copy(), "terms": {k: float(t[0]) for k, t in terms.items()},
            "tau_norm": tau_norm, "vx": float(vx[0]),
        }
        if self.complex_weights is not None:
            r2 = objectives_2(vx, ts, self.dt)  # eq. 7 is built on eq. 5's r_v, r_e
            info["complex"] = float(complex_reward(r2[:, 0], r2[:, 1], terms,
                                                   self.complex_weights, self.dt)[0])
        return obs, obj[0], terminated, False, info
