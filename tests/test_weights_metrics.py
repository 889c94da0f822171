"""Weights, archive and metrics against hand-built cases."""

from __future__ import annotations

from math import comb

import numpy as np
import pytest

from pbmorl.core.archive import ParetoArchive, nondominated_mask
from pbmorl.core.metrics import best_utility, eps_bar, eps_star, hypervolume, sparsity
from pbmorl.core.weights import check_weights, das_dennis


@pytest.mark.parametrize(("m", "H", "n"), [(2, 5, 6), (3, 5, 21), (2, 20, 21), (3, 20, 231)])
def test_das_dennis_counts_and_lattice(m, H, n):
    w = das_dennis(m, H)
    assert w.shape == (n, m) and n == comb(H + m - 1, m - 1)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    np.testing.assert_allclose(w * H, np.round(w * H), atol=1e-12)
    assert len(np.unique(np.round(w * H).astype(int), axis=0)) == n
    assert (w >= 0).all()


def test_das_dennis_two_objectives_exact():
    np.testing.assert_allclose(das_dennis(2, 5), [[1, 0], [.8, .2], [.6, .4], [.4, .6], [.2, .8],
                                                   [0, 1]])


@pytest.mark.parametrize("bad", [[0.5, 0.6], [-0.1, 1.1], [1.0], [np.nan, 1.0], [0.3, 0.3, 0.4]])
def test_check_weights_rejects(bad):
    with pytest.raises(ValueError):
        check_weights(bad, 2)


def test_nondominated_and_archive():
    F = np.array([[1, 5], [2, 4], [1.5, 3], [3, 1], [2, 4], [0.5, 0.5]])
    np.testing.assert_array_equal(nondominated_mask(F), [1, 1, 0, 1, 1, 0])
    ep = ParetoArchive(2)
    admitted = ep.offer(F[:4], np.tile([0.5, 0.5], (4, 1)))
    np.testing.assert_array_equal(admitted, [1, 1, 0, 1])
    ep.offer(np.array([[2.5, 4.5], [-1.0, 9.0]]), np.array([[1, 0], [0, 1.0]]))
    np.testing.assert_array_equal(ep.objectives, [[1, 5], [3, 1], [2.5, 4.5]])  # negative dropped
    np.testing.assert_array_equal(ep.weights[-1], [1, 0])


def test_hypervolume_hand_built():
    # staircase (1,3), (2,2), (3,1): area 3 + 2·... = 1·3 + 1·2 + 1·1 = 6
    assert hypervolume(np.array([[1, 3], [2, 2], [3, 1.0]])) == pytest.approx(6.0)
    # dominated and below-reference points add nothing
    assert hypervolume(np.array([[1, 3], [2, 2], [3, 1], [1, 1], [-1, 5.0]])) == pytest.approx(6.0)
    # two unit-overlapping boxes in 3-D: 2·2·2 + 1·1·3 − 1·1·2 = 9
    assert hypervolume(np.array([[2, 2, 2], [1, 1, 3.0]])) == pytest.approx(9.0)
    assert hypervolume(np.zeros((0, 2))) == 0.0


def test_sparsity_pgmorl_definition():
    P = np.array([[0, 4], [1, 2], [3, 0.0]])
    # sorted f1: 0,1,3 → gaps 1,2; sorted f2: 0,2,4 → gaps 2,2; (1+4+4+4)/(3−1) = 6.5
    assert sparsity(P) == pytest.approx(6.5)
    assert sparsity(P[:1]) == 0.0


def test_epsilon_in_thousands():
    F = np.array([[2500.0, 100.0], [1000.0, 2400.0]])
    assert eps_star(F, 0, 10000.0, 1000.0) == pytest.approx(7.5)
    assert eps_bar(F, 0, 10000.0, 1000.0) == pytest.approx((7.5 + 9.0) / 2)
    assert eps_star(F, 1, 10000.0, 1000.0) == pytest.approx(7.6)
    assert best_utility(F, lambda X: X @ np.array([0.7, 0.3])) == pytest.approx(1780.0)
    with pytest.raises(ValueError):
        eps_star(np.zeros((0, 2)), 0, 1.0)
    with pytest.raises(ValueError):
        eps_star(F, 2, 1.0)
