"""Evaluating only where the method reads the policies (issue 33, the ``go2-8m`` level):
PBMORL's ``evaluation="round"`` and PGMORL's ``evaluation="generation"``.

The iterations that are evaluated follow from the run's plan (seeding and rounds, warm-up and
generations), worked out here from the budget; and since evaluation draws from no training
stream, skipping it leaves training alone: the first evaluation both settings make (the end of
seeding, of the warm-up) is the same to the bit.
"""

from __future__ import annotations

import pytest

from baselines.pgmorl import PGMORL, PGMORLConfig
from pbmorl.algorithm import PBMORL, PBMORLConfig
from pbmorl.core.decision import SimulatedDM, prefers_objective
from pbmorl.core.interface import Budget
from reproduce.grid.budgets import get_budget

TASK = "MO-Swimmer-v2"  # m = 2: K = 6
MOPPO = {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 1,
         "torch_threads": 1}
BATCH = 2 * 32  # env steps of one slot's iteration


def _points_by_iteration(result) -> dict[int, list[tuple[float, ...]]]:
    out: dict[int, list[tuple[float, ...]]] = {}
    for p in result.points:
        out.setdefault(p.iteration, []).append(p.objectives)
    return out


def _pbmorl(evaluation: str):
    # 9 iterations: 3 of seeding (share 0.3 of 9 iterations → ceil(2.7)), then rounds of 2:
    # (9 − 3) // 2 = 3 rounds, ending at iterations 4, 6 and 8 (0-based)
    cfg = {"moppo": MOPPO, "n_queries": 3, "iterations_per_round": 2, "seeding_share": 0.3,
           "evaluation": evaluation}
    return PBMORL().run(TASK, Budget(6 * BATCH * 9), seed=3,
                        decision_maker=SimulatedDM(prefers_objective(0)), config=cfg,
                        progress=False)


def test_pbmorl_round_evaluates_the_ends_of_seeding_and_rounds_only():
    every, ends = _pbmorl("iteration"), _pbmorl("round")
    assert ends.extra["seeding_iterations"] == 3 and ends.extra["rounds"] == 3
    assert sorted(_points_by_iteration(every)) == list(range(9))
    by_it = _points_by_iteration(ends)
    assert sorted(by_it) == [2, 4, 6, 8]
    assert all(len(v) == 6 for v in by_it.values())
    # the same training: both spend the budget, and the end of seeding evaluates the same
    assert ends.train_env_steps == every.train_env_steps == 6 * BATCH * 9
    assert by_it[2] == _points_by_iteration(every)[2]
    assert 0 < ends.eval_env_steps < every.eval_env_steps
    assert len(ends.queries) == 3
    # a record names the setting only where it is set (records made before it stay as they were)
    assert "evaluation" not in every.config and ends.config["evaluation"] == "round"
    # what --plan charges for evaluation: 4 of the 9 iterations
    cfg = {"moppo": MOPPO, "n_queries": 3, "iterations_per_round": 2, "seeding_share": 0.3}
    budget = Budget(6 * BATCH * 9)
    assert PBMORL.evaluated_share(TASK, budget, {**cfg, "evaluation": "round"}) == 4 / 9
    assert PBMORL.evaluated_share(TASK, budget, cfg) == 1.0
    # every EP member is a round-end (or seeding-end) point
    ends_F = {f for it in (2, 4, 6, 8) for f in by_it[it]}
    assert {tuple(map(float, f)) for f in ends.ep_objectives} <= ends_F


def test_pgmorl_generation_evaluates_the_ends_of_warmup_and_generations_only():
    budget = Budget(6 * BATCH * 12)
    cfg = {"moppo": MOPPO, "warmup_share": 0.25, "generation_share": 0.25}
    warm, gen, generations = PGMORL()._schedule(
        TASK, budget, 6, BATCH, PGMORLConfig.from_dict(cfg))
    assert (warm, gen, generations) == (3, 3, 3)  # 12 iterations: 3 + 3 × 3
    every = PGMORL().run(TASK, budget, seed=1, config=cfg, progress=False)
    ends = PGMORL().run(TASK, budget, seed=1, config={**cfg, "evaluation": "generation"},
                        progress=False)
    assert sorted(_points_by_iteration(every)) == list(range(12))
    by_it = _points_by_iteration(ends)
    assert sorted(by_it) == [2, 5, 8, 11]
    assert ends.train_env_steps == every.train_env_steps == budget.env_steps
    assert by_it[2] == _points_by_iteration(every)[2]
    assert 0 < ends.eval_env_steps < every.eval_env_steps
    # --plan's share: the start (before the warm-up) and 4 ends, of 12 iterations
    assert PGMORL.evaluated_share(TASK, budget, {**cfg, "evaluation": "generation"}) == 5 / 12
    # the prediction model learns from the same generations: one selection per generation
    assert len(ends.extra["selected"]) == len(every.extra["selected"]) == generations


def test_the_settings_are_checked_and_go2_8m_uses_them():
    with pytest.raises(ValueError, match="evaluation must be 'iteration' or 'round'"):
        PBMORLConfig(evaluation="generation").validate()
    with pytest.raises(ValueError, match="evaluation must be 'iteration' or 'generation'"):
        PGMORLConfig(evaluation="round")
    level = get_budget("go2-8m")
    assert level.steps("Go2-v0") == 8_000_000
    assert level.overrides["PBMORL"] == {"evaluation": "round"}
    assert level.overrides["PGMORL"] == {"evaluation": "generation"}
    # the MuJoCo and MMSD tables keep the authors' every-iteration evaluation
    for name in ("smoke", "small", "paper"):
        for algorithm in ("PBMORL", "PGMORL"):
            assert "evaluation" not in get_budget(name).overrides.get(algorithm, {})
