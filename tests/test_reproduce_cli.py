"""The table and figure commands end to end at the smoke budget: outputs well formed, figures
drawn from the same records, and a grid killed midway resumes to the same table."""

from __future__ import annotations

import dataclasses
import glob
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from reproduce import fig7, table7
from reproduce.grid import cli
from reproduce.report import check_outputs, fig_common, table_files
from reproduce.runs import plot_front

ARGS = ["--budget", "smoke", "--only", "MO-Swimmer-v2", "--workers", "1", "--no-progress"]


def _args(tmp, name):
    return [*ARGS, "--runs", str(tmp / f"runs_{name}"), "--out", str(tmp / f"out_{name}")]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("grid")
    assert table7.main(_args(tmp, "a")) == 0
    return tmp


def test_table_outputs_are_well_formed_and_name_their_command(uninterrupted):
    out = uninterrupted / "out_a" / "partial"  # --only: a partial grid, never the whole one's
    assert not (uninterrupted / "out_a" / "table7.csv").exists()
    assert check_outputs.problems("table7", str(out), ["MO-Swimmer-v2"]) == []
    t = pd.read_csv(out / "table7.csv")
    # PBMORL, PGMORL and RA on both preferences, two metrics; the paper's values beside ours
    assert len(t) == 3 * 2 * 2 and t.paper_mean.notna().all() and (t.seeds == 1).all()
    md = (out / "table7.md").read_text()
    assert "python -m reproduce.table7 --budget smoke" in md and "budget smoke" in md
    records = glob.glob(str(uninterrupted / "runs_a" / "smoke" / "*" / "*" / "*.json"))
    assert len(records) == 4  # PGMORL and RA ran once for both preferences
    assert check_outputs.problems("table7", str(out)) != []  # the full table would miss rows


def test_each_cell_keeps_the_policy_that_set_its_eps_star(uninterrupted, tmp_path):
    import json

    import numpy as np

    from reproduce.runs import watch
    out = uninterrupted / "out_a" / "partial"
    seeds = pd.read_csv(out / "table7_seeds.csv")
    files = sorted((out / "policies" / "table7").glob("*.npz"))
    # PBMORL, PGMORL and RA on f1 and f2 (MOIA does not apply to Swimmer)
    assert len(files) == 6
    cell_file = out / "policies" / "table7" / "MO-Swimmer-v2_f1_RA.npz"
    with np.load(cell_file, allow_pickle=False) as data:
        cell = json.loads(str(data["cell"]))
        F = data["objectives"]
    row = seeds[(seeds.algorithm == "RA") & (seeds.preferred_objective == "f1")
                & (seeds.metric == "eps_star")]
    assert cell["eps_star"] == pytest.approx(row["value"].min())
    # the stored member is the RA run's EP member closest to the golden value of f1
    record = json.loads(open(cell["record"]).read())
    ep = np.asarray(record["ep_objectives"])
    assert np.array_equal(F, ep[np.argmin(np.abs(10000 - ep[:, 0]))])
    gif = tmp_path / "cell.gif"
    assert watch.main([str(cell_file), "--out", str(gif), "--steps", "50"]) == 0
    assert gif.stat().st_size > 1000


def test_figures_and_plot_front_draw_from_the_stored_records(uninterrupted, monkeypatch):
    import reproduce.grid.runner as runner

    def no_new_runs(*_a, **_k):
        raise AssertionError("a figure reran a stored run")
    monkeypatch.setattr(runner, "execute", no_new_runs)
    assert fig7.main(_args(uninterrupted, "a")) == 0
    for ext in ("png", "pdf"):
        assert os.path.getsize(uninterrupted / "out_a" / "partial" / f"fig7.{ext}") > 1000
    records = sorted(glob.glob(str(uninterrupted / "runs_a" / "smoke" / "*" / "*" / "*.json")))
    out = uninterrupted / "fronts.png"
    assert plot_front.main([*records, "--out", str(out), "--all-points"]) == 0
    assert out.exists() and (uninterrupted / "fronts.pdf").exists()
    with pytest.raises(SystemExit):
        plot_front.main([str(uninterrupted / "out_a" / "partial" / "table7.csv")])


def test_a_grid_killed_midway_resumes_to_the_same_table(uninterrupted):
    tmp = uninterrupted
    runs = tmp / "runs_b"
    cmd = [sys.executable, "-m", "reproduce.table7", *_args(tmp, "b")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if glob.glob(str(runs / "smoke" / "*" / "*" / "*.json")):
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = glob.glob(str(runs / "smoke" / "*" / "*" / "*.json"))
    assert 1 <= len(done) < 4, "kill the grid after its first record, before its last"
    assert table7.main(_args(tmp, "b")) == 0
    a = pd.read_csv(tmp / "out_a" / "partial" / "table7.csv")
    b = pd.read_csv(tmp / "out_b" / "partial" / "table7.csv")
    pd.testing.assert_frame_equal(a, b)
    assert not glob.glob(str(runs / "**" / "*.lock"), recursive=True)
    assert not glob.glob(str(runs / "**" / ".*tmp*"), recursive=True)


def test_no_run_tabulates_finished_records_only(uninterrupted, monkeypatch, tmp_path):
    import reproduce.grid.runner as runner

    def no_new_runs(*_a, **_k):
        raise AssertionError("--no-run ran something")
    monkeypatch.setattr(runner, "execute", no_new_runs)
    records = sorted(glob.glob(str(uninterrupted / "runs_a" / "smoke" / "*" / "*" / "*.json")))
    runs = tmp_path / "runs"
    for path in records[:2]:  # a partial grid: two of its four records
        dst = runs / os.path.relpath(path, uninterrupted / "runs_a")
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_bytes(open(path, "rb").read())
    args = [*ARGS, "--runs", str(runs), "--out", str(tmp_path / "out"), "--no-run"]
    assert table7.main(args) == 0
    md = (tmp_path / "out" / "partial" / "table7.md").read_text()
    assert "**Partial**: 2 of 4 runs" in md
    progress = pd.read_csv(tmp_path / "out" / "partial" / "table7_progress.csv").iloc[0]
    assert (progress.runs_done, progress.runs_total, str(progress.seeds)) == (2, 4, "0")
    full = pd.read_csv(uninterrupted / "out_a" / "partial" / "table7.csv")
    part = pd.read_csv(tmp_path / "out" / "partial" / "table7.csv")
    keys = ["task", "preferred_objective", "algorithm", "metric"]
    merged = part.merge(full, on=keys, suffixes=("", "_full"))
    assert len(part) and len(merged) == len(part)
    assert (merged["mean"] == merged["mean_full"]).all()  # the finished runs score the same


def test_retire_partial_removes_only_that_outputs_partial_files(tmp_path):
    part = tmp_path / "partial"
    part.mkdir()
    names = ["table1.csv", "table1_seeds.csv", "table1.md", "table10.csv", "table10_signs.csv",
             "fig1.png"]
    for n in names:
        (part / n).write_text("x")
    removed = table_files.retire_partial(str(tmp_path), "table1")
    assert sorted(os.path.basename(p) for p in removed) == ["table1.csv", "table1.md",
                                                             "table1_seeds.csv"]
    assert sorted(os.listdir(part)) == ["fig1.png", "table10.csv", "table10_signs.csv"]
    assert table_files.retire_partial(str(tmp_path / "nowhere"), "table1") == []


def test_a_complete_grid_supersedes_its_partial_table(uninterrupted, monkeypatch, tmp_path):
    """--no-run over part of a grid writes out/partial/; the complete grid's table removes
    it, while a run restricted by --only (a different table) leaves it."""
    import reproduce.grid.runner as runner

    def no_new_runs(*_a, **_k):
        raise AssertionError("ran a stored run")
    monkeypatch.setattr(runner, "execute", no_new_runs)
    swimmer = dataclasses.replace(table7.EXPERIMENT, tasks=("MO-Swimmer-v2",))
    out = tmp_path / "out"
    common = ["--budget", "smoke", "--workers", "1", "--no-progress",
              "--runs", str(uninterrupted / "runs_a"), "--out", str(out)]
    assert table_files.table_main(swimmer, [*common, "--no-run"]) == 0
    assert fig_common.fig_main("fig7", "table7", "Fig. 7", fig7.draw,
                               [*ARGS, *common[5:], "--no-run"]) == 0
    partial = sorted(os.listdir(out / "partial"))
    assert "table7.md" in partial and "table7_signs.csv" in partial and "fig7.png" in partial
    assert table_files.table_main(swimmer, [*common, "--only", "MO-Swimmer-v2"]) == 0
    assert sorted(os.listdir(out / "partial")) == partial  # --only: not the whole grid
    assert table_files.table_main(swimmer, common) == 0
    assert sorted(os.listdir(out / "partial")) == ["fig7.pdf", "fig7.png"]
    assert (out / "table7.md").exists() and "**Partial**" not in (out / "table7.md").read_text()


def _copy_records(src, dst, keep) -> None:
    for path in glob.glob(str(src / "smoke" / "*" / "*" / "*.json")):
        if keep(path):
            target = dst / os.path.relpath(path, src)
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(open(path, "rb").read())


def test_one_row_and_some_columns_train_only_those(uninterrupted, monkeypatch, tmp_path):
    """--preferences picks a task's row, --columns what trains: the other columns' records are
    tabulated beside it, a missing one stays missing (nothing else runs), outputs go to partial/."""
    import reproduce.grid.runner as runner
    runs = tmp_path / "runs"
    _copy_records(uninterrupted / "runs_a", runs, keep=lambda p: f"{os.sep}RA{os.sep}" not in p)
    ran, real = [], runner.execute

    def execute(spec, **kw):
        ran.append(spec)
        return real(spec, **kw)
    monkeypatch.setattr(runner, "execute", execute)
    args = [*ARGS, "--runs", str(runs), "--out", str(tmp_path / "out"), "--preferences", "f2"]
    assert table7.main([*args, "--columns", "PGMORL"]) == 0
    assert ran == []  # PGMORL's record is there; RA's is missing but not selected
    t = pd.read_csv(tmp_path / "out" / "partial" / "table7.csv")
    assert set(t.preferred_objective) == {"f2"} and set(t.algorithm) == {"PBMORL", "PGMORL"}
    md = (tmp_path / "out" / "partial" / "table7.md").read_text()
    assert "--preferences f2, --columns PGMORL trained" in md and "**Partial**: 2 of 3 runs" in md
    assert table7.main([*args, "--columns", "RA"]) == 0
    assert [(s.algorithm, s.preference) for s in ran] == [("RA", "none")]
    t = pd.read_csv(tmp_path / "out" / "partial" / "table7.csv")
    assert set(t.algorithm) == {"PBMORL", "PGMORL", "RA"} and set(t.preferred_objective) == {"f2"}
    assert not (tmp_path / "out" / "table7.csv").exists()  # never over the whole grid's


@pytest.mark.parametrize("bad, says", [
    (["--preferences", "f4"], "has no preference(s) f4; its preferences: f1, f2, f3"),
    (["--columns", "PBMORL", "RAA"], "has no column(s) RAA; its columns: PBMORL, PGMORL, RA, MOIA"),
])
def test_a_bad_row_or_column_is_an_error_naming_the_choices(bad, says, capsys):
    with pytest.raises(SystemExit):
        table7.main(["--budget", "smoke", *bad])
    assert says in capsys.readouterr().err


def test_within_trains_only_the_runs_whose_estimate_fits(uninterrupted, monkeypatch, tmp_path,
                                                         capsys):
    """--within H starts a missing run only while its estimate (the plan's high figure) ends
    within H hours; the others are left for a later call, which the output says."""
    from reproduce.grid.plan import SpeedCheck
    runs = tmp_path / "runs"
    _copy_records(uninterrupted / "runs_a", runs,
                  keep=lambda p: f"{os.sep}RA{os.sep}" not in p and "PGMORL" not in p)
    monkeypatch.setattr(cli, "speed_check", lambda planned, **_: SpeedCheck())
    hours = {"RA": 10.0, "PGMORL": 0.0001}
    monkeypatch.setattr(cli, "estimate_s", lambda r, check, planned, full_eval=False:
                        3600.0 * hours.get(r.spec.algorithm, 0.0))
    args = [*ARGS, "--runs", str(runs), "--out", str(tmp_path / "out"), "--within", "1"]
    assert table7.main(args) == 0
    out = capsys.readouterr().out
    assert "1 of 2 missing runs fit on their own" in out
    assert "4 runs: 1 trained, 2 loaded from records" in out
    assert "1 runs left for a later part" in out
    assert glob.glob(str(runs / "smoke" / "PGMORL" / "*" / "*.json"))
    assert not glob.glob(str(runs / "smoke" / "RA" / "*" / "*.json"))


def test_within_is_refused_with_plan_or_a_bad_number(capsys):
    for bad in (["--within", "0"], ["--within", "2", "--plan"]):
        with pytest.raises(SystemExit):
            table7.main(["--budget", "smoke", *bad])
    assert "--within" in capsys.readouterr().err


def test_seed_list_runs_only_those_seeds_into_partial(uninterrupted, monkeypatch, tmp_path):
    """--seed-list S trains seed S alone (not 0..S), loads nothing else, and writes under
    partial/ naming the seeds."""
    import reproduce.grid.runner as runner
    ran, real = [], runner.execute

    def execute(spec, **kw):
        ran.append(spec)
        return real(spec, **kw)
    monkeypatch.setattr(runner, "execute", execute)
    args = [*ARGS, "--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "out"),
            "--preferences", "f2", "--columns", "PGMORL", "--seed-list", "2"]
    assert table7.main(args) == 0
    assert [(s.algorithm, s.seed) for s in ran] == [("PGMORL", 2)]
    md = (tmp_path / "out" / "partial" / "table7.md").read_text()
    assert "Seeds: [2]." in md and "seeds 2 of the budget's" in md


@pytest.mark.parametrize("bad, says", [
    (["--seeds", "2", "--seed-list", "1"], "do not go together"),
    (["--seed-list", "1", "1"], "distinct seeds >= 0"),
    (["--seed-list", "-1"], "distinct seeds >= 0"),
])
def test_a_bad_seed_list_is_refused(bad, says, capsys):
    with pytest.raises(SystemExit):
        table7.main(["--budget", "smoke", *bad])
    assert says in capsys.readouterr().err
