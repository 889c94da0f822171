"""The tables' statistics (reproduce/report/tables.py): win / loss / level outcomes, their agreement
with the paper's, the rank-sum p and the MMSD golden-point scoring, against hand-built per-seed
frames and counts worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from envs.mmsd_golden import golden_point
from pbmorl.core.interface import Budget, RunResult
from reproduce.grid.budgets import get_budget
from reproduce.grid.experiments import EXPERIMENTS
from reproduce.report.tables import (
    min_rank_sum_p,
    outcome,
    score,
    sign_checks,
    summarise,
    to_latex,
    to_markdown,
)

EXP = EXPERIMENTS["table6"]  # reference PBMORL; peers include MOMPO and MORAL

# (task, preference) -> per-algorithm ε* seeds; see the expected counts below
SEEDS = {
    ("MO-Ant-v2", "f1"): {"PBMORL": [1, 2, 3], "MOMPO": [4, 5, 6], "MORAL": [2, 2, 2]},
    ("MO-Ant-v2", "f2"): {"PBMORL": [1.0001, 1.0002, 1.0003], "MOMPO": [1.0004] * 3,
                          "MORAL": [0.5, 0.6, 0.7]},
    ("MMSD-v1", "f1"): {"PBMORL": [0, 0, 0], "MOMPO": [0.0002, 0, 0.0004], "MORAL": [0, 0, 0]},
    ("MO-Hopper-v2", "f1"): {"PBMORL": [1, 2, 3, 4, 5], "MOMPO": [6, 7, 8, 9, 10],
                             "MORAL": [0.1, 0.2, 0.3, 0.4, 0.5]},
    ("MO-Hopper-v2", "f2"): {"PBMORL": [3, 3, 3], "MOMPO": [3.0004, 3, 3],
                             "MORAL": [2.9994, 3, 3]},
}
# the paper's means as printed (3 decimals); no paper values for Hopper f2
PAPER = {
    ("MO-Ant-v2", "f1"): {"PBMORL": 7.709, "MOMPO": 8.910, "MORAL": 7.709},
    ("MO-Ant-v2", "f2"): {"PBMORL": 7.637, "MOMPO": 8.914, "MORAL": 7.000},
    ("MMSD-v1", "f1"): {"PBMORL": 1.149, "MOMPO": 2.418, "MORAL": 1.149},
    ("MO-Hopper-v2", "f1"): {"PBMORL": 6.221, "MOMPO": 6.828, "MORAL": 6.236},
}
# by hand, per row (ours, paper's): MOMPO win/win, level/win (means 1.0002 vs 1.0004 print
# 1.000), level/win (0.000 vs 0.0002), win/win, level/—;
# MORAL level/level (exact tie), loss/loss, level/level (all at ε = 0), loss/win, level/—
EXPECTED = {
    "MOMPO": {"ours": ["win", "level", "level", "win", "level"],
              "paper": ["win", "win", "win", "win", None],
              "agrees": [True, False, False, True, None]},
    "MORAL": {"ours": ["level", "loss", "level", "loss", "level"],
              "paper": ["level", "loss", "level", "win", None],
              "agrees": [True, True, True, False, None]},
}


def _frames() -> tuple[pd.DataFrame, pd.DataFrame]:
    rows, paper = [], []
    for (task, pref), by_alg in SEEDS.items():
        for alg, values in by_alg.items():
            for seed, v in enumerate(values):
                rows.append({"task": task, "preferred_objective": pref, "algorithm": alg,
                             "metric": "eps_star", "seed": seed, "value": float(v),
                             "status": "ok"})
    for (task, pref), by_alg in PAPER.items():
        for alg, mean in by_alg.items():
            paper.append({"task": task, "preferred_objective": pref, "algorithm": alg,
                          "metric": "eps_star", "mean": mean, "std": 0.001})
    return pd.DataFrame(rows), pd.DataFrame(paper)


def _signs() -> tuple[pd.DataFrame, pd.DataFrame]:
    per_seed, paper = _frames()
    table = summarise(EXP, per_seed, paper)
    return table, sign_checks(EXP, per_seed, table)


def test_outcome_rule():
    assert outcome(2.0, 5.0) == "win" and outcome(5.0, 2.0) == "loss"
    assert outcome(2.0, 2.0) == "level"
    assert outcome(1.0002, 1.0004) == "level"  # both print 1.000
    assert outcome(1.0, 1.0012) == "win"  # 1.000 vs 1.001
    assert outcome(0.0, 0.0002) == "level" and outcome(-0.0, 0.0) == "level"
    assert outcome(math.nan, 1.0) is None


def test_per_row_outcomes_and_agreement_match_hand_computations():
    _, signs = _signs()
    order = list(SEEDS)
    for peer, exp in EXPECTED.items():
        g = signs[signs.peer == peer].set_index(["task", "preferred_objective"]).loc[order]
        assert list(g.ours_outcome) == exp["ours"]
        assert [None if pd.isna(x) else x for x in g.paper_outcome] == exp["paper"]
        assert [None if pd.isna(x) else bool(x) for x in g.agrees_with_paper] == exp["agrees"]
    # peer − reference means, as before
    ant = signs[(signs.peer == "MOMPO") & (signs.task == "MO-Ant-v2")
                & (signs.preferred_objective == "f1")].iloc[0]
    assert ant.ours_advantage == pytest.approx(3.0)
    assert ant.paper_advantage == pytest.approx(8.910 - 7.709)


def test_rank_sum_p_and_its_floor():
    _, signs = _signs()
    p = signs.set_index(["peer", "task", "preferred_objective"]).p_value
    # fully separated samples: the exact two-sided p is 2 / C(n1 + n2, n1)
    assert p[("MOMPO", "MO-Ant-v2", "f1")] == pytest.approx(2 / 20)
    assert p[("MORAL", "MO-Ant-v2", "f2")] == pytest.approx(0.1)
    assert p[("MOMPO", "MO-Hopper-v2", "f1")] == pytest.approx(2 / 252)
    assert p[("MORAL", "MO-Hopper-v2", "f1")] == pytest.approx(2 / 252)
    assert min_rank_sum_p(3, 3) == pytest.approx(0.1)
    assert min_rank_sum_p(5, 5) == pytest.approx(0.0079365, rel=1e-4)
    assert min_rank_sum_p(1, 1) == 1.0
    assert (signs.seeds_reference[signs.task == "MO-Hopper-v2"].iloc[0]) == 5


def test_summary_counts_in_the_markdown():
    table, signs = _signs()
    md = to_markdown(EXP, table, signs, ["header"])
    assert ("- vs MOMPO, ε*: PBMORL wins 2, loses 0, level 3 of 5 rows (the paper: wins 4, "
            "loses 0, level 0 of 4); the outcome agrees with the paper's in 2 of 4 rows; "
            "p < 0.05 in 1 of the win/loss rows") in md
    assert ("- vs MORAL, ε*: PBMORL wins 0, loses 2, level 3 of 5 rows (the paper: wins 1, "
            "loses 1, level 2 of 4); the outcome agrees with the paper's in 3 of 4 rows; "
            "p < 0.05 in 1 of the win/loss rows") in md
    assert "with 3 seeds a two-sided rank-sum test cannot reach p < 0.05 (min p = 0.1)" in md
    assert "with 5 seeds it can (min p ≈ 0.008)" in md
    assert "3 vs 3 seeds: 0.1" in md and "5 vs 5 seeds: 0.00794" in md
    # MMSD rows: the golden-point line is in the header of both outputs
    assert "MMSD-v1: ε against the golden point" in md
    assert "MMSD-v1: ε against the golden point" in to_latex(EXP, table, ["header"])
    mujoco = table[table.task != "MMSD-v1"]
    assert "golden point" not in to_markdown(EXP, mujoco, signs, ["header"])


def test_mmsd_runs_are_scored_against_the_golden_point():
    smoke = get_budget("smoke")
    exp = EXPERIMENTS["table7"]  # ε* and ε̄
    pb = next(c for c in exp.columns if c.label == "PBMORL")
    g = [np.array(golden_point(i).objectives) for i in range(3)]
    # f1: one point at g*(f1), one displaced by (0, −0.3, +0.4): distances 0 and 0.5; f3: one
    # point displaced by (0, 0, −0.12) and (0, 0.09, 0): distance sqrt(0.12² + 0.09²) = 0.15
    sets = {"f1": [g[0], g[0] + [0.0, -0.3, 0.4]],
            "f2": [g[1] + [0.6, 0.0, 0.8]],
            "f3": [g[2] + [0.0, 0.09, -0.12]]}
    results = {}
    for pref, F in sets.items():
        F = np.asarray(F)
        results[exp.spec("MMSD-v1", pb, pref, 0, smoke)] = RunResult(
            "PBMORL", "MMSD-v1", 0, Budget(10), {"env_options": {}}, F, np.full_like(F, 1 / 3))
    per_seed = score(exp, smoke, [0], results, only=["MMSD-v1"])
    got = per_seed.set_index(["preferred_objective", "metric"]).value
    assert got[("f1", "eps_star")] == pytest.approx(0.0, abs=1e-12)
    assert got[("f1", "eps_bar")] == pytest.approx(0.25)
    assert got[("f2", "eps_star")] == pytest.approx(1.0)
    assert got[("f3", "eps_star")] == pytest.approx(0.15)
    # against the hyperplane f1 = 1 both f1 points would score 0 (that is what did not
    # discriminate): the displaced one has f1 = 1 as well
    assert sets["f1"][1][0] == pytest.approx(1.0)


def test_a_tied_level_row_is_not_counted_as_significant():
    """Three 0s against three 2e-16s: level at 3 decimals, yet scipy's tie-corrected normal
    approximation gives p = 0.047 (below the exact floor 0.1); the summary does not count it."""
    rows = [{"task": "MMSD-v1", "preferred_objective": "f3", "algorithm": alg,
             "metric": "eps_star", "seed": s, "value": v, "status": "ok"}
            for alg, v in (("PBMORL", 0.0), ("MOMPO", 2.220446049250313e-16)) for s in range(3)]
    per_seed = pd.DataFrame(rows)
    table = summarise(EXP, per_seed, None)
    signs = sign_checks(EXP, per_seed, table)
    row = signs.iloc[0]
    assert row.ours_outcome == "level" and row.p_value == pytest.approx(0.0469, abs=1e-3)
    md = to_markdown(EXP, table, signs, [])
    assert ("PBMORL wins 0, loses 0, level 1 of 1 rows (the paper: wins 0, loses 0, level 0 of "
            "0); the outcome agrees with the paper's in 0 of 0 rows; p < 0.05 in 0 of the "
            "win/loss rows") in md
