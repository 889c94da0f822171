"""reproduce/: budgets, the experiments' grids, scoring and the sign checks, against hand
computations on synthetic records."""

from __future__ import annotations

import math
import os

import numpy as np
import pandas as pd
import pytest
from scipy.stats import mannwhitneyu

from pbmorl.core.interface import Budget, RunResult
from reproduce.grid.budgets import BUDGETS, get_budget, setting_of
from reproduce.grid.experiments import EXPERIMENTS, get_experiment
from reproduce.report import paper as paper_tables
from reproduce.report.tables import score, sign_checks, summarise, to_latex, to_markdown


@pytest.mark.skipif(not os.path.isdir(paper_tables.SOURCE),
                    reason="the paper's tables (../shared/paper/tables) are absent")
def test_budgets_paper_level_is_table4():
    paper = pd.read_csv(os.path.join(paper_tables.SOURCE, "table04.csv"))
    steps = paper[paper.hyperparameter == "# of environment steps"].set_index("setting").value
    b = get_budget("paper")
    table4 = {k: b.env_steps[k] for k in ("mujoco2", "mujoco3", "mmsd")}
    assert table4 == {"mujoco2": steps["MuJoCo (m=2)"], "mujoco3": steps["MuJoCo (m=3)"],
                      "mmsd": steps["Microgrid"]}
    # the Go2 has no Table 4 column: MuJoCo's budget is our choice for it
    assert b.env_steps["go2"] == b.env_steps["go2_5obj"] == steps["MuJoCo (m=2)"]
    assert setting_of("Go2-v0") == "go2" and setting_of("Go2-5obj-v0") == "go2_5obj"
    queries = paper[paper.hyperparameter == "# of interactions with the DM"].value
    assert (queries == b.n_queries).all() and b.seeds == 10
    assert setting_of("MO-Hopper-v3") == "mujoco3" and setting_of("MMSD-v1") == "mmsd"
    with pytest.raises(ValueError, match="known"):
        get_budget("huge")
    for level in BUDGETS.values():
        assert level.name in level.summary()


def test_grids_share_runs_and_run_a_posteriori_methods_once():
    small = get_budget("small")
    t6 = EXPERIMENTS["table6"].specs(small, [0, 1, 2])
    # 18 (task, preference) rows x 5 columns x 3 seeds, as the paper's Table 6
    assert len(t6) == 18 * 5 * 3
    t9 = set(EXPERIMENTS["table9"].specs(small, [0, 1, 2]))
    assert set(t6) <= t9  # Table 9's PBMORL (40 queries) and peers are Table 6's runs
    queries = {s.config["n_queries"] for s in t9 if s.algorithm == "PBMORL"}
    assert queries == {40, 20, 10}
    smoke_q = {s.config["n_queries"] for s in EXPERIMENTS["table9"].specs(get_budget("smoke"), [0])
               if s.algorithm == "PBMORL"}
    assert smoke_q == {2, 1}
    t7 = EXPERIMENTS["table7"].specs(small, [0])
    ra = [s for s in t7 if s.algorithm == "RA"]
    assert {s.preference for s in ra} == {"none"} and len(ra) == 7  # once per MuJoCo task
    assert not [s for s in t7 if s.algorithm == "MOIA" and s.task_id != "MMSD-v1"]
    pb = next(s for s in t6 if s.algorithm == "PBMORL" and s.task_id == "MO-Ant-v2")
    assert pb.config["n_queries"] == 40 and pb.config["moppo"]["num_steps"] == 512
    assert pb.env_steps == 500_000
    tch = [s for s in EXPERIMENTS["table12"].specs(small, [0])
           if s.config.get("seeding_scalarization") == "tch"]
    assert len(tch) == 18 and all(s.task_id == "MMSD-v1" or s.config["moppo"]["num_steps"] == 512
                                  for s in tch)
    with pytest.raises(ValueError, match="no task"):
        EXPERIMENTS["table11"].specs(small, [0], only=["MO-Ant-v2"])
    with pytest.raises(ValueError, match="unknown experiment"):
        get_experiment("table99")


def _result(algorithm, task, F, seed):
    F = np.asarray(F, dtype=float)
    return RunResult(algorithm, task, seed, Budget(10), {}, F, np.full_like(F, 0.5))


def test_score_summary_and_signs_against_hand_computations():
    exp = EXPERIMENTS["table7"]
    smoke = get_budget("smoke")
    task = "MO-Swimmer-v2"
    pb = next(c for c in exp.columns if c.label == "PBMORL")
    ra = next(c for c in exp.columns if c.label == "RA")
    results = {}
    # golden g = 10000, ε = |g − f_i| / 1000
    pb_sets = {("f1", 0): [[9000.0, 0.0], [5000.0, 100.0]], ("f1", 1): [[8000.0, 0.0]],
               ("f2", 0): [[0.0, 9500.0]], ("f2", 1): [[0.0, 9000.0]]}
    for (pref, seed), F in pb_sets.items():
        results[exp.spec(task, pb, pref, seed, smoke)] = _result("PBMORL", task, F, seed)
    for seed, F in ((0, [[7000.0, 7000.0]]), (1, [[6000.0, 8000.0]])):
        results[exp.spec(task, ra, "f1", seed, smoke)] = _result("RA", task, F, seed)
    per_seed = score(exp, smoke, [0, 1], results, only=[task])
    got = per_seed.set_index(["preferred_objective", "algorithm", "metric", "seed"]).value
    assert got[("f1", "PBMORL", "eps_star", 0)] == pytest.approx(1.0)
    assert got[("f1", "PBMORL", "eps_bar", 0)] == pytest.approx((1.0 + 5.0) / 2)
    assert got[("f2", "RA", "eps_star", 1)] == pytest.approx(2.0)  # one RA run, both prefs
    assert got[("f1", "RA", "eps_star", 0)] == pytest.approx(3.0)
    paper = pd.DataFrame([
        {"task": task, "preferred_objective": "f1", "algorithm": "PBMORL", "metric": "eps_star",
         "mean": 9.747, "std": 1e-4},
        {"task": task, "preferred_objective": "f1", "algorithm": "RA", "metric": "eps_star",
         "mean": 9.756, "std": math.nan}])
    table = summarise(exp, per_seed, paper)
    row = table[(table.preferred_objective == "f1") & (table.algorithm == "PBMORL")
                & (table.metric == "eps_star")].iloc[0]
    assert row["mean"] == pytest.approx(1.5) and row["std"] == pytest.approx(np.std([1, 2],
                                                                                   ddof=1))
    assert row.seeds == 2 and row.paper_mean == 9.747
    signs = sign_checks(exp, per_seed, table)
    s = signs[(signs.preferred_objective == "f1") & (signs.metric == "eps_star")].iloc[0]
    assert s.peer == "RA" and s.ours_advantage == pytest.approx(3.5 - 1.5)
    assert s.paper_advantage == pytest.approx(9.756 - 9.747)
    assert s.ours_outcome == s.paper_outcome == "win" and s.agrees_with_paper
    expect_p = mannwhitneyu([1.0, 2.0], [3.0, 4.0], alternative="two-sided").pvalue
    assert s.p_value == pytest.approx(expect_p)
    unknown = signs[(signs.preferred_objective == "f2")].iloc[0]
    assert unknown.agrees_with_paper is None  # no paper value for f2 in this frame
    assert pd.isna(unknown.paper_outcome)
    md = to_markdown(exp, table, signs, ["header line"])
    assert "| MO-Swimmer-v2 | f1 | 1.500 (0.707) / 9.747 (0.0001)" in md
    tex = to_latex(exp, table, ["header"])
    assert r"\begin{tabular}" in tex and "$\\epsilon^*$" in tex
