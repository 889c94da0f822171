"""Consultation, translation and the decision makers on hand-built cases."""

from __future__ import annotations

import io

import numpy as np
import pytest

from pbmorl.consult import acquisition, random_pair, select_pair
from pbmorl.core.decision import (
    Answer,
    ConsoleDM,
    DecisionMakerStopped,
    SimulatedDM,
    ask,
    fuzzy_preference,
    prefers_objective,
)
from pbmorl.core.weights import das_dennis
from pbmorl.translate import biased_weights, promising_count, translate


def test_acquisition_formula_and_ucb_ordering():
    mean = np.array([1.0, 0.0, 0.5])
    var = np.array([0.0, 4.0, 1.0])
    counts = np.array([3, 0, 1])
    # I = μ + α sqrt(σ² (ñ+1)/(ñ_π+1)), ñ = 4, α = 0.5
    expect = mean + 0.5 * np.sqrt(var * 5 / (counts + 1))
    np.testing.assert_allclose(acquisition(mean, var, counts, 4, 0.5), expect)
    assert select_pair(mean, var, counts, 4, 0.5) == (1, 2)  # 2.236, 1.290, 1.0
    assert select_pair(mean, var, counts, 4, 0.0) == (0, 2)  # exploitation only: by μ


def test_pair_is_always_distinct():
    same = np.ones(4)
    i, j = select_pair(same, same, np.zeros(4), 0, 1.0)
    assert i != j and (i, j) == (0, 1)
    rng = np.random.default_rng(0)
    for _ in range(50):
        a, b = random_pair(3, rng)
        assert a != b
    with pytest.raises(ValueError, match="two candidate"):
        select_pair(np.ones(1), np.ones(1), np.zeros(1), 0, 1.0)


def test_kappa_counts():
    # κ1 = floor(0.8·K) (method.md "Preference translation"): 4 of 6, 16 of 21
    assert [promising_count(n, 0.8) for n in (6, 21, 2, 1)] == [4, 16, 1, 1]
    assert promising_count(10, 0.5) == 5 and promising_count(6, 1.0) == 6
    assert promising_count(6, 0.2) == 1 and promising_count(21, 0.2) == 4


def test_biased_weights_move_toward_nearest_and_stay_on_simplex():
    dense = das_dennis(2, 20)
    promising = np.array([[0.9, 0.1], [0.1, 0.9]])
    w = biased_weights(dense, promising, eta=0.2)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    assert (w >= 0).all()
    # w̃ = (1, 0): nearest is (0.9, 0.1) → (1, 0) + 0.2·((0.9, 0.1) − (1, 0)) = (0.98, 0.02)
    np.testing.assert_allclose(w[0], [0.98, 0.02])
    np.testing.assert_allclose(w[-1], [0.02, 0.98])
    three = biased_weights(das_dennis(3, 20), np.array([[1 / 3] * 3]), eta=1.0)
    np.testing.assert_allclose(three, 1 / 3)


def test_translate_exploit_top_and_explore_from_nearest():
    weights = das_dennis(2, 5)  # (1,0), (.8,.2), ..., (0,1)
    mean = np.array([5.0, 4.0, 3.0, 2.0, 1.0, 0.0])  # prefers the first objective
    var = np.zeros(6)
    tasks = translate(mean, var, weights, beta=0.1, kappa1_share=0.8, eta=0.2,
                      dense_divisions=20, rng=np.random.default_rng(0))
    assert [t.kind for t in tasks] == ["exploit"] * 4 + ["explore"] * 2
    assert [t.source for t in tasks[:4]] == [0, 1, 2, 3]
    for t in tasks[:4]:
        np.testing.assert_array_equal(t.weight, weights[t.source])
    promising = weights[:4]
    for explore in tasks[4:]:
        nearest = int(np.argmin(np.linalg.norm(promising - explore.weight, axis=1)))
        assert explore.source == nearest
        np.testing.assert_allclose(explore.weight.sum(), 1.0)
        # a biased weight: a dense weight moved 20% toward its nearest promising weight, so
        # within 0.8 of a grid step (1/20) of the dense grid's moved copy
        dense = das_dennis(2, 20)
        moved = dense + 0.2 * (promising[np.argmin(np.linalg.norm(
            dense[:, None] - promising[None], axis=2), axis=1)] - dense)
        assert np.min(np.abs(moved - explore.weight).sum(axis=1)) < 1e-12
    # β·σ can reorder: a large variance lifts the last candidate into the promising set
    tasks = translate(mean, np.array([0, 0, 0, 0, 0, 1e4]), weights, 0.1, 0.8, 0.2, 20,
                      np.random.default_rng(0))
    assert tasks[0].source == 5


def test_translate_over_a_population_larger_than_the_slots():
    # 30 stored candidates, 6 slots: the top floor(0.8·6) = 4 by ψ exploit, 2 explore
    rng = np.random.default_rng(3)
    w = rng.dirichlet(np.ones(2), size=30)
    mean = w[:, 0] * 10  # the DM likes objective 1: ψ ranks by the first weight here
    tasks = translate(mean, np.zeros(30), w, 0.1, 0.8, 0.2, 20, np.random.default_rng(0),
                      n_tasks=6)
    assert len(tasks) == 6 and [t.kind for t in tasks].count("exploit") == 4
    assert {t.source for t in tasks[:4]} == set(np.argsort(-w[:, 0])[:4].tolist())
    # the exploration weights lean toward the promising (first-objective) weights
    assert all(t.source in {x.source for x in tasks[:4]} for t in tasks[4:])
    # fewer candidates than κ1: all are promising, exploration fills the slots
    few = translate(mean[:2], np.zeros(2), w[:2], 0.1, 0.8, 0.2, 20, np.random.default_rng(0),
                    n_tasks=6)
    assert [t.kind for t in few] == ["exploit"] * 2 + ["explore"] * 4


def test_simulated_dm_prefers_objective_ties_and_noise():
    dm = SimulatedDM(prefers_objective(1), tie_margin=0.1)
    assert dm.compare(np.array([0.0, 5.0]), np.array([9.0, 1.0])) == Answer.BETTER
    assert dm.compare(np.array([0.0, 1.0]), np.array([9.0, 5.0])) == Answer.WORSE
    # spread of utilities seen: 1..5 = 4; |Δu| = 0.3 ≤ 0.1·4 → indifferent
    assert dm.compare(np.array([0.0, 3.0]), np.array([0.0, 3.3])) == Answer.INDIFFERENT
    fuzzy = SimulatedDM(fuzzy_preference(np.array([0.7, 0.3])), tie_margin=0.0)
    assert fuzzy.compare(np.array([10.0, 0.0]), np.array([0.0, 20.0])) == Answer.BETTER
    noisy = SimulatedDM(prefers_objective(0), tie_margin=0.0, noise=5.0, seed=1)
    answers = {noisy.compare(np.array([1.0, 0]), np.array([0.0, 0])) for _ in range(40)}
    assert answers == {Answer.BETTER, Answer.WORSE}
    with pytest.raises(ValueError):
        fuzzy_preference(np.array([0.7, 0.7]))


def test_ask_refuses_anything_but_the_three_answers():
    class Bad:
        def compare(self, F1, F2):
            return "left"

    class Int:
        def compare(self, F1, F2):
            return -1

    with pytest.raises(TypeError, match="returned 'left'"):
        ask(Bad(), np.zeros(2), np.ones(2))
    assert ask(Int(), np.zeros(2), np.ones(2)) == Answer.WORSE
    with pytest.raises(ValueError, match="finite"):
        ask(Int(), np.array([np.nan, 0.0]), np.ones(2))


def test_console_dm_reasks_on_malformed_input_and_stops_at_eof():
    out = io.StringIO()
    dm = ConsoleDM(names=("speed", "energy"), stdin=io.StringIO("x\n3\n 2 \n=\n"), stdout=out)
    assert dm.compare(np.array([1.0, 2.0]), np.array([3.0, 4.0])) == Answer.WORSE
    assert dm.compare(np.array([1.0, 2.0]), np.array([3.0, 4.0])) == Answer.INDIFFERENT
    text = out.getvalue()
    assert "speed = 1" in text and text.count("please type 1, 2 or =") == 2
    with pytest.raises(DecisionMakerStopped):
        dm.compare(np.zeros(2), np.ones(2))
