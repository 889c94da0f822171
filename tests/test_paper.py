"""The paper's numbers in results/paper/: regenerated from the transcription, spot-checked."""

from __future__ import annotations

import os

import numpy as np
import pandas as pd
import pytest

import envs
from reproduce.report import paper

pytestmark = pytest.mark.skipif(not os.path.isdir(paper.SOURCE),
                                reason="the paper's tables (../shared/paper/tables) are absent")


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    paper.generate(out=str(out))
    return str(out)


def value(frame, **where) -> pd.Series:
    sel = frame
    for k, v in where.items():
        sel = sel[sel[k] == v]
    assert len(sel) == 1, where
    return sel.iloc[0]


def test_committed_csvs_are_up_to_date(fresh):
    for name in sorted(os.listdir(fresh)):
        committed = os.path.join(paper.OUT, name)
        assert os.path.exists(committed), f"results/paper/{name} missing: python -m reproduce.paper"
        with open(committed) as a, open(os.path.join(fresh, name)) as b:
            assert a.read() == b.read(), f"results/paper/{name} is stale: python -m reproduce.paper"


@pytest.mark.parametrize("table", paper.METRIC_TABLES)
def test_metric_tables_match_the_source(fresh, table):
    got = paper.paper_values(table, fresh)
    src = pd.read_csv(os.path.join(paper.SOURCE, f"table{table:02d}.csv"), dtype=str,
                      keep_default_na=False)
    assert list(got.columns) == paper.METRIC_COLUMNS and len(got) == len(src)
    assert set(got.task) <= set(envs.TASKS)  # every task is a registry id
    assert set(got.metric) <= {"eps_star", "eps_bar"}
    assert set(got.preferred_objective) <= {"f1", "f2", "f3"}
    np.testing.assert_array_equal(got["mean"], src["mean"].astype(float))
    assert list(got.raw) == list(src.raw)
    assert (got.table == table).all()


def test_spot_checks(fresh):
    t6 = paper.paper_values(6, fresh)
    row = value(t6, task="MO-Ant-v2", preferred_objective="f1", algorithm="PBMORL",
                metric="eps_star")
    assert row["mean"] == 7.709 and row["std"] == pytest.approx(1.68e-3)
    assert row.raw == "7.709(1.68E-3)"
    assert value(t6, task="MMSD-v1", preferred_objective="f1", algorithm="MORAL",
                 metric="eps_star")["mean"] == 2.48
    t7 = paper.paper_values(7, fresh)
    assert set(t7[t7.algorithm == "MOIA"].task) == {"MMSD-v1"}
    assert "MMSD-v1" not in set(t7[t7.algorithm.isin(["PGMORL", "RA"])].task)
    assert value(t7, task="MO-Humanoid-v2", preferred_objective="f2", algorithm="RA",
                 metric="eps_bar")["mean"] == 4.67
    t8 = paper.paper_values(8, fresh)
    assert set(t8.algorithm) == {"PBMORL", "PDMORL"}
    assert value(t8, task="MO-Ant-v2", preferred_objective="f1", algorithm="PDMORL",
                 metric="eps_star")["mean"] == 7.698
    t11 = paper.paper_values(11, fresh)
    assert "kappa1=80%,kappa2=20%" in set(t11.algorithm)


def test_table9_has_means_only(fresh):
    t9 = paper.paper_values(9, fresh)
    assert t9["std"].isna().all() and (t9.raw.astype(float) == t9["mean"]).all()
    t6 = paper.paper_values(6, fresh)
    main = t9[t9.algorithm == "PBMORL(40 queries)"].assign(algorithm="PBMORL")
    merged = t6.merge(main, on=["task", "preferred_objective", "algorithm", "metric"])
    assert len(merged) == 18 and (merged.mean_x == merged.mean_y).all()


def test_go2_and_hyperparameter_tables(fresh):
    t1 = paper.paper_values(1, fresh)
    assert list(t1.columns[:7]) == paper.GO2_COLUMNS and set(t1.task) == {"Go2"}
    assert value(t1, preference="High speed", metric="avg_torque_nm")["value"] == 28.4631
    t4 = paper.paper_values(4, fresh)
    assert value(t4, hyperparameter="# of environment steps",
                 setting="Microgrid")["value"] == 4_000_000


def test_readme_and_errors(fresh, tmp_path):
    text = open(os.path.join(fresh, "README.md")).read()
    assert "python -m reproduce.paper" in text and "means only" in text
    with pytest.raises(FileNotFoundError, match="shared/paper/tables"):
        paper.generate(source=str(tmp_path / "absent"), out=str(tmp_path / "out"))
    with pytest.raises(FileNotFoundError, match="reproduce.paper"):
        paper.paper_values(3, fresh)
    with pytest.raises(KeyError):
        paper.task_id("Go2")
