"""The MOPPO profile (:mod:`pbmorl.core.moppo.profile`) and the two-thread update: neither
changes a number."""

from __future__ import annotations

import time

import numpy as np
import pytest

from pbmorl.core.moppo import MOPPO, MOPPOConfig
from pbmorl.core.moppo.profile import PHASES, PhaseProfile, attach_profile

_CFG = MOPPOConfig(num_steps=64, num_minibatches=4, update_epochs=2, torch_threads=1)


def _trainer(task: str = "MO-Swimmer-v2", K: int = 2, cfg: MOPPOConfig = _CFG) -> MOPPO:
    w = np.linspace([1.0, 0.0], [0.0, 1.0], K)
    return MOPPO(task, w, cfg, seed=4, total_iterations=3, nthread=1)


def test_profile_leaves_the_numbers_and_sums_to_the_wall_time():
    plain, profiled = _trainer(), _trainer()
    profile = attach_profile(profiled)
    t0 = time.perf_counter()
    for _ in range(2):
        a, b = plain.step(), profiled.step()
        np.testing.assert_array_equal(a.objectives, b.objectives)
    wall = time.perf_counter() - t0
    np.testing.assert_array_equal(plain.policy.flat.detach().numpy(),
                                  profiled.policy.flat.detach().numpy())
    assert set(profile.seconds) == set(PHASES)
    for phase in ("physics", "kernels", "inference", "normalisation", "update", "evaluation"):
        assert profile.seconds[phase] > 0, phase
    assert sum(profile.seconds.values()) < wall  # the profiled trainer's share of the loop
    assert sum(profile.shares().values()) == pytest.approx(1.0)
    profile.detach()
    assert "collect_rollouts" not in vars(profiled) and "step" not in vars(profiled.collector.sim)
    assert type(profiled.collector.sim.batch).__name__ == "Batch"


def test_phases_are_exclusive_and_evaluation_absorbs():
    p = PhaseProfile()
    inner = p.timed("physics", lambda: time.sleep(0.03))

    def outer() -> None:
        time.sleep(0.02)
        inner()

    p.timed("update", outer)()
    p.timed("evaluation", outer)()
    assert p.seconds["physics"] == pytest.approx(0.03, abs=0.015)
    assert p.seconds["update"] == pytest.approx(0.02, abs=0.015)
    assert p.seconds["evaluation"] == pytest.approx(0.05, abs=0.02)
    with pytest.raises(ValueError, match="unknown phase"):
        p.timed("nope", outer)


@pytest.mark.parametrize("task,K,ent", [("MO-Hopper-v2", 3, 0.01), ("Go2-v0", 2, 0.01),
                                         ("MO-Swimmer-v2", 2, 0.0)])
def test_two_thread_update_gives_the_same_parameters(task, K, ent):
    cfg = MOPPOConfig(num_steps=32, num_minibatches=4, update_epochs=2, torch_threads=1,
                      ent_coef=ent)
    one, two = _trainer(task, K, cfg), _trainer(task, K, cfg)
    two.update_threads = 2
    for _ in range(2):
        a, b = one.train_iteration(), two.train_iteration()
        for field in ("policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    np.testing.assert_array_equal(one.policy.flat.detach().numpy(),
                                  two.policy.flat.detach().numpy())
