"""The Go2 tables and figures (reproduce.go2_*, table1/5/13/14/15, fig2, fig9)."""

from __future__ import annotations

import ctypes.util
import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from pbmorl.core.interface import Budget, RunResult
from reproduce.go2.go2_experiments import GO2_EXPERIMENTS, get_go2_experiment
from reproduce.go2.go2_tables import (
    Go2Context,
    claim_table,
    claims,
    per_seed,
    summarise,
    to_latex,
    to_markdown,
)
from reproduce.grid import registry
from reproduce.grid.budgets import get_budget

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_grids_and_shared_runs():
    smoke = get_budget("smoke")
    t1 = get_go2_experiment("table1")
    assert len(t1.rows) == 13 and len(t1.specs(smoke, [0])) == 13
    pb = {s.preference: s for s in t1.specs(smoke, [0]) if s.algorithm == "PBMORL"}
    assert set(pb) == {"stationary", "moderate", "high"}
    ppo = [s for s in t1.specs(smoke, [0]) if s.algorithm == "Scalarized-PPO"]
    assert {s.preference for s in ppo} == {"none"}
    assert sorted((s.config["reward"], tuple(s.config["weights"])) for s in ppo)[0] == (
        "basic", (0.1, 0.9))
    # the sensitivity tables' default rows are Table 1's PBMORL runs
    for name, default in (("table13", "alpha=1.0"), ("table14", "beta=0.1"),
                          ("table15", "eta=0.2")):
        exp = GO2_EXPERIMENTS[name]
        specs = {(r.label, r.preference): exp.spec(r, 0, smoke) for r in exp.rows}
        assert len(exp.rows) == 9
        for pref, spec in pb.items():
            assert specs[(default, pref)] == spec
    t5 = get_go2_experiment("table5").specs(smoke, [0])
    assert {s.task_id for s in t5} == {"Go2-5obj-v0"}
    assert all(s.config["weight_divisions"] == 2 for s in t5)
    with pytest.raises(ValueError, match="unknown Go2 experiment"):
        get_go2_experiment("table99")


def test_registry_refuses_mismatched_runs():
    with pytest.raises(ValueError, match="does not apply"):
        registry.check_run("Scalarized-PPO", "MO-Swimmer-v2", "none")
    with pytest.raises(ValueError, match="on the Go2 a preference is one of"):
        registry.check_run("PBMORL", "Go2-v0", "f1")
    with pytest.raises(ValueError, match="is a Go2 profile"):
        registry.check_run("PBMORL", "MO-Swimmer-v2", "high")
    with pytest.raises(ValueError, match="does not apply"):
        registry.check_run("MORAL", "Go2-v0", "high")
    registry.check_run("PBMORL", "Go2-5obj-v0", "moderate")


def _result(F, speed, torque) -> RunResult:
    ms = {"speed": speed, "torque": torque, "survived": 1.0, "torque_abs_mean": 1.0,
          "torque_abs_sum": 12.0}
    return RunResult("PBMORL", "Go2-v0", 0, Budget(10), {}, np.array([F]), np.array([[.5, .5]]),
                     extra={"chosen": {"objectives": list(F), "measures": ms}})


def _ctx(name, results, tmp_path) -> Go2Context:
    exp = get_go2_experiment(name)
    return Go2Context(exp, get_budget("smoke"), [0, 1], results, str(tmp_path), "cmd", 2 * len(
        exp.rows))


def test_summary_means_paper_values_and_claims(tmp_path):
    exp = get_go2_experiment("table1")
    rows = {(r.label, r.preference): r for r in exp.rows}
    st, mo, hi = (rows[("PBMORL", p)] for p in ("stationary", "moderate", "high"))
    b1 = rows[("Scalarized PPO basic reward [0.1, 0.9]", "none")]
    c5 = rows[("Scalarized PPO complex reward [0.9, 0.1]", "none")]
    results = {(st, 0): _result([20.0, 90.0], 0.01, 6.0),
               (st, 1): _result([20.0, 89.0], 0.03, 8.0),
               (mo, 0): _result([70.0, 80.0], 2.4, 14.0),
               (hi, 0): _result([120.0, 60.0], 5.0, 30.0),
               (b1, 0): _result([20.0, 70.0], 0.0, 30.0),
               (c5, 0): _result([130.0, 40.0], 5.6, 45.0)}
    ctx = _ctx("table1", results, tmp_path)
    seeds = per_seed(ctx)
    table = summarise(ctx, seeds)
    assert len(table) == 26  # 13 rows × 2 metrics
    cell = table[(table.setting == "PBMORL") & (table.preference == "Stationary")
                 & (table.metric == "avg_speed_mps")].iloc[0]
    assert cell["mean"] == pytest.approx(0.02) and cell["std"] == pytest.approx(np.std(
        [0.01, 0.03], ddof=1)) and cell.seeds == 2 and cell.paper == pytest.approx(0.0039)
    torque = table[(table.setting == c5.label) & (table.metric == "avg_torque_nm")].iloc[0]
    assert torque.paper == pytest.approx(45.4319) and torque["mean"] == pytest.approx(45.0)
    missing = table[(table.setting == rows[("Scalarized PPO basic reward [0.5, 0.5]",
                                             "none")].label)].iloc[0]
    assert missing.seeds == 0 and np.isnan(missing["mean"])
    lines = claims(ctx, seeds)
    assert "**yes** (0.020, 2.400, 5.000 m/s)" in lines[0]
    assert "**yes** (0.100 m/s away)" in lines[1]
    assert "**no** (1 of 2)" in lines[2]  # b1 is dominated by π p1, c5 by no PBMORL policy
    # the paper's 9 of 10 as the bar: 1 of 2 falls short, 2 of 2 would reach it
    assert list(claim_table(ctx, seeds).holds) == ["yes", "yes", "no"]
    md = to_markdown(ctx, table, lines)
    assert "| Stationary | PBMORL | pi^{p_1} | 0.020 ± 0.014 | 0.0039 |" in md
    assert "Partial" in md and "\\hline" in to_latex(ctx, table)


def test_sensitivity_table_joins_its_paper_rows(tmp_path):
    exp = get_go2_experiment("table13")
    row = next(r for r in exp.rows if r.label == "alpha=0.1" and r.preference == "moderate")
    ctx = _ctx("table13", {(row, 0): _result([60.0, 50.0], 3.0, 40.0)}, tmp_path)
    table = summarise(ctx, per_seed(ctx))
    got = table[(table.setting == "alpha=0.1") & (table.preference == "Moderate speed")]
    assert dict(zip(got.metric, got.paper, strict=True)) == {"avg_speed_mps": 3.855,
                                                             "avg_torque_nm": 39.302}
    assert claims(ctx, per_seed(ctx)) == []


def test_fig9_and_partial_table1_from_the_command_line(tmp_path):
    runs, out = tmp_path / "runs", tmp_path / "out"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    common = ["--budget", "smoke", "--runs", str(runs), "--out", str(out), "--no-progress"]
    subprocess.run([sys.executable, "-m", "reproduce.fig9", *common], cwd=ROOT, env=env,
                   check=True, capture_output=True, timeout=600)
    assert (out / "fig9.png").stat().st_size > 10_000
    # fig9's run is Table 1's high-speed PBMORL run: Table 1 tabulates it without running,
    # and (where offscreen GL exists) renders its chosen policy
    egl = ctypes.util.find_library("EGL") is not None
    videos = ["--videos", "12"] if egl else []
    done = subprocess.run([sys.executable, "-m", "reproduce.table1", *common, "--no-run",
                           *videos], cwd=ROOT, env={**env, "MUJOCO_GL": "egl"}, check=True,
                          capture_output=True, text=True, timeout=600)
    assert "1 of 13 runs finished" in done.stdout
    if egl:
        gif = out / "partial" / "videos" / "table1_high_s0.gif"
        assert "table1: 1 video(s)" in done.stdout and gif.stat().st_size > 1_000
        from PIL import Image
        with Image.open(gif) as im:
            assert im.n_frames >= 6  # 12 steps, every other one drawn
    table = pd.read_csv(out / "partial" / "table1.csv")
    high = table[(table.preference == "High speed") & (table.metric == "avg_speed_mps")]
    assert high.seeds.iloc[0] == 1 and high.paper.iloc[0] == pytest.approx(5.5442)
    seeds = pd.read_csv(out / "partial" / "table1_seeds.csv")
    F = json.loads(seeds.objectives.iloc[0])
    assert len(F) == 2 and seeds.survived.iloc[0] <= 1.0
    # the run's chosen policy is kept in a committed file: the objectives the row reports
    kept = out / "partial" / "policies" / "table1" / "Go2-v0_high_PBMORL-s0.npz"
    with np.load(kept, allow_pickle=False) as data:
        cell = json.loads(str(data["cell"]))
        assert np.allclose(data["objectives"], F) and cell["eps_star"] is None
    record = json.loads(open(cell["record"]).read())
    assert cell["record_checksum"] == record["checksum"] and cell["preference"] == "high"
    with np.load(kept, allow_pickle=False) as data:
        from_file = {k: data[k] for k in data.files if k.startswith(("policy/a_", "obs_rms/"))}
    # where the run's own policies file is gone (a fresh clone), the record's own copy of the
    # chosen policy gives the same file, and the video
    os.remove(cell["record"][:-len(".json")] + ".policies.npz")
    kept.unlink()
    again = subprocess.run([sys.executable, "-m", "reproduce.table1", *common, "--no-run",
                            *videos], cwd=ROOT, env={**env, "MUJOCO_GL": "egl"}, check=True,
                           capture_output=True, text=True, timeout=600)
    assert "table1: 1 chosen policies" in again.stdout
    with np.load(kept, allow_pickle=False) as data:
        assert all(np.array_equal(data[k], v) for k, v in from_file.items()) and from_file
        assert json.loads(str(data["cell"]))["ep_index"] == cell["ep_index"]
    if egl:
        assert "the policy the run chose, kept in its record" in again.stdout
        assert gif.stat().st_size > 1_000


@pytest.mark.skipif(ctypes.util.find_library("EGL") is None, reason="no EGL library here")
def test_snapshots_render_offscreen_with_egl(tmp_path):
    code = f"TMP = {str(tmp_path)!r}\n" + """
import os
os.environ["MUJOCO_GL"] = "egl"
import numpy as np
from pbmorl.core.moppo import MOPPO, MOPPOConfig
from reproduce.go2.go2_render import policy_frames
t = MOPPO("Go2-v0", np.array([[0.5, 0.5]]), MOPPOConfig(num_envs=1, num_steps=32,
          num_minibatches=1, torch_threads=1), seed=0)
frames, note = policy_frames(t.snapshot(0), (0.1, 0.2), width=64, height=48)
assert len(frames) == 2, note
assert frames[0].shape == (48, 64, 3) and frames[0].std() > 1.0, note
# the browser decision maker's rollout GIF works on the Go2 too
from pbmorl.interactive.render import render_rollout
out = render_rollout("Go2-v0", t.snapshot(0), os.path.join(TMP, "go2.gif"), width=64,
                     height=48, max_frames=10)
assert out["video"] == "go2.gif" and len(out["returns"]) == 2, out
print("ok")
"""
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0 and "ok" in done.stdout, done.stderr[-2000:]


def test_table5_prints_both_objective_vectors(tmp_path):
    exp = get_go2_experiment("table5")
    row = next(r for r in exp.rows if r.preference == "stationary")
    F = [0.1, -600.0, 70.0, 96.0, 99.0]
    ctx = _ctx("table5", {(row, 0): _result(F, 0.0, 12.0), (row, 1): _result(F, 0.0, 12.0)},
               tmp_path)
    table = summarise(ctx, per_seed(ctx))
    got = table[table.preference == "Stationary"].iloc[0]
    assert got.paper_objectives == "[0.10, 98.0, 98.8, 99.4, 99.9]"
    assert json.loads(got.objectives) == F
    assert "| [0.1, -600.0, 70.0, 96.0, 99.0] | [0.10, 98.0, 98.8, 99.4, 99.9] |" in to_markdown(
        ctx, table, [])


def test_rows_selects_by_algorithm_and_preference(tmp_path, capsys):
    from reproduce.go2.go2_tables import _selected, go2_table_main

    table1 = get_go2_experiment("table1")
    ppo = _selected(table1.rows, ["Scalarized-PPO"])
    assert len(ppo) == 10 and {r.algorithm for r in ppo} == {"Scalarized-PPO"}
    high = _selected(table1.rows, ["PBMORL:high"])
    assert [(r.algorithm, r.preference) for r in high] == [("PBMORL", "high")]
    assert len(_selected(table1.rows, ["PBMORL:high", "Scalarized-PPO"])) == 11
    assert _selected(table1.rows, None) == list(table1.rows)
    # the scalarised-PPO rows share algorithm and preference: only the label tells them apart
    label = "Scalarized PPO complex reward [0.7, 0.3]"
    one = _selected(table1.rows, [label])
    assert len(one) == 1 and one[0].config["reward"] == "complex"
    assert one[0].config["weights"] == [0.7, 0.3]
    assert len(_selected(table1.rows, [label, "PBMORL"])) == 4
    common = ["--budget", "smoke", "--runs", str(tmp_path / "runs"), "--out", str(tmp_path),
              "--no-run", "--no-progress"]
    with pytest.raises(SystemExit) as stop:  # a typo names the rows there are
        go2_table_main(table1, [*common, "--rows", "PBMORL:fast"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "PBMORL:high" in err and label in err
    assert go2_table_main(table1, [*common, "--rows", "PBMORL:high"]) == 0
    printed = capsys.readouterr().out
    assert "table1: 1 runs" in printed and "0 of 13 runs finished" in printed
    assert (tmp_path / "partial" / "table1.csv").exists()
    assert not (tmp_path / "table1.csv").exists()  # a row subset never writes the whole table
