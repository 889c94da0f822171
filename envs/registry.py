"""Task ids → task specifications: the one table every other part of the suite reads.

Each :class:`TaskSpec` holds a task's facts: its sizes, objectives and episode, its golden point,
the MuJoCo asset it starts from, the MOPPO settings PGMORL's scripts give it, PGMORL's schedule,
the seeding share and the budget column (Table 4) it belongs to. The model edits and the reward
and termination rules live beside the batched simulator (``envs/mujoco_models.py``,
``envs/kernels.py``, ``envs/go2*.py``, ``envs/mmsd.py``), keyed by the same ids; code outside
``envs/`` asks the spec (e.g. :attr:`TaskSpec.mujoco_physics`) instead of branching on ``kind``.

Sources: ``shared/spec/tasks.md`` §2 and §5 (the seven PGMORL MuJoCo tasks, commit 71fd9ac of
mit-gfx/PGMORL), ``shared/spec/mmsd.md`` §5–§7 (the two MMSD presets) and ``shared/spec/go2.md``
§4–§5 (the two Unitree Go2 tasks).
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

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
        asset: gymnasium's XML asset the MuJoCo task starts from (None: not a PGMORL task).
        moppo_defaults: MOPPO settings of this task over the generic ones (PGMORL's scripts:
            PPO processes, steps per process, γ, evaluation episodes; read-only mapping).
        pgmorl_schedule: PGMORL's (warm-up, per-generation, total) iterations (tasks.md §7);
            None: PGMORL's HalfCheetah/Walker2d shares (80, 20, 610) as a generic fallback.
        pgmorl_alpha: PGMORL's sparsity weight α (1e6 on MO-Hopper-v3, 1 elsewhere).
        seeding_share: PBMORL's seeding share of the budget (Table 4: 5% MuJoCo, 1% MMSD; the
            Go2 has none in the paper: MuJoCo's).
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
    asset: str | None = None
    moppo_defaults: Mapping[str, Any] = field(default_factory=dict, hash=False, compare=False)
    pgmorl_schedule: tuple[int, int, int] | None = None
    pgmorl_alpha: float = 1.0
    seeding_share: float = 0.05

    def __post_init__(self) -> None:
        object.__setattr__(self, "moppo_defaults",
                           MappingProxyType(dict(self.moppo_defaults)))
        if not 0.0 < self.seeding_share < 1.0:
            raise ValueError(f"{self.task_id}: seeding_share must be in (0, 1)")
        sched = self.pgmorl_schedule
        if sched is not None and not (len(sched) == 3 and 0 < sched[0] < sched[2]
                                      and 0 < sched[1] <= sched[2]):
            raise ValueError(f"{self.task_id}: pgmorl_schedule must be (warm-up, generation, "
                             f"total) iterations with 0 < warm-up < total, got {sched!r}")

    def __getstate__(self) -> dict[str, Any]:  # a mapping proxy does not pickle
        return {**self.__dict__, "moppo_defaults": dict(self.moppo_defaults)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        for key, value in state.items():
            object.__setattr__(self, key, value)
        self.__post_init__()

    @property
    def mujoco_physics(self) -> bool:
        """Whether the task runs MuJoCo physics (it takes an ``nthread`` option and renders)."""
        return self.kind in ("mujoco", "go2")

    @property
    def golden_point(self) -> bool:
        """Whether ε is measured against a golden *point* (MMSD-v1's, computed exactly by
        :mod:`envs.mmsd_golden`) rather than the hyperplane f_i = g_i (MuJoCo, App. C.5)."""
        return self.kind == "mmsd" and self.golden is not None

    @property
    def ends_at_horizon(self) -> bool:
        """Whether an episode terminates (rather than truncates) at the horizon (MMSD's day)."""
        return self.kind == "mmsd"

    @property
    def setting(self) -> str:
        """Table 4's column of the task: ``"mujoco2"``, ``"mujoco3"``, ``"mmsd"``, or ours for
        the Go2, ``"go2"`` and ``"go2_5obj"``."""
        if self.kind == "mmsd":
            return "mmsd"
        if self.kind == "go2":
            return "go2" if self.n_obj == 2 else "go2_5obj"
        return f"mujoco{self.n_obj}"

    @property
    def objective_units(self) -> tuple[str, ...]:
        """Short unit labels of the objectives' episode returns (README's Environments table):
        MMSD's are in [0, 1]; a speed objective sums m/s per control step."""
        if self.kind == "mmsd":
            return ("(return, 0 to 1)",) * self.n_obj
        return tuple("(Σ m/s)" if "speed" in n else "(Σ reward)" for n in self.objective_names)

    @property
    def pgmorl_iterations(self) -> tuple[int, int, int]:
        """PGMORL's (warm-up, per-generation, total) iterations, or the generic fallback."""
        return self.pgmorl_schedule or _PGMORL_GENERIC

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
_PGMORL_GENERIC = (80, 20, 610)  # PGMORL's HalfCheetah/Walker2d schedule, for a new task


def _mujoco(task_id, obs, act, names, horizon, fs, ts, low, high, asset, schedule,
            moppo=None, alpha=1.0) -> TaskSpec:
    # PGMORL's scripts/*.py: 4 PPO processes (Humanoid 8, γ 0.99, 6 evaluation episodes)
    return TaskSpec(
        task_id=task_id, kind="mujoco", obs_dim=obs, act_dim=act, objective_names=names,
        horizon=horizon, frame_skip=fs, timestep=ts, golden=(_G,) * len(names), eps_scale=1000.0,
        reward_low=low, reward_high=high, asset=asset, moppo_defaults=moppo or {"num_envs": 4},
        pgmorl_schedule=schedule, pgmorl_alpha=alpha, seeding_share=0.05,
    )


# MMSD: the PBMORL reference code's 512 steps × 1 process and clip 0.15 (mmsd.md §2); its PGMORL
# schedule is the reference code's 100 warm-up and 10 per generation over 372 iterations
_MMSD_MOPPO = {"num_envs": 1, "num_steps": 512, "clip_coef": 0.15}
# Go2 (not in the paper; our choice): 8 copies × 1024 steps per task, legged_gym's γ 0.99, and
# the five test runs of §4.1.2 (its reset is random)
_GO2_MOPPO = {"num_envs": 8, "num_steps": 1024, "gamma": 0.99, "eval_episodes": 5}


TASKS: dict[str, TaskSpec] = {
    s.task_id: s
    for s in (
        _mujoco("MO-Ant-v2", 27, 8, ("x_speed", "y_speed"), 500, 5, 0.01,
                (-_INF, -_INF), (_INF, _INF), "ant.xml", (200, 40, 976)),
        _mujoco("MO-HalfCheetah-v2", 17, 6, ("speed", "energy"), 500, 5, 0.01,
                (-_INF, -1.0), (5.0, 5.0), "half_cheetah.xml", (80, 20, 610)),
        _mujoco("MO-Hopper-v2", 11, 3, ("speed", "jump"), 500, 5, 0.002,
                (-_INF, -_INF), (_INF, _INF), "hopper.xml", (200, 40, 976)),
        _mujoco("MO-Humanoid-v2", 376, 17, ("speed", "energy"), 1000, 5, 0.003,
                (-_INF, -_INF), (_INF, 6.0), "humanoid.xml", (200, 40, 1220),
                {"num_envs": 8, "gamma": 0.99, "eval_episodes": 6}),
        _mujoco("MO-Swimmer-v2", 8, 2, ("speed", "energy"), 500, 4, 0.01,
                (-_INF, 0.0), (_INF, 0.3), "swimmer.xml", (40, 10, 244)),
        _mujoco("MO-Walker2d-v2", 17, 6, ("speed", "energy"), 500, 4, 0.002,
                (-_INF, -1.0), (_INF, 5.0), "walker2d.xml", (80, 20, 610)),
        _mujoco("MO-Hopper-v3", 11, 3, ("speed", "jump", "energy"), 500, 5, 0.002,
                (-_INF, -_INF, -19.0), (_INF, _INF, 5.0), "hopper.xml", (200, 40, 976),
                alpha=1e6),
        TaskSpec(
            task_id="MMSD-v1", kind="mmsd", obs_dim=7, act_dim=3,
            objective_names=("consumer", "grid", "storage"), horizon=12, frame_skip=None,
            timestep=None, golden=(1.0, 1.0, 1.0), eps_scale=1.0,
            # r1, r2 ∈ [0, 1/T]; r3 telescopes, per step in [−1, 1] (mmsd.md §6 step 5)
            reward_low=(0.0, 0.0, -1.0), reward_high=(1.0 / 12, 1.0 / 12, 1.0),
            moppo_defaults=_MMSD_MOPPO, pgmorl_schedule=(100, 10, 372), seeding_share=0.01,
        ),
        TaskSpec(
            task_id="MMSD-ref-v1", kind="mmsd", obs_dim=5, act_dim=3,
            objective_names=("consumer", "grid", "storage"), horizon=12, frame_skip=None,
            timestep=None, golden=None, eps_scale=1.0,
            reward_low=(0.0, 0.0, -_INF), reward_high=(_INF, _INF, 1.0),
            # mmsd-ref draws s(0) at random: evaluate on 3 fixed seeds (mmsd.md §8, as for MOIA)
            moppo_defaults={**_MMSD_MOPPO, "eval_episodes": 3}, pgmorl_schedule=(100, 10, 372),
            seeding_share=0.01,
        ),
        # Go2 (go2.md §4–§5): 48-dim obs, 12 joint targets, 1000 steps of 4 × 0.005 s (20 s)
        TaskSpec(
            task_id="Go2-v0", kind="go2", obs_dim=48, act_dim=12,
            objective_names=("speed", "energy"), horizon=1000, frame_skip=4, timestep=0.005,
            golden=None, eps_scale=1.0,
            # r_v = (v_x + 1)dt is unbounded; r_e = (5 − C_τΣτ²)dt ≤ 5·0.02
            reward_low=(-_INF, -_INF), reward_high=(_INF, 0.1),
            moppo_defaults=_GO2_MOPPO, pgmorl_schedule=(80, 20, 610),
        ),
        TaskSpec(
            task_id="Go2-5obj-v0", kind="go2", obs_dim=48, act_dim=12,
            objective_names=("speed", "energy", "vertical", "angular", "smooth"), horizon=1000,
            frame_skip=4, timestep=0.005, golden=None, eps_scale=1.0,
            reward_low=(-_INF,) * 5, reward_high=(_INF, 0.1, 0.1, 0.1, 0.1),
            moppo_defaults=_GO2_MOPPO, pgmorl_schedule=(80, 20, 610),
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
