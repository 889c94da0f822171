"""Independent runs side by side: a trainer with one seed per slot gives, slot by slot, the
numbers of one-slot trainers with those seeds (:mod:`pbmorl.core.moppo.streams`)."""

from __future__ import annotations

import numpy as np
import pytest

from pbmorl.core.moppo import MOPPO, MOPPOConfig
from pbmorl.core.moppo.streams import SlotNormal, make_streams

_CFG = MOPPOConfig(num_steps=64, num_minibatches=4, update_epochs=2, torch_threads=1)


def _run(task: str, weights: np.ndarray, seed, iterations: int = 2):
    trainer = MOPPO(task, weights, _CFG, seed=seed, total_iterations=3, nthread=1)
    results = [trainer.step() for _ in range(iterations)]
    return trainer, results


@pytest.mark.parametrize("task", ["MO-Hopper-v2", "MO-Humanoid-v2"])
def test_slots_with_their_own_seeds_equal_separate_runs(task):
    seeds = [3, 11, 7]
    w = np.array([[1.0, 0.0], [0.5, 0.5], [0.2, 0.8]])
    batched, res = _run(task, w, seeds)
    for k, s in enumerate(seeds):
        alone, ref = _run(task, w[k:k + 1], s)
        np.testing.assert_array_equal(batched.policy.flat.detach().numpy()[k],
                                      alone.policy.flat.detach().numpy()[0])
        for a, b in zip(res, ref, strict=True):
            np.testing.assert_array_equal(a.objectives[k], b.objectives[0])
            np.testing.assert_array_equal(a.stats.value_loss[k], b.stats.value_loss[0])
        np.testing.assert_array_equal(batched.obs_norm.rms.mean[k], alone.obs_norm.rms.mean[0])
        assert batched.episode_count(k) == alone.episode_count(0)


def test_one_seed_keeps_the_shared_streams():
    st = make_streams(5, 3)
    assert not st.per_slot and st.copy_seeds(2) is None and st.eval_seeds(None) == 5 + 1_000_003
    assert isinstance(st.rng, np.random.Generator)
    per = make_streams([5, 6, 9], 3)
    assert per.per_slot and per.copy_seeds(2) == [5, 6, 6, 7, 9, 10]
    assert per.eval_seeds(None) == [1_000_008, 1_000_009, 1_000_012]
    with pytest.raises(ValueError, match="one seed per slot"):
        make_streams([1, 2], 3)


def test_slot_normal_draws_each_row_from_its_generator():
    draws = SlotNormal([np.random.default_rng(s) for s in (1, 2)]).standard_normal(
        (2, 3, 4), dtype=np.float32)
    for k, s in enumerate((1, 2)):
        expect = np.random.default_rng(s).standard_normal((3, 4), dtype=np.float32)
        np.testing.assert_array_equal(draws[k], expect)
