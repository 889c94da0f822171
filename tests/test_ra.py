"""RA end to end through the algorithm interface, on every MuJoCo task and MMSD."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import envs
from baselines.ra import RA, RAConfig
from pbmorl.core.archive import nondominated_mask
from pbmorl.core.interface import Algorithm, Budget, RunResult, RunStoppedError
from pbmorl.core.moppo import MOPPO

TINY = {"moppo": {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 2,
                  "torch_threads": 1}}


@pytest.mark.parametrize("task", list(envs.MUJOCO_TASK_IDS) + ["MMSD-v1", "MMSD-ref-v1"])
def test_ra_smoke_every_task(task):
    m = envs.task_spec(task).n_obj
    K = 6 if m == 2 else 21
    budget = Budget(2 * K * 64)
    result = RA().run(task, budget, seed=0, config=TINY, progress=False)
    assert result.train_env_steps == 2 * K * 64 and result.eval_env_steps > 0
    assert len(result.points) == 2 * K
    F = np.array([p.objectives for p in result.points])
    ep = result.ep_objectives
    # the EP is the non-dominated subset of every evaluated point (negative ones included)
    expect = np.unique(F[nondominated_mask(F)], axis=0)
    np.testing.assert_allclose(np.unique(ep, axis=0), expect)
    assert RunResult.from_json(result.to_json()).to_json() == result.to_json()


def test_ra_follows_the_interface_and_is_deterministic():
    assert isinstance(RA(), Algorithm)
    a = RA().run("MO-Swimmer-v2", Budget(6 * 64 * 2), seed=3, config=TINY, progress=False)
    b = RA().run("MO-Swimmer-v2", Budget(6 * 64 * 2), seed=3, config=TINY, progress=False)
    assert [p.objectives for p in a.points] == [p.objectives for p in b.points]
    np.testing.assert_allclose(a.ep_weights.sum(axis=1), 1.0)


def test_ra_budget_and_config_errors():
    with pytest.raises(ValueError, match="smaller than one rollout"):
        RA().run("MO-Swimmer-v2", Budget(100), seed=0, config=TINY, progress=False)
    with pytest.raises(TypeError, match="unknown RAConfig field"):
        RA().run("MO-Swimmer-v2", Budget(10_000), seed=0, config={"weights": 3})
    with pytest.raises(TypeError, match="unknown MOPPOConfig field"):
        RAConfig.from_dict({"moppo": {"lr": 1e-3}})
    with pytest.raises(ValueError, match="Budget.env_steps"):
        Budget(0)


def test_divergence_stops_the_run_and_keeps_what_was_evaluated(monkeypatch):
    real_step = MOPPO.step
    calls = {"n": 0}

    def poisoned(self):
        calls["n"] += 1
        if calls["n"] == 2:  # poison the critic before the second iteration
            lo, hi = self.policy.offsets["c_w3"]
            with torch.no_grad():
                self.policy.flat[4, lo:hi] = float("nan")
        return real_step(self)

    monkeypatch.setattr(MOPPO, "step", poisoned)
    with pytest.raises(RunStoppedError,
                       match="MO-Swimmer-v2.*slot\\(s\\) \\[4\\] at iteration 1") as err:
        RA().run("MO-Swimmer-v2", Budget(6 * 64 * 3), seed=0, config=TINY, progress=False)
    partial = err.value.result
    assert partial.status == "diverged" and len(partial.points) == 6
    assert partial.train_env_steps == 6 * 64
