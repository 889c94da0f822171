"""PBMORL end to end: every task and variant at a smoke budget, the loop's bookkeeping, errors."""

from __future__ import annotations

import io

import numpy as np
import pytest

import envs
from pbmorl.algorithm import PBMORL, query_schedule
from pbmorl.core.archive import nondominated_mask
from pbmorl.core.decision import ConsoleDM, SimulatedDM, prefers_objective
from pbmorl.core.interface import Budget, RunResult, RunStoppedError

TINY_MOPPO = {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 2,
              "torch_threads": 1}
VARIANTS = {
    "PBMORL": {},
    "PBMORL-TCH": {"seeding_scalarization": "tch"},
    "RSMORL": {"preference_model": "ranksvm"},
    "WLMORL": {"preference_model": "linear"},
    "random-consultation": {"consultation": "random"},
    "GP-by-evidence": {"gp_hyperparameters": "evidence"},
}


def tiny(task, iterations=5, **cfg):
    """A total budget of ``iterations`` per slot, rounds of one iteration (the loop's
    bookkeeping; the default 10-iteration rounds are tested in test_pbmorl_population.py)."""
    K = 6 if envs.task_spec(task).n_obj == 2 else 21
    return Budget(K * 64 * iterations), {"moppo": TINY_MOPPO, "n_queries": 4,
                                         "iterations_per_round": 1, **cfg}


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("task", list(envs.MUJOCO_TASK_IDS) + ["MMSD-v1"])
def test_every_variant_runs_on_every_task(task, variant):
    budget, cfg = tiny(task, **VARIANTS[variant])
    dm = SimulatedDM(prefers_objective(0))
    result = PBMORL().run(task, budget, seed=0, decision_maker=dm, config=cfg, progress=False)
    assert result.status == "ok" and len(result.queries) == 4 and dm.n_queries == 4
    assert result.extra["seeding_iterations"] == 1 and result.extra["rounds"] == 4
    assert len(result.extra["predictions"]) == 4
    assert result.train_env_steps == budget.env_steps
    assert nondominated_mask(result.ep_objectives).all()
    for q in result.queries:
        assert q["answer"] in (-1, 0, 1) and q["pair"][0] != q["pair"][1]


def test_loop_is_deterministic_and_round_trips():
    budget, cfg = tiny("MO-Swimmer-v2", iterations=6)
    runs = [PBMORL().run("MO-Swimmer-v2", budget, seed=4,
                         decision_maker=SimulatedDM(prefers_objective(1)), config=cfg,
                         progress=False) for _ in range(2)]
    assert runs[0].queries == runs[1].queries
    np.testing.assert_array_equal(runs[0].ep_objectives, runs[1].ep_objectives)
    back = RunResult.from_json(runs[0].to_json())
    assert back.to_json() == runs[0].to_json()


def test_simulated_answers_follow_the_hidden_utility():
    budget, cfg = tiny("MO-Swimmer-v2", iterations=6)
    r = PBMORL().run("MO-Swimmer-v2", budget, seed=1,
                     decision_maker=SimulatedDM(prefers_objective(0), tie_margin=0.0),
                     config=cfg, progress=False)
    for q in r.queries:
        a, b = np.array(q["pair"])
        assert q["answer"] == (1 if a[0] > b[0] else -1)


def test_query_schedule_spreads_evenly():
    np.testing.assert_array_equal(query_schedule(4, 8), [0, 1, 0, 1, 0, 1, 0, 1])
    np.testing.assert_array_equal(query_schedule(6, 3), [2, 2, 2])
    assert query_schedule(40, 154).sum() == 40 and query_schedule(40, 154).max() == 1
    with pytest.raises(ValueError, match="no rounds"):
        query_schedule(4, 0)


def test_bad_budgets_and_dm():
    budget, cfg = tiny("MO-Swimmer-v2", iterations=3)
    with pytest.raises(ValueError, match="more than the 6 policies"):
        PBMORL().run("MO-Swimmer-v2", budget, 0, SimulatedDM(prefers_objective(0)),
                     {**cfg, "n_queries": 40}, progress=False)
    with pytest.raises(ValueError, match="leaves no round"):
        PBMORL().run("MO-Swimmer-v2", Budget(6 * 64), 0, SimulatedDM(prefers_objective(0)), cfg,
                     progress=False)
    with pytest.raises(ValueError, match="needs a decision maker"):
        PBMORL().run("MO-Swimmer-v2", budget, 0, None, cfg, progress=False)
    with pytest.raises(TypeError, match="unknown PBMORLConfig field"):
        PBMORL().run("MO-Swimmer-v2", budget, 0, SimulatedDM(prefers_objective(0)),
                     {"n_query": 3}, progress=False)

    class Garbage:
        def compare(self, F1, F2):
            return 0.5

    with pytest.raises(TypeError, match="expected an Answer"):
        PBMORL().run("MO-Swimmer-v2", budget, 0, Garbage(), cfg, progress=False)


def test_console_end_of_input_stops_cleanly_with_everything_kept():
    budget, cfg = tiny("MO-Swimmer-v2", iterations=5)
    dm = ConsoleDM(stdin=io.StringIO("1\n2\n"), stdout=io.StringIO())
    with pytest.raises(RunStoppedError, match="end of input") as err:
        PBMORL().run("MO-Swimmer-v2", budget, 0, dm, cfg, progress=False)
    partial = err.value.result
    assert partial.status == "interrupted" and len(partial.queries) == 2
    assert [q["answer"] for q in partial.queries] == [1, -1]
    assert len(partial.points) >= 6 * 3  # seeding and the rounds before the third query


def test_translation_only_in_query_rounds_and_counts_per_policy():
    budget, cfg = tiny("MO-Swimmer-v2", iterations=9, n_queries=4)  # 8 rounds, 4 queries
    r = PBMORL().run("MO-Swimmer-v2", budget, seed=2,
                     decision_maker=SimulatedDM(prefers_objective(0)), config=cfg,
                     progress=False)
    assert r.extra["query_schedule"] == [0, 1, 0, 1, 0, 1, 0, 1]
    assert [p["round"] for p in r.extra["predictions"]] == [1, 3, 5, 7]
    for q in r.queries:
        assert len(q["policies"]) == 2 and q["policies"][0] != q["policies"][1]
    # the EP starts with the policies seeding ends with
    first_round = [p for p in r.points if p.iteration == 0]
    assert len(first_round) == 6


def test_pbmorl_on_mmsd_ref():
    budget, cfg = tiny("MMSD-ref-v1")
    cfg["moppo"] = {"num_minibatches": 4, "update_epochs": 1, "torch_threads": 1}
    r = PBMORL().run("MMSD-ref-v1", Budget(21 * 512 * 5), seed=0,
                     decision_maker=SimulatedDM(prefers_objective(2)), config=cfg,
                     progress=False)
    assert r.status == "ok" and len(r.queries) == 4 and len(r.ep_objectives) > 0
