"""MOMPO-lite: the per-objective KL bounds, the a-priori weights, and end-to-end runs."""

from __future__ import annotations

import numpy as np
import pytest

import envs
from baselines.mompo import MOMPO, improved_weights, temperature
from pbmorl.core.decision import SimulatedDM, a_priori_weights, fuzzy_preference, prefers_objective
from pbmorl.core.interface import Budget

TINY = {"moppo": {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 2,
                  "torch_threads": 1}}


@pytest.mark.parametrize("eps", [0.01, 0.1, 0.5])
def test_improved_distribution_meets_its_kl_bound(eps):
    """The dual's optimum makes KL(q_k ‖ π_old) equal ε_k (π_old uniform over the top half)."""
    a = np.random.default_rng(0).normal(size=400) * 30.0
    top, q, eta = improved_weights(a, eps)
    assert len(top) == 200 and abs(q.sum() - 1) < 1e-12 and (q > 0).all()
    kl = float(np.sum(q * np.log(q * len(q))))
    assert kl == pytest.approx(eps, rel=1e-4)
    assert (np.diff(q[np.argsort(a[top])]) >= -1e-15).all()  # higher advantage, more weight


def test_temperature_is_scale_invariant_and_tighter_bounds_mean_hotter():
    a = np.random.default_rng(1).normal(size=300)
    assert temperature(10 * a, 0.1) == pytest.approx(10 * temperature(a, 0.1), rel=1e-5)
    assert temperature(a, 0.01) > temperature(a, 0.1) > temperature(a, 1.0)


def test_a_priori_weights_floor_and_renormalise():
    w = a_priori_weights(SimulatedDM(prefers_objective(0)), 2)
    np.testing.assert_allclose(w, np.array([1.0, 0.05]) / 1.05)
    w3 = a_priori_weights(SimulatedDM(fuzzy_preference(np.array([0.7, 0.3, 0.0]))), 3)
    np.testing.assert_allclose(w3, np.array([0.7, 0.3, 0.05]) / 1.05)

    class Person:
        pass

    with pytest.raises(ValueError, match="linear utility"):
        a_priori_weights(Person(), 2)


@pytest.mark.parametrize("task", ["MO-Swimmer-v2", "MO-Hopper-v3", "MO-Humanoid-v2"])
def test_mompo_runs_and_uses_the_preference_as_bounds(task):
    m = envs.task_spec(task).n_obj
    dm = SimulatedDM(prefers_objective(m - 1))
    r = MOMPO().run(task, Budget(128 * 3), seed=0, decision_maker=dm, config=TINY,
                    progress=False)
    w = a_priori_weights(dm, m)
    np.testing.assert_allclose(r.extra["epsilon"], 0.1 * m * w)
    assert len(r.points) == 3 and len(r.extra["updates"]) == 3
    etas = np.array(r.extra["updates"][-1]["eta"])
    assert etas.shape == (1, m) and (etas > 0).all()
