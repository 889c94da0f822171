"""The seven PGMORL tasks as single gymnasium ``MujocoEnv`` environments.

``step`` returns the objective vector (float64, shape (m,)) as the reward, MO-Gymnasium's
convention; ``info['obj']`` carries the same vector (PGMORL's convention). The env exposes
``reward_space`` and the MuJoCo objects as ``env.unwrapped.model`` / ``env.unwrapped.data``.
The horizon is the TimeLimit registered in :mod:`envs` (500 steps; Humanoid 1000).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

from envs.kernels import divergence_warnings, make_kernel
from envs.mujoco_models import asset_path, build_model
from envs.registry import UnknownTaskError, task_spec
from envs.validation import check_actions

__all__ = ["MOMujocoEnv"]


class MOMujocoEnv(MujocoEnv):
    """One copy of a PGMORL MuJoCo task.

    Args:
        task_id: one of ``envs.MUJOCO_TASK_IDS``.
        render_mode: gymnasium render mode (``"rgb_array"``, ``"depth_array"``, ``"human"``).
        **render_kwargs: width, height, camera_id, camera_name passed to ``MujocoEnv``.
    """

    def __init__(self, task_id: str, render_mode: str | None = None, **render_kwargs: Any):
        spec = task_spec(task_id)
        if spec.kind != "mujoco":
            raise UnknownTaskError(f"{task_id!r} is not a MuJoCo task")
        self.task = spec
        frame_skip = spec.frame_skip
        assert frame_skip is not None and spec.dt is not None
        self.metadata = {
            "render_modes": ["human", "rgb_array", "depth_array"],
            "render_fps": int(np.round(1.0 / spec.dt)),
        }
        obs_space = spaces.Box(-np.inf, np.inf, shape=(spec.obs_dim,), dtype=np.float64)
        MujocoEnv.__init__(
            self, asset_path(task_id), frame_skip, observation_space=obs_space,
            render_mode=render_mode, **render_kwargs,
        )
        self.kernel = make_kernel(task_id, self.model, frame_skip)
        self.reward_space = spaces.Box(
            low=np.array(spec.reward_low), high=np.array(spec.reward_high), dtype=np.float64
        )
        self.reward_dim = spec.n_obj
        # views with a batch axis of one, for the shared rules in envs.kernels
        self._sim = {
            name: getattr(self.data, name)[None]
            for name in ("qpos", "qvel", *self.kernel.derived)
        }

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = build_model(self.task.task_id)  # gymnasium's asset with PGMORL's MjSpec edits
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def _divergence_count(self) -> int:
        return sum(int(self.data.warning[w].number) for w in divergence_warnings)

    def step(self, action: np.ndarray):  # type: ignore[override]
        """Advance one control period.

        Returns:
            obs (obs_dim,), objective vector (m,) float64, terminated, truncated (always False
            here; the TimeLimit wrapper truncates), info with ``obj`` and ``diverged``.
        """
        a = check_actions(action, (self.task.act_dim,), self.task.task_id)[None]
        a = self.kernel.prepare_action(a)
        pos_before = self.kernel.position(self._sim).copy()
        warnings_before = self._divergence_count()
        self.do_simulation(a[0], self.frame_skip)
        diverged = np.array([self._divergence_count() > warnings_before])
        obs, obj, terminated = self.kernel.step_outputs(pos_before, self._sim, a, diverged)
        if self.render_mode == "human":
            self.render()
        reward = obj[0]
        return obs[0], reward, bool(terminated[0]), False, {
            "obj": reward.copy(), "diverged": bool(diverged[0]),
        }

    def reset_model(self) -> np.ndarray:
        qpos, qvel = self.kernel.initial_state(self.np_random)
        self.set_state(qpos, qvel)
        return self.kernel.observe(self._sim)[0]
