"""Each task's facts live in its TaskSpec: values from the spec, validation, generic fallbacks."""

from __future__ import annotations

import dataclasses

import pytest

import envs

# tasks.md §7 (PGMORL's scripts): warm-up, per-generation and total iterations
_PGMORL = {"MO-Swimmer-v2": (40, 10, 244), "MO-HalfCheetah-v2": (80, 20, 610),
           "MO-Humanoid-v2": (200, 40, 1220), "MMSD-v1": (100, 10, 372)}


@pytest.mark.parametrize("task, schedule", sorted(_PGMORL.items()))
def test_pgmorl_schedule_is_the_scripts(task, schedule):
    assert envs.task_spec(task).pgmorl_iterations == schedule


def test_table4_columns_and_seeding_shares():
    # Table 4: seeding 4e5 of 8e6 (5%) for MuJoCo, 4e4 of 4e6 (1%) for MMSD
    assert envs.task_spec("MO-Ant-v2").seeding_share == pytest.approx(4e5 / 8e6)
    assert envs.task_spec("MMSD-v1").seeding_share == pytest.approx(4e4 / 4e6)
    assert [envs.task_spec(t).setting for t in ("MO-Ant-v2", "MO-Hopper-v3", "MMSD-v1",
                                                 "Go2-v0", "Go2-5obj-v0")] == [
        "mujoco2", "mujoco3", "mmsd", "go2", "go2_5obj"]


def test_physics_and_episode_facts():
    assert all(envs.task_spec(t).mujoco_physics for t in envs.MUJOCO_TASK_IDS + envs.GO2_TASK_IDS)
    assert not any(envs.task_spec(t).mujoco_physics for t in envs.MMSD_TASK_IDS)
    assert [envs.task_spec(t).ends_at_horizon for t in ("MMSD-v1", "MO-Hopper-v2")] == [True,
                                                                                       False]
    assert envs.task_spec("MO-Humanoid-v2").moppo_defaults["eval_episodes"] == 6


def test_a_new_task_falls_back_and_bad_facts_are_refused():
    base = envs.task_spec("MO-Swimmer-v2")
    new = dataclasses.replace(base, task_id="MO-New-v0", pgmorl_schedule=None)
    assert new.pgmorl_iterations == (80, 20, 610)  # PGMORL's HalfCheetah/Walker2d shares
    with pytest.raises(ValueError, match="pgmorl_schedule"):
        dataclasses.replace(base, pgmorl_schedule=(300, 10, 244))
    with pytest.raises(ValueError, match="seeding_share"):
        dataclasses.replace(base, seeding_share=0.0)
    with pytest.raises(TypeError):
        base.moppo_defaults["num_envs"] = 1  # read-only


def test_a_spec_pickles_with_its_facts():
    import pickle
    spec = envs.task_spec("MO-Humanoid-v2")
    back = pickle.loads(pickle.dumps(spec))
    assert back == spec and dict(back.moppo_defaults) == dict(spec.moppo_defaults)
    with pytest.raises(TypeError):
        back.moppo_defaults["gamma"] = 0.5


def test_golden_point_and_single_env_facts():
    assert envs.task_spec("MMSD-v1").golden_point
    assert not envs.task_spec("MMSD-ref-v1").golden_point  # no ε there
    assert not envs.task_spec("MO-Hopper-v2").golden_point  # the hyperplane f_i = 10000
    hopper = envs.make_single("MO-Hopper-v2", {"nthread": 2})  # the batch's option is dropped
    assert hopper.spec.max_episode_steps == 500
    mmsd = envs.make_single("MMSD-v1", {})
    assert mmsd.spec.max_episode_steps is None  # MMSD ends its own day
    go2 = envs.make_single("Go2-v0", {"nthread": 2, "reward": "basic"})
    assert isinstance(go2, envs.Go2Env)
    for env in (hopper, mmsd, go2):
        env.close()
