"""The Go2 learning-curve check (reproduce.go2.go2_walk): its curve table and its walking test on
hand-made records, and the go2-walk budget's definition."""

from __future__ import annotations

import numpy as np
import pytest

from pbmorl.core.interface import Budget, EvaluatedPoint, RunResult
from reproduce.go2 import go2_walk
from reproduce.go2.go2_experiments import get_go2_experiment
from reproduce.grid.budgets import get_budget

FAST, SLOW = go2_walk.ROWS


def _run(weight: tuple[float, float], evals: list[tuple[int, float, float]]) -> RunResult:
    """A record whose evaluations are (env steps, speed m/s, survived) triples."""
    points = [EvaluatedPoint((20 + 20 * v, 90.0), weight, steps, i, 0,
                             {"speed": v, "torque": 12.0 + v, "survived": alive})
              for i, (steps, v, alive) in enumerate(evals)]
    return RunResult("Scalarized-PPO", "Go2-v0", 0, Budget(1000), {"moppo": MOPPO},
                     np.zeros((1, 2)), np.zeros((1, 2)), points,
                     train_env_steps=max((e[0] for e in evals), default=0))


MOPPO = {"num_envs": 256, "num_steps": 24}  # 6,144 env steps an iteration


def _reached(runs: dict[str, RunResult]) -> dict[str, bool]:
    return {label: go2_walk.trained_to_limit(r) for label, r in runs.items()}


def test_curve_has_one_row_per_evaluation_in_order():
    results = {FAST: _run((0.9, 0.1), [(100, 0.1, 1.0), (200, 0.5, 1.0)]),
               SLOW: _run((0.1, 0.9), [(100, 0.0, 1.0)])}
    curve = go2_walk.curve_frame(results)
    assert list(curve.row) == [FAST, FAST, SLOW]
    assert list(curve.env_steps) == [100, 200, 100]
    assert list(curve.speed) == [0.1, 0.5, 0.0]
    assert list(curve.torque) == [12.1, 12.5, 12.0]
    assert curve.f_speed.iloc[1] == pytest.approx(30.0)


def test_walking_needs_the_speed_and_every_episode_surviving():
    # 1.2 m/s but a fall (survived < 1) does not count; the first clean ≥ 1.0 m/s does
    run = _run((0.9, 0.1), [(100, 0.4, 1.0), (200, 1.2, 0.95), (300, 0.99, 1.0),
                            (400, 1.0, 1.0), (500, 1.5, 1.0)])
    curve = go2_walk.curve_frame({FAST: run})
    assert go2_walk.first_walking(curve) == 400


def test_no_walking_and_only_the_speed_leaning_row_counts():
    curve = go2_walk.curve_frame({FAST: _run((0.9, 0.1), [(100, 0.3, 1.0)]),
                                  SLOW: _run((0.1, 0.9), [(100, 2.0, 1.0)])})
    assert go2_walk.first_walking(curve) is None
    assert go2_walk.first_walking(curve, SLOW) == 100


def test_the_checks_runs_are_table_1s_runs_at_the_walk_budget():
    budget = get_budget("go2-walk")
    table1 = get_go2_experiment("table1")
    labels = {row.label for row in table1.rows}
    assert set(go2_walk.ROWS) <= labels
    assert budget.steps("Go2-v0") == go2_walk.STEP_LIMIT  # the check's budget is B
    spec = table1.spec(next(r for r in table1.rows if r.label == FAST), 0, budget)
    moppo = spec.config["moppo"]
    assert (moppo["num_envs"], moppo["num_steps"], moppo["desired_kl"]) == (256, 24, 0.01)
    assert spec.config["eval_every"] == 40 and spec.env_steps == 20_000_000


def test_the_walk_budget_refuses_tasks_it_has_no_steps_for():
    with pytest.raises(ValueError, match="no env steps for MO-Hopper-v2"):
        get_budget("go2-walk").steps("MO-Hopper-v2")


def test_summary_says_holds_not_tested_or_does_not_hold():
    def verdict(evals):
        runs = {FAST: _run((0.9, 0.1), evals)}
        return go2_walk._summary(go2_walk.curve_frame(runs), "cmd", "budget line",
                                 _reached(runs))

    assert "**holds**" in verdict([(100, 1.1, 1.0)])
    assert "**not tested**" in verdict([(100, 0.1, 1.0)])
    assert "**does not hold**" in verdict([(go2_walk.STEP_LIMIT, 0.1, 1.0)])
    assert "**does not hold**" in verdict([(go2_walk.STEP_LIMIT + 10, 1.5, 1.0)])
    # the last whole iteration under the limit (3,255 × 6,144 = 19,998,720) reaches it; one
    # iteration fewer does not
    assert "**does not hold**" in verdict([(3255 * 6144, 0.1, 1.0)])
    assert "**not tested**" in verdict([(3254 * 6144, 0.1, 1.0)])


def test_trained_to_limit_counts_whole_iterations():
    assert go2_walk.trained_to_limit(_run((0.9, 0.1), [(19_998_720, 0.0, 1.0)]))
    assert not go2_walk.trained_to_limit(_run((0.9, 0.1), [(19_998_720 - 6144, 0.0, 1.0)]))
    assert not go2_walk.trained_to_limit(_run((0.9, 0.1), [(7_999_488, 0.0, 1.0)]))


def test_the_table_budget_is_the_walk_setup_past_the_committed_curves_first_walk():
    # go2-4m (Table 1, Figs. 2 and 9) trains as go2-walk does, for fewer steps: at least as many
    # as the committed learning curve needed to walk (read from its CSV, not from the code)
    import pandas as pd

    walk, table = get_budget("go2-walk"), get_budget("go2-4m")
    assert table.moppo == walk.moppo and table.overrides == walk.overrides
    assert (table.n_queries, table.seeds, table.protocol) == (40, 1, "paper")
    from pathlib import Path

    curve = pd.read_csv(Path(__file__).parents[1] / "results" / "go2-walk" / "go2_walk.csv")
    fast = curve[(curve.row == FAST) & (curve.speed >= go2_walk.SPEED_TARGET)
                 & (curve.survived >= 1.0)]
    assert int(fast.env_steps.min()) <= table.steps("Go2-v0") < walk.steps("Go2-v0")


def test_several_seeds_hold_only_when_every_seed_walks_and_name_the_latest_onset():
    def summary(*seeds):
        runs = {f"{FAST} seed {s}": _run((0.9, 0.1), evals) for s, evals in enumerate(seeds)}
        curve = go2_walk.curve_frame(runs)
        assert go2_walk.speed_leaning_runs(curve) == list(runs)
        return go2_walk._summary(curve, "cmd", "budget line", _reached(runs))

    late = go2_walk.STEP_LIMIT // 2
    text = summary([(100, 1.1, 1.0)], [(100, 0.2, 1.0), (late, 1.3, 1.0)])
    assert "**holds** for every seed" in text
    assert f"seed 0: first at 100; seed 1: first at {late:,}" in text
    assert f"The latest first walk is at {late:,} env steps." in text
    # one seed that never walks within the runs' steps: not tested below the limit, else not held
    assert "**not tested** for every seed" in summary([(100, 1.1, 1.0)], [(100, 0.2, 1.0)])
    assert "1 of 2 seeds walked" in summary([(100, 1.1, 1.0)],
                                            [(go2_walk.STEP_LIMIT, 0.2, 1.0)])
    assert "**does not hold**" in summary([(100, 1.1, 1.0)], [(go2_walk.STEP_LIMIT, 0.2, 1.0)])
