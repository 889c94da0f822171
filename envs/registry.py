"""Task ids → task specifications: the one table every other part of the suite reads.

Sources: ``shared/spec/tasks.md`` §2 and §5 (the seven PGMORL MuJoCo tasks, commit 71fd9ac of
mit-gfx/PGMORL), ``shared/spec/mmsd.md`` §5–§7 (the two MMSD presets) and ``shared/spec/go2.md``
§4–§5 (the two Unitree Go2 tasks).
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import Literal

__all__ = [
    "TaskSpec",
    "UnknownTaskError",
    "TASKS",
    "MUJOCO_TASK_IDS",
    "MMSD_TASK_IDS",
    "GO2_TASK_IDS",
    "task_spec",
]


class UnknownTaskError(ValueError):
    """Raised for a task id (or preset) the suite does not define."""


@dataclass(frozen=True)
class TaskSpec:
    """Static facts of one benchmark task.

    Attributes:
        task_id: gymnasium id, e.g. ``"MO-Hopper-v2"``.
        kind: ``"mujoco"`` (PGMORL tasks), ``"mmsd"`` or ``"go2"`` (the Unitree Go2, also MuJoCo
            physics, with its own batched simulator).
        obs_dim: observation size.
        act_dim: action size.
        objective_names: one short name per objective (m = len).
        horizon: episode length in env steps (TimeLimit truncation; MMSD terminates at it).
        frame_skip: MuJoCo substeps per env step (None for MMSD).
        timestep: MuJoCo timestep in seconds (None for MMSD).
        golden: value of the golden hyperplane f_i = g_i per objective (App. C.5), or None
            where the paper's ε is not defined (mmsd-ref; the Go2, scored by speed and torque).
        eps_scale: ε_i = |g_i − f_i| / eps_scale (1000 for MuJoCo, tasks.md §5; 1 for MMSD).
        reward_low / reward_high: per-step bounds of each objective (±inf where unbounded);
            MuJoCo bounds assume clipped actions (tasks.md §5).
    """

    task_id: str
    kind: Literal["mujoco", "mmsd", "go2"]
    obs_dim: int
    act_dim: int
    objective_names: tuple[str, ...]
    horizon: int
    frame_skip: int | None
    timestep: float | None
    golden: tuple[float, ...] | None
    eps_scale: float
    reward_low: tuple[float, ...]
    reward_high: tuple[float, ...]

    @property
    def n_obj(self) -> int:
        """Number of objectives m."""
        return len(self.objective_names)

    @property
    def dt(self) -> float | None:
        """Control period in seconds (timestep × frame_skip); None for MMSD."""
        if self.timestep is None or self.frame_skip is None:
            return None
        return self.timestep * self.frame_skip


_INF = float("inf")
_G = 10000.0  # golden hyperplane value for MuJoCo (App. C.5)


def _mujoco(task_id, obs, act, names, horizon, fs, ts, low, high) -> TaskSpec:
    return TaskSpec(
        task_id=task_id, kind="mujoco", obs_dim=obs, act_dim=act, objective_names=names,
        horizon=horizon, frame_skip=fs, timestep=ts, golden=(_G,) * len(names), eps_scale=1000.0,
        reward_low=low, reward_high=high,
    )


TASKS: dict[str, TaskSpec] = {
    s.task_id: s
    for s in (
        _mujoco("MO-Ant-v2", 27, 8, ("x_speed", "y_speed"), 500, 5, 0.01,
                (-_INF, -_INF), (_INF, _INF)),
        _mujoco("MO-HalfCheetah-v2", 17, 6, ("speed", "energy"), 500, 5, 0.01,
                (-_INF, -1.0), (5.0, 5.0)),
        _mujoco("MO-Hopper-v2", 11, 3, ("speed", "jump"), 500, 5, 0.002,
                (-_INF, -_INF), (_INF, _INF)),
        _mujoco("MO-Humanoid-v2", 376, 17, ("speed", "energy"), 1000, 5, 0.003,
                (-_INF, -_INF), (_INF, 6.0)),
        _mujoco("MO-Swimmer-v2", 8, 2, ("speed", "energy"), 500, 4, 0.01,
                (-_INF, 0.0), (_INF, 0.3)),
        _mujoco("MO-Walker2d-v2", 17, 6, ("speed", "energy"), 500, 4, 0.002,
                (-_INF, -1.0), (_INF, 5.0)),
        _mujoco("MO-Hopper-v3", 11, 3, ("speed", "jump", "energy"), 500, 5, 0.002,
                (-_INF, -_INF, -19.0), (_INF, _INF, 5.0)),
        TaskSpec(
            task_id="MMSD-v1", kind="mmsd", obs_dim=7, act_dim=3,
            objective_names=("consumer", "grid", "storage"), horizon=12, frame_skip=None,
            timestep=None, golden=(1.0, 1.0, 1.0), eps_scale=1.0,
            # r1, r2 ∈ [0, 1/T]; r3 telescopes, per step in [−1, 1] (mmsd.md §6 step 5)
            reward_low=(0.0, 0.0, -1.0), reward_high=(1.0 / 12, 1.0 / 12, 1.0),
        ),
        TaskSpec(
            task_id="MMSD-ref-v1", kind="mmsd", obs_dim=5, act_dim=3,
            objective_names=("consumer", "grid", "storage"), horizon=12, frame_skip=None,
            timestep=None, golden=None, eps_scale=1.0,
            reward_low=(0.0, 0.0, -_INF), reward_high=(_INF, _INF, 1.0),
        ),
        # Go2 (go2.md §4–§5): 48-dim obs, 12 joint targets, 1000 steps of 4 × 0.005 s (20 s)
        TaskSpec(
            task_id="Go2-v0", kind="go2", obs_dim=48, act_dim=12,
            objective_names=("speed", "energy"), horizon=1000, frame_skip=4, timestep=0.005,
            golden=None, eps_scale=1.0,
            # r_v = (v_x + 1)dt is unbounded; r_e = (5 − C_τΣτ²)dt ≤ 5·0.02
            reward_low=(-_INF, -_INF), reward_high=(_INF, 0.1),
        ),
        TaskSpec(
            task_id="Go2-5obj-v0", kind="go2", obs_dim=48, act_dim=12,
            objective_names=("speed", "energy", "vertical", "angular", "smooth"), horizon=1000,
            frame_skip=4, timestep=0.005, golden=None, eps_scale=1.0,
            reward_low=(-_INF,) * 5, reward_high=(_INF, 0.1, 0.1, 0.1, 0.1),
        ),
    )
}

MUJOCO_TASK_IDS: tuple[str, ...] = tuple(k for k, s in TASKS.items() if s.kind == "mujoco")
MMSD_TASK_IDS: tuple[str, ...] = tuple(k for k, s in TASKS.items() if s.kind == "mmsd")
GO2_TASK_IDS: tuple[str, ...] = tuple(k for k, s in TASKS.items() if s.kind == "go2")


def task_spec(task_id: str) -> TaskSpec:
    """Return the spec of ``task_id``; raise :class:`UnknownTaskError` naming close matches."""
    if not isinstance(task_id, str):
        raise UnknownTaskError(f"task id must be a string, got {type(task_id).__name__}")
    try:
        return TASKS[task_id]
    except KeyError:
        close = difflib.get_close_matches(task_id, TASKS, n=3)
        hint = f" Did you mean {', '.join(close)}?" if close else ""
        raise UnknownTaskError(
            f"unknown task id {task_id!r}.{hint} Known tasks: {', '.join(TASKS)}"
        ) from None
