"""Unitree Go2: the MjSpec model (envs.go2_model) and the env rules (envs.go2).

Numbers come from shared/spec/go2.md; every expected value below is recomputed independently
(scalar loops, MuJoCo's own quaternion routines) rather than through the code under test.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from envs import go2
from envs.go2_model import (
    DEFAULT_Q,
    FOOT_NAMES,
    HOME_Q,
    JOINT_NAMES,
    KD,
    KP,
    TORQUE_LIMITS,
    _robot_spec,
    actuator_order,
    build_go2,
    go2_spec,
)
from envs.registry import UnknownTaskError


@pytest.fixture(autouse=True)
def _no_menagerie(monkeypatch):
    monkeypatch.delenv("MENAGERIE_ROOT", raising=False)


@pytest.fixture(scope="module")
def model():
    return build_go2()


# --- (a) model ------------------------------------------------------------------------------
def test_model_sizes_and_joint_order(model):
    assert (model.nq, model.nv, model.nu, model.nbody) == (19, 18, 12, 14)  # go2.md §1
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(1, 13)]
    assert names == list(JOINT_NAMES)
    assert list(model.jnt_qposadr[1:]) == list(range(7, 19))
    assert model.opt.timestep == 0.005
    # go2.md §8's fast contact (test_contact_settings); Menagerie's impratio is kept
    assert model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL and model.opt.impratio == 100.0


def test_joint_ranges_and_dynamics(model):
    for name in JOINT_NAMES:
        j = model.joint(name)
        leg, part = name.split("_")[:2]
        lo, hi = {"hip": (-1.0472, 1.0472), "calf": (-2.7227, -0.83776),
                  "thigh": (-1.5708, 3.4907) if leg[0] == "F" else (-0.5236, 4.5379)}[part]
        assert j.range == pytest.approx([lo, hi])
        axis = (1, 0, 0) if part == "hip" else (0, 1, 0)
        assert model.jnt_axis[j.id] == pytest.approx(axis)
        assert (model.dof_damping[j.dofadr[0]], model.dof_armature[j.dofadr[0]],
                model.dof_frictionloss[j.dofadr[0]]) == pytest.approx((2.0, 0.01, 0.2))


def test_actuators_mapped_by_name(model):
    order = actuator_order(model)
    assert sorted(order) == list(range(12))
    assert list(order) != list(range(12))  # model lists FR first, as Menagerie does
    for i, name in enumerate(JOINT_NAMES):
        assert model.actuator_trnid[order[i], 0] == model.joint(name).id


def test_total_mass_and_feet(model):
    assert model.body_mass.sum() == pytest.approx(15.206, abs=1e-3)  # go2.md §1
    assert model.body("base").mass[0] == pytest.approx(6.921)
    for leg in ("FL", "FR", "RL", "RR"):
        g = model.geom(leg)
        assert g.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE and g.size[0] == pytest.approx(0.022)
        assert g.condim[0] == 3 and g.priority[0] == 1  # 6 with contact="menagerie"
        assert g.friction == pytest.approx([0.8, 0.02, 0.01])
        assert g.solimp[:3] == pytest.approx([0.015, 1.0, 0.031])
        assert model.geom_bodyid[g.id] == model.body(f"{leg}_calf").id


def test_home_keyframe(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    assert data.qpos[:7] == pytest.approx([0, 0, 0.27, 1, 0, 0, 0])
    assert data.qpos[7:] == pytest.approx(HOME_Q)
    assert HOME_Q == pytest.approx(np.tile([0.0, 0.9, -1.8], 4))
    assert data.ctrl[actuator_order(model)] == pytest.approx(HOME_Q)  # PD targets = home


def test_pd_actuator_law(model):
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    order = actuator_order(model)
    data.qpos[:7] = [0, 0, 0.4, 1, 0, 0, 0]
    data.qpos[7:] = DEFAULT_Q + rng.normal(0, 0.5, 12)
    data.qvel[6:] = rng.normal(0, 10, 12)
    target = DEFAULT_Q + rng.normal(0, 1, 12)
    data.ctrl[order] = target
    mujoco.mj_forward(model, data)
    for i in range(12):
        tau = KP * (target[i] - data.qpos[7 + i]) - KD * data.qvel[6 + i]
        tau = max(-TORQUE_LIMITS[i], min(TORQUE_LIMITS[i], tau))
        assert data.actuator_force[order[i]] == pytest.approx(tau, abs=1e-9)


def test_motor_actuation():
    m = build_go2(actuation="motor")
    order = actuator_order(m)
    assert m.actuator_ctrlrange[order, 1] == pytest.approx(TORQUE_LIMITS)
    assert (m.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE).all()
    with pytest.raises(ValueError, match="actuation"):
        go2_spec(actuation="servo")  # type: ignore[arg-type]


def test_contact_settings():
    """The default is go2.md §8's fast contact: a pyramidal cone and condim-3 feet (go2_mjx.xml,
    Playground); ``contact="menagerie"`` keeps go2.xml's elliptic cone and condim-6 feet."""
    fast, menagerie = build_go2(), build_go2(contact="menagerie")
    feet = [mujoco.mj_name2id(fast, mujoco.mjtObj.mjOBJ_GEOM, n) for n in FOOT_NAMES]
    assert fast.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    assert menagerie.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert list(fast.geom_condim[feet]) == [3] * 4 and list(menagerie.geom_condim[feet]) == [6] * 4
    others = np.setdiff1d(np.arange(fast.ngeom), feet)
    np.testing.assert_array_equal(fast.geom_condim[others], menagerie.geom_condim[others])
    with pytest.raises(ValueError, match="contact"):
        go2_spec(contact="soft")  # type: ignore[arg-type]


def test_standing_height_under_pd(model):
    """The default pose held by PD settles near the 0.25 m target (go2.md §4)."""
    data = mujoco.MjData(model)
    data.qpos[:7] = [0, 0, 0.42, 1, 0, 0, 0]
    data.qpos[7:] = DEFAULT_Q
    data.ctrl[actuator_order(model)] = DEFAULT_Q
    for _ in range(400):  # 2 s
        mujoco.mj_step(model, data)
    assert 0.24 < data.qpos[2] < 0.27
    assert data.qpos[3] > 0.999  # upright


def test_menagerie_missing_is_a_clear_error(tmp_path, monkeypatch):
    with pytest.raises(FileNotFoundError, match="unitree_go2/go2.xml"):
        go2_spec(str(tmp_path))
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path))
    with pytest.raises(FileNotFoundError, match="MENAGERIE_ROOT"):
        go2_spec()


def test_menagerie_file_is_loaded(tmp_path, monkeypatch, model):
    """A Menagerie-shaped checkout (here: our own robot written as go2.xml) is loaded."""
    (tmp_path / "unitree_go2").mkdir()
    (tmp_path / "unitree_go2" / "go2.xml").write_text(_robot_spec().to_xml())
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path))
    m = go2_spec().compile()
    assert m.ngeom == model.ngeom and m.body_mass == pytest.approx(model.body_mass)
    assert list(actuator_order(m)) == list(actuator_order(model))
    assert m.actuator_gainprm[:, 0] == pytest.approx(np.full(12, KP))


# --- (b) rules over a batch ---------------------------------------------------------------
def _rot_inv(quat, v):
    """MuJoCo's rotation by the conjugate quaternion: world → body."""
    qc = np.zeros(4)
    mujoco.mju_negQuat(qc, quat)
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, float), qc)
    return out


def test_quat_rotate_inverse_matches_mujoco():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(6, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    v = rng.normal(size=(6, 3))
    got = go2.quat_rotate_inverse(q, v)
    for i in range(6):
        assert got[i] == pytest.approx(_rot_inv(q[i], v[i]), abs=1e-12)


def test_observation_layout_and_scales():
    rng = np.random.default_rng(2)
    quat = np.array([math.cos(0.3), 0.0, math.sin(0.3), 0.0])  # pitched 0.6 rad
    qpos = np.concatenate([[0.1, 0.2, 0.3], quat, DEFAULT_Q + 0.1])[None]
    qvel = rng.normal(size=(1, 18))
    q, qd = qpos[:, 7:], qvel[:, 6:]
    prev = rng.normal(size=(1, 12))
    prev[0, 0] = 500.0  # beyond the ±100 clip
    obs = go2.observe(qpos, qvel, q, qd, prev)[0]
    assert obs.shape == (48,)
    assert obs[0:3] == pytest.approx(2.0 * _rot_inv(quat, qvel[0, :3]))
    assert obs[3:6] == pytest.approx(0.25 * qvel[0, 3:6])
    assert obs[6:9] == pytest.approx(_rot_inv(quat, [0, 0, -1]))
    assert obs[6:9] == pytest.approx([math.sin(0.6), 0.0, -math.cos(0.6)])
    assert (obs[9:12] == 0).all()
    assert obs[12:24] == pytest.approx(np.full(12, 0.1))
    assert obs[24:36] == pytest.approx(0.05 * qd[0])
    assert obs[36] == 100.0 and obs[37:48] == pytest.approx(prev[0, 1:])


def test_objectives_by_hand():
    dt = 0.02
    vx, tau_sq = np.array([1.5, -0.2]), np.array([158.0, 0.0])
    v_base = np.array([[0.1, 0.0, 0.3], [0.0, 0.0, -0.2]])
    w_base = np.array([[0.5, -1.0, 9.0], [0.0, 2.0, 0.0]])
    prev, a = np.zeros((2, 12)), np.zeros((2, 12))
    a[0, 3], a[1, :] = 2.0, 0.5
    two = go2.objectives_2(vx, tau_sq, dt)
    five = go2.objectives_5(vx, tau_sq, v_base, w_base, prev, a, dt)
    for i in range(2):
        assert two[i, 0] == pytest.approx((vx[i] + 1.0) * dt)
        assert two[i, 1] == pytest.approx((5.0 - 0.005 * tau_sq[i]) * dt)
        da = sum((prev[i, k] - a[i, k]) ** 2 for k in range(12))
        expect = [vx[i] * dt, -0.005 * tau_sq[i] + 0.1, -5.0 * v_base[i, 2] ** 2 + 0.1,
                  -0.15 * (w_base[i, 0] ** 2 + w_base[i, 1] ** 2) + 0.1, -0.01 * da + 0.1]
        assert five[i] == pytest.approx(expect)
    assert five[0, 1] == pytest.approx(-0.69)  # standing Στ² ≈ 158 gives f₂ < 0 (go2.md §5)


def test_complex_terms_and_reward_by_hand():
    dt = 0.02
    limits = np.array([[-1.0472, 1.0472], [-1.5708, 3.4907], [-2.7227, -0.83776]] * 4)
    soft = go2.soft_dof_limits(limits)
    # hip: mid 0, half 1.0472·0.9
    assert soft[0] == pytest.approx([-0.94248, 0.94248])
    q = DEFAULT_Q.copy()[None]
    q[0, 0] = 1.0  # hip beyond 0.94248
    q[0, 2] = -2.7  # calf below its soft low
    v = np.array([[0.0, 0.0, 0.4]])
    w = np.array([[0.3, -0.2, 5.0]])
    g = np.array([[0.1, -0.2, -0.97]])
    qd_prev, qd = np.zeros((1, 12)), np.zeros((1, 12))
    qd[0, 4] = 0.2
    prev, a = np.zeros((1, 12)), np.full((1, 12), 0.1)
    forces = np.array([[0.0, 0.05, 0.2, 3.0, 0.0, 0.0, 0.0, 0.11]])
    tau = np.zeros((1, 12))
    tau[0, 2] = -35.0  # 0.9·35.55 = 31.995
    tau[0, 0] = 23.0  # 0.9·23.7 = 21.33
    t = go2.complex_terms(v, w, g, qd_prev, qd, prev, a, forces, q, soft, tau, dt)
    calf_mid, calf_half = (-2.7227 - 0.83776) / 2, (-0.83776 + 2.7227) / 2 * 0.9
    expect = {
        "lin_vel_z": 0.16, "ang_vel_xy": 0.13, "orientation": 0.05,
        "dof_acc": (0.2 / 0.02) ** 2, "action_rate": 12 * 0.01, "collision": 3.0,
        "dof_pos_limits": (1.0 - 1.0472 * 0.9) + ((calf_mid - calf_half) - (-2.7)),
        "torque_limits": (35.0 - 31.995) + (23.0 - 21.33),
    }
    assert set(t) == set(expect) == set(go2.COMPLEX_SCALES)
    for k, val in expect.items():
        assert t[k][0] == pytest.approx(val), k
    r_v, r_e = np.array([0.04]), np.array([0.08])
    scales = {"lin_vel_z": -2.0, "ang_vel_xy": -0.05, "orientation": -5.0, "dof_acc": -2.5e-7,
              "action_rate": -0.01, "collision": -1.0, "dof_pos_limits": -10.0,
              "torque_limits": -0.01}
    r_add = sum(scales[k] * expect[k] for k in scales) * dt
    raw = 0.3 * 0.04 + 0.7 * (0.08 + r_add)
    got = go2.complex_reward(r_v, r_e, t, (0.3, 0.7), dt, only_positive=False)
    assert got[0] == pytest.approx(raw)
    assert raw < 0 and go2.complex_reward(r_v, r_e, t, (0.3, 0.7), dt)[0] == 0.0
    quiet = {k: np.zeros(1) for k in scales}
    assert go2.complex_reward(r_v, r_e, quiet, (0.3, 0.7), dt)[0] == pytest.approx(0.068)


# --- (b) the env ----------------------------------------------------------------------------
def _stand(env):
    env.reset(seed=0)
    env.data.qpos[:7] = [0, 0, 0.42, 1, 0, 0, 0]
    env.data.qvel[:] = 0.0
    env.set_joint_state(DEFAULT_Q, np.zeros(12))
    mujoco.mj_forward(env.model, env.data)


def test_pd_holds_default_pose_for_2s():
    env = go2.Go2Env("Go2-v0")
    _stand(env)
    for _ in range(100):  # 100 × 0.02 s
        obs, r, term, trunc, _ = env.step(np.zeros(12))
        assert not term and not trunc
    assert 0.24 < env.data.qpos[2] < 0.27
    assert obs[8] < -0.999  # projected gravity stays (0, 0, −1)
    # steady-state PD error τ/kp: calves carry ≈ 6.3 N·m at kp 20, so ≈ 0.32 rad of sag
    assert np.abs(obs[12:24]).max() < 0.35


def test_step_torques_and_objectives_by_replay():
    """Replay one env step on a copy of MjData, computing the PD law by hand each substep."""
    env = go2.Go2Env("Go2-5obj-v0", complex_weights=(0.5, 0.5))
    env.reset(seed=3)
    a0 = np.random.default_rng(4).uniform(-1, 1, 12)
    env.step(a0)
    model, data = env.model, mujoco.MjData(env.model)
    mujoco.mj_copyData(data, model, env.data)
    action = np.random.default_rng(5).uniform(-2, 2, 12)
    target = DEFAULT_Q + 0.25 * action
    order = actuator_order(model)
    data.ctrl[order] = target
    tau_sq = []
    for _ in range(4):
        mujoco.mj_forward(model, data)
        tau = np.clip(KP * (target - data.qpos[7:]) - KD * data.qvel[6:],
                      -TORQUE_LIMITS, TORQUE_LIMITS)
        assert data.actuator_force[order] == pytest.approx(tau, abs=1e-9)
        tau_sq.append(float(tau @ tau))
        mujoco.mj_step(model, data)
    obs, r, term, _, info = env.step(action)
    assert env.data.qpos == pytest.approx(data.qpos, abs=1e-12)
    vz = _rot_inv(data.qpos[3:7], data.qvel[:3])[2]
    w = data.qvel[3:6]
    assert r == pytest.approx([
        data.qvel[0] * 0.02, -0.005 * np.mean(tau_sq) + 0.1, -5.0 * vz**2 + 0.1,
        -0.15 * (w[0] ** 2 + w[1] ** 2) + 0.1, -0.01 * np.sum((a0 - action) ** 2) + 0.1,
    ])
    assert obs[36:48] == pytest.approx(action)
    assert set(info["terms"]) == set(go2.COMPLEX_SCALES) and "complex" in info


def test_reset_distribution_and_seeding():
    env = go2.Go2Env("Go2-v0")
    o1, _ = env.reset(seed=7)
    q = env.data.qpos[7:].copy()
    ratio = q / DEFAULT_Q
    assert ((ratio >= 0.5) & (ratio <= 1.5)).all()
    assert (np.abs(env.data.qvel[:6]) <= 0.5).all() and (env.data.qvel[6:] == 0).all()
    assert env.data.qpos[2] == 0.42
    o2, _ = env.reset(seed=7)
    assert o1 == pytest.approx(o2)


def test_fall_terminates():
    env = go2.Go2Env("Go2-v0")
    _stand(env)
    env.data.qpos[:7] = [0, 0, 0.15, 0, 1, 0, 0]  # upside down, dropped onto its back
    mujoco.mj_forward(env.model, env.data)
    steps = _steps_to_termination(env, np.zeros(12), 50)  # within 1 s
    assert 1 < steps <= 50  # not at once: it terminates when the base meets the floor
    assert env.base_contact()


def _steps_to_termination(env, action, limit):
    for n in range(1, limit + 1):
        if env.step(action)[2]:
            return n
    return limit + 1


def test_collapse_onto_belly_terminates():
    env = go2.Go2Env("Go2-v0")
    _stand(env)
    assert _steps_to_termination(env, np.zeros(12), 50) == 51  # standing never terminates
    fold = np.tile([0.0, 20.0, -20.0], 4)  # thighs forward, calves folded: the legs give way
    assert _steps_to_termination(env, fold, 100) <= 100


def test_bad_arguments():
    with pytest.raises(UnknownTaskError, match="Go2-5obj-v0"):
        go2.Go2Env("Go2-3obj-v0")
    env = go2.Go2Env("Go2-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full(12, np.nan))


def _contact_forces_by_geom(model, data):
    """Independent readout: net world-frame contact force per geom from ``mj_contactForce``."""
    out = np.zeros((model.ngeom, 3))
    f6 = np.zeros(6)
    for i in range(data.ncon):
        con = data.contact[i]
        mujoco.mj_contactForce(model, data, i, f6)
        f = con.frame.reshape(3, 3).T @ f6[:3]
        out[con.geom2] += f
        out[con.geom1] -= f
    return out


def test_contact_sensors_match_mj_contact_force():
    """On its back with legs flailing, the sensor readouts equal a walk over the contacts."""
    env = go2.Go2Env("Go2-v0")
    _stand(env)
    env.data.qpos[:7] = [0, 0, 0.15, 0, 1, 0, 0]
    mujoco.mj_forward(env.model, env.data)
    rng = np.random.default_rng(6)
    m, d = env.model, env.data
    feet = {m.geom(f).id for f in ("FL", "FR", "RL", "RR")}
    seen_base = seen_leg = False
    for _ in range(120):  # the fast contact's legs first touch at step 83 of this sequence
        env.step(rng.uniform(-8, 8, 12))
        mujoco.mj_forward(m, d)  # contacts and sensors of the same state
        gf = _contact_forces_by_geom(m, d)
        base_geoms = np.flatnonzero(m.geom_bodyid == m.body("base").id)
        floor = m.geom("floor").id
        touching = any({int(d.contact[i].geom1), int(d.contact[i].geom2)} & {floor}
                       and {int(d.contact[i].geom1), int(d.contact[i].geom2)} & set(base_geoms)
                       for i in range(d.ncon))
        assert env.base_contact() == touching
        expect = []
        for leg in ("FL", "FR", "RL", "RR"):
            for part in ("thigh", "calf"):
                body = m.body(f"{leg}_{part}").id
                geoms = [g for g in np.flatnonzero(m.geom_bodyid == body) if g not in feet]
                expect.append(np.linalg.norm(gf[geoms].sum(axis=0)))
        got = go2.leg_contact_forces(d.sensordata[None], env.leg_sensors)[0]
        assert got == pytest.approx(expect, abs=1e-9)
        seen_base |= touching
        seen_leg |= bool(np.max(expect) > 0.1)
    assert seen_base and seen_leg  # both readouts were exercised with contacts present


def test_standing_feet_are_not_collisions():
    env = go2.Go2Env("Go2-v0")
    _stand(env)
    for _ in range(50):
        info = env.step(np.zeros(12))[4]
    assert info["terms"]["collision"] == 0.0  # feet carry the weight, and feet are excluded
    assert info["tau_norm"] > 5.0


def test_divergence_terminates_with_zeros():
    env = go2.Go2Env("Go2-v0")
    _stand(env)
    env.data.qvel[6:] = 1e12  # beyond MuJoCo's mjMAXVAL: mj_step flags and resets the state
    obs, r, term, _, _ = env.step(np.zeros(12))
    assert term and not obs.any() and not r.any()
