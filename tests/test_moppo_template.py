"""MOPPO as a template: its public extension points behave as its class docstring says."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
import torch

from pbmorl.core.moppo import MOPPO, MOPPOConfig, Rollout, TransitionBatch, UpdateStats
from pbmorl.core.moppo.update import TransitionBatch as _Batch
from pbmorl.core.weights import das_dennis

SMALL = MOPPOConfig(num_envs=2, num_steps=32, num_minibatches=4, update_epochs=2,
                    torch_threads=1)


def _make(task: str = "MO-Swimmer-v2", K: int = 2, seed: int = 0, cls: type = MOPPO,
          **kw) -> MOPPO:
    m = 3 if task.startswith("MMSD") else 2
    return cls(task, das_dennis(m, 5)[:K], SMALL, seed=seed, total_iterations=4, **kw)


def _flat(t: MOPPO) -> np.ndarray:
    """All slots' parameters, (K, P), through the public slot state."""
    return np.stack([np.concatenate([v.ravel() for key, v in t.slot_state(k).items()
                                     if key.startswith("policy/")]) for k in range(t.K)])


def _offsets(t: MOPPO, prefix: str) -> np.ndarray:
    """Mask over _flat's columns of the parameters whose name starts with ``prefix``."""
    state = t.slot_state(0)
    return np.concatenate([np.full(v.size, key.startswith(f"policy/{prefix}"))
                           for key, v in state.items() if key.startswith("policy/")])


class CriticOnly(MOPPO):
    """An update that fits the critic alone, over the shared minibatches; records what it saw."""

    def update(self, rollout: Rollout) -> UpdateStats:
        batch = self.transitions(rollout, torch.zeros(self.K, self.cfg.batch_size,
                                                      dtype=self.dtype))
        self.seen: list[torch.Tensor] = []
        self.batch = batch
        lr = self.learning_rate()
        for _ in range(self.cfg.update_epochs):
            for mb in self.minibatches(batch):
                self.seen.append(mb.indices.clone())
                for name in ("obs", "returns"):  # a minibatch holds its rows of the batch
                    full, part = getattr(batch, name), getattr(mb, name)
                    expect = torch.stack([full[k, mb.indices[k]] for k in range(self.K)])
                    assert torch.equal(part, expect)
                loss = 0.5 * ((self.value(mb.obs) - mb.returns) ** 2).mean(dim=(1, 2))
                self.gradient_step(loss, lr)
        zeros = np.zeros(self.K)
        return UpdateStats(zeros, zeros, zeros, zeros, zeros)


def test_an_overridden_update_sees_the_default_minibatches_and_takes_effect(monkeypatch):
    recorded: list[torch.Tensor] = []
    real_get = _Batch.get

    def spy(self, num_minibatches, generator):
        for mb in real_get(self, num_minibatches, generator):
            recorded.append(mb.indices.clone())
            yield mb

    default = _make()
    custom = _make(cls=CriticOnly)
    g = torch.Generator()
    g.set_state(custom.generator.get_state())
    before = _flat(custom)
    monkeypatch.setattr(_Batch, "get", spy)
    default.train_iteration()
    monkeypatch.undo()
    custom.train_iteration()
    assert len(custom.seen) == len(recorded) == SMALL.update_epochs * SMALL.num_minibatches
    for a, b in zip(custom.seen, recorded, strict=True):
        assert torch.equal(a, b)
    # each epoch: one permutation per slot, torch.rand(K, N) argsorted, cut in order
    K, N = 2, SMALL.batch_size
    per_epoch = SMALL.num_minibatches
    for e in range(SMALL.update_epochs):
        perm = torch.argsort(torch.rand(K, N, generator=g), dim=1)
        assert torch.equal(torch.cat(custom.seen[e * per_epoch:(e + 1) * per_epoch], 1), perm)
    # the critic-only update moved the critic and left the actor (zero gradient) untouched
    after, critic = _flat(custom), _offsets(custom, "c_")
    assert not np.allclose(after[:, critic], before[:, critic])
    np.testing.assert_array_equal(after[:, ~critic], before[:, ~critic])
    assert not np.array_equal(_flat(default)[:, ~critic], before[:, ~critic])


def test_the_default_update_is_ppo_on_transitions_of_the_rollout():
    """update(rollout) equals ppo_update on transitions built from the same rollout."""
    from pbmorl.core.moppo.gae import scalarize_advantages

    a, b = _make(seed=3), _make(seed=3)
    ra, rb = a.collect_rollouts(), b.collect_rollouts()
    np.testing.assert_array_equal(ra.advantages, rb.advantages)
    a.update(ra)
    scalar = scalarize_advantages(rb.advantages, b.reward_scale, b.weights)
    batch = b.transitions(rb, b.to_slots(scalar))
    assert isinstance(batch, TransitionBatch) and batch.size == SMALL.batch_size
    b.ppo_update(batch)
    np.testing.assert_array_equal(_flat(a), _flat(b))


def test_loading_a_state_makes_the_slot_evaluate_as_the_source():
    src = _make(K=2, seed=1)
    src.step()
    src.step()
    dst = _make(K=3, seed=7, eval_seed=src.eval_seed)
    dst.step()
    weight = dst.weights[1].copy()
    dst.load_slot_state(1, src.slot_state(0))
    F_src, _ = src.evaluate()
    F_dst, _ = dst.evaluate()
    np.testing.assert_array_equal(F_dst[1], F_src[0])
    assert not np.array_equal(F_dst[0], F_src[0])
    raw = np.random.default_rng(0).normal(size=(1, 4, src.obs_dim))
    np.testing.assert_array_equal(dst.act(np.repeat(raw, 3, 0))[1],
                                  src.act(np.repeat(raw, 2, 0))[0])
    snap = dst.snapshot(1)  # a fresh Adam state, the weight kept
    assert '"adam_steps": 0.0' in str(snap["meta"]) and not snap["adam/m/0"].any()
    np.testing.assert_array_equal(dst.weights[1], weight)
    bad = {k: v for k, v in src.slot_state(0).items() if k != "obs_rms/var"}
    with pytest.raises(ValueError, match="obs_rms/var"):
        dst.load_slot_state(0, bad)


GO2 = MOPPOConfig(num_envs=1, num_steps=16, num_minibatches=1, update_epochs=1,
                  eval_episodes=1, torch_threads=1)


def test_the_evaluation_seed_is_what_the_protocol_resets_with():
    """The Go2's reset is random: the evaluation copies reset with ``eval_seed``."""
    t = MOPPO("Go2-v0", np.array([[0.5, 0.5]]), GO2, eval_seed=123)
    F, steps = t.evaluate()
    assert t.eval_seed == 123 and t.eval_episodes == 1
    env = gymnasium.make("Go2-v0")
    obs, _ = env.reset(seed=123)
    total, n, done = np.zeros(2), 0, False
    while not done:
        obs, r, term, trunc, _ = env.step(t.act(obs[None, None])[0, 0])
        total, n, done = total + r, n + 1, term or trunc
    np.testing.assert_allclose(F[0], total, rtol=1e-6)
    assert steps == n
    other = MOPPO("Go2-v0", np.array([[0.5, 0.5]]), GO2)  # the same policy, the default seed
    np.testing.assert_array_equal(other.act(obs[None, None]), t.act(obs[None, None]))
    assert not np.allclose(other.evaluate()[0], F)


def test_evaluation_options_choose_the_evaluated_objectives():
    """A one-objective training reward (a simulator option) evaluated on the task's own
    objectives and measures where ``eval_env_options`` says so."""
    options = {"reward": "basic", "reward_weights": [0.5, 0.5]}
    own = MOPPO("Go2-v0", np.ones((1, 1)), GO2, env_options=options)
    task = MOPPO("Go2-v0", np.ones((1, 1)), GO2, env_options=options, eval_env_options={})
    assert own.m == task.m == 1
    F_own, _ = own.evaluate()
    F_task, _ = task.evaluate()
    assert F_own.shape == (1, 1) and F_task.shape == (1, 2)
    assert {"speed", "torque", "survived"} <= set(task.last_measures)
    np.testing.assert_allclose(F_own[0, 0], 0.5 * F_task[0, 0] + 0.5 * F_task[0, 1],
                               rtol=1e-6, atol=1e-6)


class KeepsRollout(MOPPO):
    def update(self, rollout: Rollout) -> UpdateStats:
        self.rollout = rollout
        return super().update(rollout)


@pytest.mark.parametrize("keep", [False, True])
def test_next_observations_arrive_when_asked(keep):
    t = _make("MMSD-v1", K=1, cls=KeepsRollout, keep_next_obs=keep)
    assert t.keep_next_obs is keep
    t.train_iteration()
    buf = t.rollout.buffer
    if not keep:
        assert buf.next_obs is None
        return
    T = SMALL.num_steps
    assert buf.next_obs.shape == (T, 1, 2, t.obs_dim)
    go_on = ~buf.done[:-1]  # the next observation is the next step's, unless an episode ended
    np.testing.assert_array_equal(buf.next_obs[:-1][go_on], buf.obs[1:][go_on])
    assert buf.done.any() and not np.array_equal(buf.next_obs[:-1][~go_on],
                                                 buf.obs[1:][~go_on])


def test_conditioning_inputs_reach_the_rollout_and_the_critic():
    t = _make(K=2, cls=KeepsRollout, condition_dim=2)
    t.set_conditions(0, np.array([0.25, 0.75]))
    t.set_conditions(1, np.array([[1.0, 0.0], [0.0, 1.0]]))
    t.train_iteration()
    obs = t.rollout.buffer.obs
    assert obs.shape[-1] == t.obs_dim + 2
    np.testing.assert_array_equal(obs[:, 0, :, -2:], np.broadcast_to([0.25, 0.75], (32, 2, 2)))
    np.testing.assert_array_equal(obs[:, 1, 1, -2:], np.broadcast_to([0.0, 1.0], (32, 2)))
    x = obs[0, :, :, :-2]  # (K, n, obs_dim)
    v = t.value_np(x, t.conditions)
    np.testing.assert_allclose(v, t.value(torch.as_tensor(obs[0])).detach().numpy(), rtol=1e-5,
                               atol=1e-6)
    assert not np.allclose(t.value_np(x, np.zeros((2, 1, 2))), v)


def test_episode_statistics_of_training():
    t = _make("MMSD-v1", K=1, cls=KeepsRollout)
    t.train_iteration()
    seen = t.episode_count(0)
    t.train_iteration()
    buf = t.rollout.buffer
    ended = int(buf.done[:, 0].sum())
    assert seen > 0 and t.episode_count(0) == seen + ended
    new = t.returns_since(0, seen)
    assert len(new) == ended and len(t.recent_returns(0)) == seen + ended
    np.testing.assert_array_equal(t.recent_returns(0)[-ended:], new)
    # the raw returns of the first episode that started and ended in this rollout
    copy = 0
    ends = np.flatnonzero(buf.done[:, 0, copy])
    first, second = ends[0], ends[1]
    own = buf.raw_rewards[first + 1:second + 1, 0, copy].sum(axis=0)
    assert any(np.allclose(own, r) for r in new)
    assert len(t.episode_lengths) >= seen + ended and set(t.episode_lengths) <= {12}
