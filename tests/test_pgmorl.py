"""PGMORL-lite: the prediction model, buffers, candidates and greedy selection, and smoke runs."""

from __future__ import annotations

import numpy as np
import pytest

import envs
from baselines.pgmorl import (
    PGMORL,
    PerformanceBuffers,
    PredictionModel,
    candidate_weights,
    fit_hyperbolic,
    greedy_select,
    hyperbolic,
)
from pbmorl.core.interface import Budget
from pbmorl.core.metrics import hypervolume, sparsity

TINY = {"moppo": {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 2,
                  "torch_threads": 1}}


def test_hyperbolic_matches_the_papers_form():
    x = np.linspace(-1, 2, 7)
    A, a, b, c = 3.0, 4.0, 0.5, -1.0
    e = np.exp(a * (x - b))
    np.testing.assert_allclose(hyperbolic(x, A, a, b, c), A * (e - 1) / (e + 1) + c)


def test_fit_recovers_a_known_hyperbolic_curve():
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 1, 60)
    truth = (40.0, 8.0, 0.4, 10.0)
    y = hyperbolic(x, *truth) + rng.normal(0, 0.5, size=60)
    p = fit_hyperbolic(x, y, np.ones(60))
    grid = np.linspace(0, 1, 11)
    np.testing.assert_allclose(hyperbolic(grid, *p), hyperbolic(grid, *truth), atol=1.5)


def test_prediction_model_uses_nearby_records():
    model = PredictionModel(2)
    rng = np.random.default_rng(1)
    for w1 in np.linspace(0, 1, 12):
        w = np.array([w1, 1 - w1])
        d = np.array([hyperbolic(w1, 30, 6, 0.5, 5), hyperbolic(1 - w1, 20, 6, 0.5, 0)])
        model.add(w, np.array([100.0, 100.0]), np.array([100.0, 100.0]) + d
                  + rng.normal(0, 0.2, 2))
    cands = np.array([[0.9, 0.1], [0.1, 0.9]])
    pred = model.predict(np.array([100.0, 100.0]), cands)
    expect = 100 + np.array([[hyperbolic(0.9, 30, 6, 0.5, 5), hyperbolic(0.1, 20, 6, 0.5, 0)],
                             [hyperbolic(0.1, 30, 6, 0.5, 5), hyperbolic(0.9, 20, 6, 0.5, 0)]])
    np.testing.assert_allclose(pred, expect, atol=2.0)


def test_candidate_weights_within_45_degrees():
    c = candidate_weights(np.array([0.5, 0.5]), 7, np.random.default_rng(0))
    assert len(c) == 7 and np.allclose(c.sum(1), 1) and (c >= 0).all()
    edge = candidate_weights(np.array([1.0, 0.0]), 7, np.random.default_rng(0))
    assert len(edge) == 4  # the three directions below the first quadrant are dropped
    w = np.array([0.2, 0.3, 0.5])
    c3 = candidate_weights(w, 7, np.random.default_rng(0))
    cos = c3 @ w / (np.linalg.norm(c3, axis=1) * np.linalg.norm(w))
    assert 2 <= len(c3) <= 7 and (cos >= np.cos(np.pi / 4) - 1e-9).all()


def test_performance_buffers_keep_the_two_farthest_per_bucket():
    buf = PerformanceBuffers(2)
    for r in (1.0, 3.0, 2.0):
        buf.insert(np.array([r, r]), f"r{r}")  # all at 45°: one bucket
    assert not buf.insert(np.array([-1.0, 5.0]), "neg")
    assert [p for _, p in buf.entries()] == ["r3.0", "r2.0"]
    buf.insert(np.array([5.0, 0.1]), "flat")
    assert len(buf.entries()) == 3


def test_greedy_selection_maximises_hv_minus_sparsity():
    front = np.array([[1.0, 3.0], [3.0, 1.0]])
    pred = np.array([[0.5, 0.5], [2.0, 2.0], [2.5, 2.6]])
    first = greedy_select(pred, front, 1, alpha=0.0)
    assert first == [2]  # the largest hypervolume gain
    # with a heavy sparsity weight the choice follows −α·S
    scores = [hypervolume(np.vstack([front, p])) - 100 * sparsity(np.vstack([front, p]))
              for p in pred]
    assert greedy_select(pred, front, 1, alpha=100.0) == [int(np.argmax(scores))]
    assert sorted(greedy_select(pred, front, 3, alpha=0.0)) == [0, 1, 2]


@pytest.mark.parametrize("task", list(envs.MUJOCO_TASK_IDS) + ["MMSD-v1"])
def test_pgmorl_smoke(task):
    spec = envs.task_spec(task)
    K = 6 if spec.n_obj == 2 else 21
    cfg = dict(TINY) if spec.kind == "mujoco" else {
        "moppo": {"num_minibatches": 4, "update_epochs": 1, "torch_threads": 1}}
    batch = 128 if spec.kind == "mujoco" else 512
    r = PGMORL().run(task, Budget(K * batch * 6), seed=0,
                     config={**cfg, "warmup_share": 0.34, "generation_share": 0.17},
                     progress=False)
    assert r.train_env_steps == K * batch * 6 and len(r.points) == 6 * K
    generations = (6 - round(0.34 * 6)) // max(1, round(0.17 * 6))
    assert len(r.extra["selected"]) == generations  # None where no positive policy existed yet
