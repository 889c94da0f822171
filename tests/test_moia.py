"""MOIA-style evolution: its operators on hand-built cases and its archive's growth on MMSD."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.moia import MOIA, crowding_distance, polynomial_mutation, sbx
from pbmorl.core.archive import nondominated_mask
from pbmorl.core.interface import Budget
from pbmorl.core.metrics import hypervolume


def test_crowding_distance_hand_built():
    F = np.array([[0.0, 4.0], [1.0, 2.0], [3.0, 1.0], [4.0, 0.0]])
    d = crowding_distance(F)
    assert np.isinf(d[0]) and np.isinf(d[3])
    # point 1: (3 − 0)/4 + (4 − 1)/4 = 1.5; point 2: (4 − 1)/4 + (2 − 0)/4 = 1.25
    np.testing.assert_allclose(d[1:3], [1.5, 1.25])


def test_operators_stay_in_bounds_and_concentrate_with_large_eta():
    rng = np.random.default_rng(0)
    p1 = rng.uniform(-1, 1, size=(500, 36))
    p2 = rng.uniform(-1, 1, size=(500, 36))
    c = sbx(p1, p2, eta=15.0, prob=1.0, low=-1.0, high=1.0, rng=rng)
    assert (c >= -1).all() and (c <= 1).all()
    tight = sbx(p1, p2, eta=1e6, prob=1.0, low=-1.0, high=1.0, rng=rng)
    near = np.minimum(np.abs(tight - p1), np.abs(tight - p2))
    assert near.max() < 1e-3  # β → 1: children equal a parent
    np.testing.assert_array_equal(sbx(p1, p2, 15.0, 0.0, -1, 1, rng), p1)  # no crossover
    m = polynomial_mutation(p1, eta=20.0, prob=1 / 36, low=-1.0, high=1.0, rng=rng)
    assert (m >= -1).all() and (m <= 1).all()
    changed = (m != p1).mean()
    assert 0.01 < changed < 0.05  # about 1/36 of the genes


def test_archive_hypervolume_grows_over_generations():
    r = MOIA().run("MMSD-v1", Budget(12 * 100 * 41), seed=0, progress=False)
    hv = np.array(r.extra["hypervolume_per_generation"])
    assert len(hv) == 40 and hv[-1] > hv[0] * 1.1
    assert (np.diff(hv) > -0.02).all()  # truncation may lose a little, never much
    assert r.train_env_steps == 12 * 100 * 41 and len(r.ep_objectives) <= 100
    assert nondominated_mask(r.ep_objectives).all()
    assert hypervolume(r.ep_objectives) == pytest.approx(hv[-1])


def test_moia_rejects_mujoco_and_small_budgets():
    with pytest.raises(ValueError, match="not MMSD"):
        MOIA().run("MO-Swimmer-v2", Budget(10**6), seed=0, progress=False)
    with pytest.raises(ValueError, match="smaller than one rollout"):
        MOIA().run("MMSD-v1", Budget(100), seed=0, progress=False)
    r = MOIA().run("MMSD-ref-v1", Budget(12 * 200 * 3), seed=1, progress=False)
    assert len(r.ep_objectives) > 0
