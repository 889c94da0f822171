"""The MjSpec edits, checked against the numbers of tasks.md §3 on the compiled models."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from envs.mujoco_models import asset_path, build_model


def stock(task_id: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(asset_path(task_id))


def joint_dof(model: mujoco.MjModel, name: str) -> int:
    return int(model.jnt_dofadr[model.joint(name).id])


def test_ant_gear_100():
    m = build_model("MO-Ant-v2")
    assert m.nu == 8
    np.testing.assert_array_equal(m.actuator_gear[:, 0], 100.0)
    np.testing.assert_array_equal(stock("MO-Ant-v2").actuator_gear[:, 0], 150.0)


@pytest.mark.parametrize("task_id", ["MO-Hopper-v2", "MO-Hopper-v3"])
def test_hopper_edits(task_id):
    m = build_model(task_id)
    for name in ("thigh_joint", "leg_joint", "foot_joint"):
        assert m.dof_damping[joint_dof(m, name)] == 40.0
        assert m.jnt_limited[m.joint(name).id] == 0
    by_joint = {m.joint(int(m.actuator_trnid[i, 0])).name: i for i in range(m.nu)}
    for name, bound in (("thigh_joint", 2.0), ("leg_joint", 2.0), ("foot_joint", 4.0)):
        np.testing.assert_array_equal(m.actuator_ctrlrange[by_joint[name]], [-bound, bound])
    assert m.actuator_gear[by_joint["foot_joint"], 0] == 300.0
    assert m.actuator_gear[by_joint["thigh_joint"], 0] == 200.0
    assert m.opt.timestep == 0.002


def test_swimmer_gear_300():
    m = build_model("MO-Swimmer-v2")
    np.testing.assert_array_equal(m.actuator_gear[:, 0], 300.0)
    # contype = conaffinity = 0 is PGMORL's collision="predefined"
    assert (m.geom_contype[1:] == 0).all() and (m.geom_conaffinity[1:] == 0).all()


def test_walker_edits():
    m = build_model("MO-Walker2d-v2")
    legs = ("thigh_joint", "leg_joint", "foot_joint", "thigh_left_joint", "leg_left_joint",
            "foot_left_joint")
    for name in legs:
        assert m.dof_damping[joint_dof(m, name)] == 3.0
    # density 1000 → 1500: mass 23.68 → 35.52 kg (tasks.md §3)
    assert stock("MO-Walker2d-v2").body_mass.sum() == pytest.approx(23.68, abs=0.01)
    assert m.body_mass.sum() == pytest.approx(35.52, abs=0.01)
    assert m.geom_friction[m.geom("foot_geom").id, 0] == pytest.approx(0.9)
    assert m.geom_friction[m.geom("foot_left_geom").id, 0] == pytest.approx(1.9)


@pytest.mark.parametrize("task_id", ["MO-HalfCheetah-v2", "MO-Humanoid-v2"])
def test_unedited_models_equal_stock(task_id):
    m, s = build_model(task_id), stock(task_id)
    for field in ("body_mass", "actuator_gear", "actuator_ctrlrange", "dof_damping", "jnt_range"):
        np.testing.assert_array_equal(getattr(m, field), getattr(s, field))
