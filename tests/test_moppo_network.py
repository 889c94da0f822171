"""MOPPO's network and learning-rate options for legged robots (rsl_rl's: 512-256-128 ELU, a
KL-targeted learning rate), checked against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pbmorl.core.moppo import MOPPO, MOPPOConfig
from pbmorl.core.moppo.optim import BatchedAdam
from pbmorl.core.moppo.policy import PARAM_NAMES, PolicyPopulation

TINY = {"num_envs": 2, "num_steps": 16, "num_minibatches": 2, "update_epochs": 2,
        "torch_threads": 1, "eval_episodes": 1}


def _reference_mlp(x: np.ndarray, layers: list[tuple[np.ndarray, np.ndarray]], act) -> np.ndarray:
    """An MLP written out layer by layer (the last layer linear)."""
    for i, (w, b) in enumerate(layers):
        x = x @ w + b
        if i < len(layers) - 1:
            x = act(x)
    return x


def test_a_deep_elu_network_has_the_stated_shapes_and_forward_pass():
    pop = PolicyPopulation(2, 7, 3, 2, (16, 8, 4), torch.Generator().manual_seed(0),
                           torch.float64, activation="elu")
    assert pop.shapes["a_w1"] == (7, 16) and pop.shapes["a_w3"] == (8, 4)
    assert pop.shapes["a_w4"] == (4, 3) and pop.shapes["c_w4"] == (4, 2)
    n_params = 2 * (7 * 16 + 16 + 16 * 8 + 8 + 8 * 4 + 4) + 4 * 3 + 3 + 3 + 4 * 2 + 2
    assert pop.flat.shape == (2, n_params)
    x = np.random.default_rng(1).normal(size=(2, 5, 7)) * 3

    def elu(z):  # Clevert et al. 2016, α = 1
        return np.where(z > 0, z, np.exp(z) - 1)

    for k in range(2):
        layers = [(pop.numpy_view(f"a_w{i}")[k], pop.numpy_view(f"a_b{i}")[k])
                  for i in range(1, 5)]
        expect = _reference_mlp(x[k], layers, elu)
        np.testing.assert_allclose(pop.mean_np(x)[k], expect, rtol=1e-12, atol=1e-12)
        torch_mean = pop.mean(torch.as_tensor(x)).detach().numpy()[k]
        np.testing.assert_allclose(torch_mean, expect, rtol=1e-12, atol=1e-12)


def test_pgmorl_network_keeps_its_layout():
    pop = PolicyPopulation(1, 5, 2, 2, 16, torch.Generator().manual_seed(0))
    assert pop.param_names == PARAM_NAMES
    assert PARAM_NAMES == ("a_w1", "a_b1", "a_w2", "a_b2", "a_w3", "a_b3", "log_std",
                           "c_w1", "c_b1", "c_w2", "c_b2", "c_w3", "c_b3")
    assert MOPPOConfig(hidden=16).hidden_widths == (16, 16)


def test_orthogonal_layers_of_a_deep_network():
    pop = PolicyPopulation(1, 6, 2, 2, (12, 6), torch.Generator().manual_seed(3))
    w2 = pop.numpy_view("a_w2")[0].astype(np.float64)  # (12, 6): orthonormal columns × √2
    np.testing.assert_allclose(w2.T @ w2, 2.0 * np.eye(6), atol=1e-5)


@pytest.mark.parametrize("bad", [0, (), (8, 0), (8, True), "64"])
def test_bad_hidden_widths_are_refused(bad):
    with pytest.raises(ValueError, match="hidden"):
        MOPPOConfig(**TINY, hidden=bad).resolve("MO-Swimmer-v2")


def test_bad_activation_and_kl_target_are_refused():
    with pytest.raises(ValueError, match="activation"):
        MOPPOConfig(**TINY, activation="relu").resolve("MO-Swimmer-v2")
    with pytest.raises(ValueError, match="desired_kl"):
        MOPPOConfig(**TINY, desired_kl=0.0).resolve("MO-Swimmer-v2")


def test_hidden_from_a_json_record_is_a_tuple():
    assert MOPPOConfig(hidden=[32, 16]).hidden == (32, 16)


def test_adaptive_rate_follows_rsl_rls_rule():
    p = torch.zeros(4, 3, requires_grad=True)
    opt = BatchedAdam([p], adaptive_lr=1e-3)
    desired = 0.01
    # above 2·target: ÷1.5; below target/2 and > 0: ×1.5; in between or exactly 0: kept
    lr = opt.adapt_lr(torch.tensor([0.03, 0.001, 0.01, 0.0]), desired)
    np.testing.assert_allclose(lr.numpy(), [1e-3 / 1.5, 1.5e-3, 1e-3, 1e-3])
    for _ in range(40):
        opt.adapt_lr(torch.tensor([1.0, 1e-6, 0.01, 0.0]), desired)
    np.testing.assert_allclose(opt.lr.numpy(), [1e-5, 1e-2, 1e-3, 1e-3])  # floor and cap


def test_per_slot_rates_scale_each_slots_step():
    p = torch.zeros(2, 3, requires_grad=True)
    opt = BatchedAdam([p], adaptive_lr=1e-3)
    opt.lr = torch.tensor([1e-3, 4e-3], dtype=torch.float64)
    p.grad = torch.ones(2, 3)
    opt.step(opt.lr)
    # Adam's first step moves every parameter by -lr (m̂ = g, v̂ = g², |g| ≫ ε)
    np.testing.assert_allclose(p.detach().numpy(), [[-1e-3] * 3, [-4e-3] * 3], rtol=1e-4)


def test_adaptive_rate_is_slot_state():
    opt = BatchedAdam([torch.zeros(3, 2, requires_grad=True)], adaptive_lr=1e-3)
    opt.lr = torch.tensor([1e-4, 2e-4, 3e-4], dtype=torch.float64)
    opt.copy_slot(0, 2)
    assert float(opt.lr[2]) == 1e-4
    state = opt.slot_state(1)
    opt.reset_slot(1)
    assert float(opt.lr[1]) == 1e-3
    opt.load_slot_state(1, state)
    assert float(opt.lr[1]) == 2e-4


def _trainer(**cfg):
    return MOPPO("MO-Swimmer-v2", np.array([[0.5, 0.5], [0.9, 0.1]]),
                 MOPPOConfig(**{**TINY, **cfg}), seed=0, total_iterations=4)


def test_training_with_adaptive_rate_moves_the_rates_and_keeps_them_apart():
    tr = _trainer(desired_kl=0.001, hidden=(16, 8), activation="elu", learning_rate=1e-3)
    for _ in range(3):
        tr.train_iteration()
    lr = tr.optimizer.lr.numpy()
    assert (lr != 1e-3).all()  # every minibatch after the first adapts it
    assert tr.learning_rate() == 1e-3  # no annealing under the adaptive schedule


def test_snapshot_of_an_elu_network_restores_and_refuses_a_tanh_population(tmp_path):
    src = _trainer(desired_kl=0.01, hidden=(16, 8), activation="elu")
    src.train_iteration()
    path = tmp_path / "p.npz"
    src.save_slot(1, path)
    dst = _trainer(desired_kl=0.01, hidden=(16, 8), activation="elu")
    meta = dst.load_slot(0, path)
    assert meta["hidden"] == [16, 8] and meta["activation"] == "elu"
    np.testing.assert_array_equal(dst.policy.numpy_view("a_w3")[0],
                                  src.policy.numpy_view("a_w3")[1])
    assert float(dst.optimizer.lr[0]) == float(src.optimizer.lr[1])
    tanh = _trainer(hidden=(16, 8))
    with pytest.raises(ValueError, match="activation"):
        tanh.load_slot(0, path)


def test_torch_init_draws_linear_layers_bounds():
    pop = PolicyPopulation(1, 50, 3, 2, (40, 20), torch.Generator().manual_seed(0),
                           torch.float64, activation="elu", init="torch")
    for name, fan_in in (("a_w1", 50), ("a_b1", 50), ("a_w2", 40), ("c_w3", 20)):
        v = pop.numpy_view(name)[0]
        bound = 1 / np.sqrt(fan_in)
        assert np.abs(v).max() <= bound and np.abs(v).max() > 0.9 * bound
        # U(-b, b) has variance b²/3
        assert abs(v.var() - bound ** 2 / 3) < 0.25 * bound ** 2 / 3 or v.size < 100
    assert float(pop.numpy_view("log_std")[0].max()) == 0.0  # std 1
    with pytest.raises(ValueError, match="init"):
        MOPPOConfig(**TINY, init="xavier").resolve("MO-Swimmer-v2")


def test_a_non_finite_loss_leaves_the_adaptive_rates_as_they_were(monkeypatch):
    from pbmorl.core.moppo import update
    from pbmorl.core.moppo.results import MOPPODivergedError

    tr = _trainer(desired_kl=0.01, learning_rate=1e-3)
    real = update._ppo_loss

    def poisoned(*args, **kwargs):  # slot 1's loss NaN; the KL estimates 0 < kl < target / 2
        loss, stats = real(*args, **kwargs)
        stats[3] = 1e-4
        return loss * torch.tensor([1.0, float("nan")], dtype=loss.dtype), stats

    monkeypatch.setattr(update, "_ppo_loss", poisoned)
    with pytest.raises(MOPPODivergedError):
        tr.train_iteration()
    np.testing.assert_array_equal(tr.optimizer.lr.numpy(), [1e-3, 1e-3])  # not ×1.5


@pytest.mark.parametrize("activation", ["tanh", "elu"])
def test_a_snapshots_rollout_action_is_its_networks_mean(activation):
    """pbmorl.interactive.render.policy_action (videos, Fig. 2B snapshots) runs the snapshot's
    own network: an ELU actor must not be read as PGMORL's tanh one."""
    from pbmorl.interactive.render import policy_action

    tr = _trainer(hidden=(16, 8), activation=activation)
    tr.train_iteration()
    snap = tr.snapshot(1)
    obs = np.random.default_rng(2).normal(size=tr.obs_dim) * 2
    z = np.clip((obs - snap["obs_rms/mean"]) / np.sqrt(snap["obs_rms/var"] + 1e-8), -10, 10)
    act = np.tanh if activation == "tanh" else (lambda v: np.where(v > 0, v, np.exp(v) - 1))
    layers = [(snap[f"policy/a_w{i}"], snap[f"policy/a_b{i}"][0]) for i in (1, 2, 3)]
    np.testing.assert_allclose(policy_action(snap, obs, 10.0, 1e-8),
                               _reference_mlp(z, layers, act), rtol=1e-6, atol=1e-7)
