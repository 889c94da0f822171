"""PGMORL's model edits applied with ``mujoco.MjSpec`` to gymnasium's bundled XML assets.

Source: ``shared/spec/tasks.md`` §3 (mit-gfx/PGMORL ``environments/assets``, commit 71fd9ac).
No XML file is copied: each task loads gymnasium's own asset and edits it in memory.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable

import gymnasium
import mujoco

from envs.registry import task_spec

__all__ = ["EDITS", "asset_path", "build_model", "edited_spec"]

ASSET_DIR = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets")

def asset_path(task_id: str) -> str:
    """Absolute path of the gymnasium XML asset a task starts from (its spec's ``asset``;
    walker2d.xml, not walker2d_v5.xml: tasks.md §3)."""
    asset = task_spec(task_id).asset
    if asset is None:
        raise ValueError(f"{task_id} has no MuJoCo asset (kind {task_spec(task_id).kind!r})")
    return os.path.join(ASSET_DIR, asset)


def _set_gear(actuator: mujoco.MjsActuator, gear: float) -> None:
    g = list(actuator.gear)
    g[0] = gear  # gear is a 6-vector; element 0 scales a joint transmission
    actuator.gear = g


def _edit_ant(spec: mujoco.MjSpec) -> None:
    for act in spec.actuators:  # all 8 motors: gear 150 → 100
        _set_gear(act, 100.0)


def _edit_hopper(spec: mujoco.MjSpec) -> None:
    for name in ("thigh_joint", "leg_joint", "foot_joint"):
        joint = spec.joint(name)
        damping = list(joint.damping)
        damping[0] = 40.0  # damping 1 → 40
        joint.damping = damping
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE  # joint ranges dropped
    ctrl = {"thigh_joint": 2.0, "leg_joint": 2.0, "foot_joint": 4.0}
    for act in spec.actuators:  # unnamed motors, selected by target joint
        bound = ctrl[act.target]
        act.ctrlrange = [-bound, bound]
        if act.target == "foot_joint":
            _set_gear(act, 300.0)  # foot gear 200 → 300


def _edit_swimmer(spec: mujoco.MjSpec) -> None:
    for act in spec.actuators:  # both motors: gear 150 → 300
        _set_gear(act, 300.0)


_WALKER_LEG_JOINTS = (
    "thigh_joint", "leg_joint", "foot_joint", "thigh_left_joint", "leg_left_joint",
    "foot_left_joint",
)


def _edit_walker(spec: mujoco.MjSpec) -> None:
    for name in _WALKER_LEG_JOINTS:  # damping 0.1 → 3.0
        joint = spec.joint(name)
        damping = list(joint.damping)
        damping[0] = 3.0
        joint.damping = damping
    for geom in spec.geoms:  # every robot geom: density 1000 → 1500 (the floor has no mass)
        if geom.name != "floor":
            geom.density = 1500.0


def _no_edit(spec: mujoco.MjSpec) -> None:
    return None


EDITS: dict[str, Callable[[mujoco.MjSpec], None]] = {
    "MO-Ant-v2": _edit_ant,
    "MO-HalfCheetah-v2": _no_edit,
    "MO-Hopper-v2": _edit_hopper,
    "MO-Hopper-v3": _edit_hopper,
    "MO-Humanoid-v2": _no_edit,
    "MO-Swimmer-v2": _edit_swimmer,
    "MO-Walker2d-v2": _edit_walker,
}


def edited_spec(task_id: str) -> mujoco.MjSpec:
    """Gymnasium's asset for ``task_id`` as an ``MjSpec`` with PGMORL's edits applied."""
    spec = mujoco.MjSpec.from_file(asset_path(task_id))
    EDITS[task_id](spec)
    return spec


def build_model(task_id: str) -> mujoco.MjModel:
    """Compile a fresh ``MjModel`` of ``task_id`` with PGMORL's edits.

    half_cheetah.xml uses ``settotalmass``, which MuJoCo 4 flags as deprecated but still honours;
    that one warning is silenced here because the attribute is gymnasium's, not ours.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*settotalmass.*")
        spec = edited_spec(task_id)
        return spec.compile()
