"""The batched Go2 (envs.go2_batched), its evaluation measures, the DM profiles and scalarised PPO.

The single env (tests/test_go2.py checks its rules by hand) is the independent reference for the
batched one; the measures are recomputed from single-env rollouts; the profiles' utilities are
written out from go2.md §6.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import envs
from envs.go2 import COMPLEX_WEIGHTS, Go2Env
from pbmorl.core.decision import Answer, QueryContext
from pbmorl.core.go2_profiles import GO2_PROFILES, Go2ProfileDM, go2_utility
from pbmorl.core.moppo.evaluate import Evaluator
from pbmorl.core.snapshots import decode_policy, encode_policy


def _singles(task: str, n: int, seed: int, **kw) -> tuple[list[Go2Env], list[np.ndarray]]:
    singles = [Go2Env(task, **kw) for _ in range(n)]
    return singles, [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]


def test_the_physics_thread_count_does_not_change_the_numbers():
    """A grid's runs use the CPUs they find for physics; the records must not depend on it."""
    runs = []
    for nthread in (1, 2):
        sim = envs.make_batched("Go2-v0", 4, seed=5, nthread=nthread)
        rng = np.random.default_rng(1)
        out = [sim.reset()]
        for _ in range(60):
            st = sim.step(rng.normal(scale=3.0, size=(4, 12)))
            out += [st.obs, st.objectives, st.measures["torque"], st.done.astype(float)]
        runs.append(out)
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("task", ["Go2-v0", "Go2-5obj-v0"])
def test_batched_copies_match_single_envs(task):
    B, seed = 3, 11
    sim = envs.make_batched(task, B, seed=seed, nthread=1)
    obs = sim.reset()
    singles, first = _singles(task, B, seed)
    np.testing.assert_array_equal(obs, np.array(first))
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(150):
        a = rng.normal(scale=5.0, size=(B, 12))  # wild targets: falls
        st = sim.step(a)
        for i, env in enumerate(singles):
            o, r, terminated, truncated, info = env.step(a[i])
            np.testing.assert_allclose(st.objectives[i], r, rtol=0, atol=1e-9)
            np.testing.assert_allclose(st.measures["torque"][i], info["tau_norm"], atol=1e-9)
            np.testing.assert_allclose(st.measures["speed"][i], info["vx"], atol=1e-12)
            assert st.terminated[i] == terminated and not truncated
            if terminated:
                ends += 1
                o, _ = env.reset()
            np.testing.assert_allclose(st.obs[i], o, atol=1e-9)
    assert ends > 0  # random targets make the robot fall: auto-reset was exercised


def test_scalar_training_rewards():
    B, seed, w = 2, 3, (0.7, 0.3)
    rng = np.random.default_rng(1)
    actions = rng.normal(scale=0.5, size=(40, B, 12))
    plain = envs.make_batched("Go2-v0", B, seed=seed, nthread=1)
    basic = envs.make_batched("Go2-v0", B, seed=seed, nthread=1, reward="basic",
                              reward_weights=w)
    complex_ = envs.make_batched("Go2-v0", B, seed=seed, nthread=1, reward="complex",
                                 reward_weights=list(w))
    assert (plain.n_obj, basic.n_obj, complex_.n_obj) == (2, 1, 1)
    singles, _ = _singles("Go2-v0", B, seed, complex_weights=w)
    for sim in (plain, basic, complex_):
        sim.reset()
    for a in actions:
        F = plain.step(a).objectives
        b = basic.step(a).objectives
        c = complex_.step(a).objectives
        np.testing.assert_allclose(b[:, 0], F @ np.array(w), atol=1e-12)
        for i, env in enumerate(singles):
            _, _, terminated, _, info = env.step(a[i])
            assert c[i, 0] >= 0.0  # legged_gym's only_positive_rewards
            np.testing.assert_allclose(c[i, 0], info["complex"], atol=1e-9)
            if terminated:
                env.reset()


def test_episode_is_1000_steps_and_registered():
    sim = envs.make_batched("Go2-v0", 2, seed=0, nthread=1)
    sim.reset()
    zero = np.zeros((2, 12))
    for t in range(1000):
        st = sim.step(zero)  # the PD servos hold the default pose: no fall
        assert not st.terminated.any()
        assert st.truncated.all() == (t == 999)
    assert len(st.episodes.index) == 2 and (st.episodes.lengths == 1000).all()
    env = gymnasium.make("Go2-5obj-v0")
    assert env.spec.max_episode_steps == 1000 and env.unwrapped.reward_space.shape == (5,)
    assert envs.task_spec("Go2-v0").kind == "go2" and envs.GO2_TASK_IDS == ("Go2-v0",
                                                                            "Go2-5obj-v0")


@pytest.mark.parametrize("kwargs, match", [
    ({"reward": "fancy"}, "reward must be one of"),
    ({"reward": "basic"}, "needs reward_weights"),
    ({"reward": "complex", "reward_weights": (0.5, -0.1)}, "non-negative"),
    ({"reward_weights": (0.5, 0.5)}, "only apply"),
])
def test_bad_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        envs.make_batched("Go2-v0", 1, **kwargs)
    with pytest.raises(ValueError, match="needs Go2-v0"):
        envs.make_batched("Go2-5obj-v0", 1, reward="basic", reward_weights=(0.5, 0.5))


class _Zero:
    """A 'policy' whose deterministic action is 0 for every copy (hold the default pose)."""

    def mean_np(self, z: np.ndarray) -> np.ndarray:
        return np.zeros((*z.shape[:2], 12))


class _Identity:
    def normalize(self, obs: np.ndarray, update: bool = False) -> np.ndarray:
        return obs


def test_evaluator_measures_pool_every_step():
    K, E, seed = 2, 2, 40
    ev = Evaluator("Go2-v0", K, E, seed)
    F, steps = ev.evaluate(_Zero(), _Identity())
    vx, tau, lengths, returns = [], [], [], []
    for j in range(E):  # slot k's episode j runs on seed + j, for every k
        env = Go2Env("Go2-v0")
        env.reset(seed=seed + j)
        total, n = np.zeros(2), 0
        while n < 1000:
            _, r, terminated, _, info = env.step(np.zeros(12))
            vx.append(info["vx"])
            tau.append(info["tau_norm"])
            total += r
            n += 1
            if terminated:
                break
        lengths.append(n)
        returns.append(total)
    assert steps == K * sum(lengths)
    for k in range(K):
        np.testing.assert_allclose(F[k], np.mean(returns, axis=0), atol=1e-9)
        np.testing.assert_allclose(ev.last_measures["speed"][k], np.mean(vx), atol=1e-12)
        np.testing.assert_allclose(ev.last_measures["torque"][k], np.mean(tau), atol=1e-9)
        assert ev.last_measures["survived"][k] == pytest.approx(np.mean(lengths) / 1000)
    # holding the default pose costs about ‖τ‖₂ ≈ 12.6 N·m under Menagerie's contact (go2.md §7
    # reference) and ≈ 15.0 N·m under the fast contact (condim-3 feet, pyramidal cone)
    assert 10.0 < ev.last_measures["torque"][0] < 16.0


def test_profile_utilities_by_hand():
    assert set(GO2_PROFILES) == {"stationary", "moderate", "high"}
    assert go2_utility("stationary", -0.2, 10.0, 1.0) == pytest.approx(-0.2 - 0.2)
    assert go2_utility("moderate", 3.0, 20.0, 0.5) == pytest.approx(-0.5 - 0.4 - 5.0)
    assert go2_utility("high", 4.0, 30.0, 1.0) == pytest.approx(4.0 - 0.6)
    with pytest.raises(ValueError, match="unknown Go2 profile"):
        go2_utility("fast", 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="finite"):
        go2_utility("high", np.nan, 1.0, 1.0)


def _ctx(pair, ep, measures, snapshots=None) -> QueryContext:
    return QueryContext(task_id="Go2-v0", pair=pair, query_index=0, n_queries=2, env_steps=0,
                        ep=np.asarray(ep, dtype=float), measures=measures,
                        snapshots=snapshots or {})


def test_profile_dm_answers_by_measures_and_chooses_from_the_ep():
    F1, F2, F3 = np.array([20.0, 80.0]), np.array([60.0, 50.0]), np.array([45.0, 70.0])
    ms = {tuple(F1): {"speed": 0.0, "torque": 12.0, "survived": 1.0},
          tuple(F2): {"speed": 2.0, "torque": 30.0, "survived": 1.0},
          tuple(F3): {"speed": 1.25, "torque": 14.0, "survived": 1.0}}
    answers = {}
    for profile in GO2_PROFILES:
        dm = Go2ProfileDM(profile)
        dm.receive_context(_ctx((F1, F2), [F1, F2, F3], ms))
        answers[profile] = dm.compare(F1, F2)
    assert answers == {"stationary": Answer.BETTER, "moderate": Answer.WORSE,
                       "high": Answer.WORSE}
    # a tie: |Δu| < 0.01
    tie = {tuple(F1): {"speed": 1.0, "torque": 10.0, "survived": 1.0},
           tuple(F2): {"speed": 1.005, "torque": 10.0, "survived": 1.0}}
    dm = Go2ProfileDM("high")
    dm.receive_context(_ctx((F1, F2), [F1, F2], tie))
    assert dm.compare(F1, F2) == Answer.INDIFFERENT
    # the end of the run: the EP member of highest utility is the choice
    snap = {tuple(F2): {"policy/a_w1": np.ones((2, 2))}}  # moderate picks F2
    dm = Go2ProfileDM("moderate")
    with pytest.raises(ValueError, match="not a policy snapshot"):
        dm.receive_context(_ctx(None, [F1, F2, F3], ms, snap))
    dm = Go2ProfileDM("stationary")
    dm.receive_context(_ctx(None, [F1, F2, F3], ms))
    assert dm.choice["objectives"] == list(F1) and dm.choice["policy"] is None
    with pytest.raises(RuntimeError, match="needs the measures"):
        Go2ProfileDM("high").compare(F1, F2)


def test_snapshot_codec_round_trip():
    from pbmorl.core.moppo import MOPPO, MOPPOConfig

    trainer = MOPPO("MO-Swimmer-v2", np.array([[0.5, 0.5]]), MOPPOConfig(num_envs=1,
                    num_steps=32, num_minibatches=1, torch_threads=1), seed=0)
    snap = trainer.snapshot(0)
    back = decode_policy(encode_policy(snap))
    assert set(back) < set(snap) and "adam/m/0" not in back
    for k, v in back.items():
        np.testing.assert_array_equal(v, np.asarray(snap[k]))
    with pytest.raises(ValueError, match="not an encoded policy"):
        decode_policy("not base64 !")


_TINY = {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 1,
         "eval_episodes": 1, "torch_threads": 1}


def test_pbmorl_on_go2_answers_follow_the_profile():
    from pbmorl.algorithm import PBMORL
    from pbmorl.core.interface import Budget

    dm = Go2ProfileDM("high")
    r = PBMORL().run("Go2-v0", Budget(6 * 128 * 6), 0, decision_maker=dm,
                     config={"n_queries": 3, "moppo": _TINY, "iterations_per_round": 1},
                     progress=False)
    by_vector = {p.objectives: p.measures for p in r.points}
    assert len(r.queries) == 3
    for q in r.queries:
        u = [dm.utility_of(by_vector[tuple(F)]) for F in q["pair"]]
        expected = 0 if abs(u[0] - u[1]) < 0.01 else (1 if u[0] > u[1] else -1)
        assert q["answer"] == expected
    # the choice is the EP member of highest utility, with a policy that decodes
    ep_u = [dm.utility_of(m) for m in r.extra["ep_measures"]]
    assert dm.choice["utility"] == pytest.approx(max(ep_u))
    assert decode_policy(dm.choice["policy"])["policy/a_w1"].shape == (48, 64)


@pytest.mark.parametrize("reward", ["basic", "complex"])
def test_scalarized_ppo_runs_and_is_deterministic(reward):
    from baselines.scalarized_ppo import RSL_RL_PPO, ScalarizedPPO
    from pbmorl.core.interface import Budget

    config = {"reward": reward, "weights": list(COMPLEX_WEIGHTS[3]), "eval_every": 2,
              "moppo": {**RSL_RL_PPO, **_TINY}}
    runs = [ScalarizedPPO().run("Go2-v0", Budget(128 * 3), 4, config=config, progress=False)
            for _ in range(2)]
    a, b = runs
    assert [p.iteration for p in a.points] == [1, 2]  # every 2nd iteration and the last
    assert a.ep_objectives.shape == (1, 2) and a.train_env_steps == 384
    np.testing.assert_array_equal(a.ep_objectives, b.ep_objectives)
    chosen = a.extra["chosen"]
    assert chosen["objectives"] == a.ep_objectives[0].tolist()
    assert set(chosen["measures"]) >= {"speed", "torque", "survived"}
    assert decode_policy(chosen["policy"])["policy/a_w3"].shape == (64, 12)
    with pytest.raises(ValueError, match="runs on Go2-v0"):
        ScalarizedPPO().run("MO-Swimmer-v2", Budget(128), 0, config=config, progress=False)
