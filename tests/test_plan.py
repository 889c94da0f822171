"""``--plan`` (reproduce.grid.plan, issue 21 item 5): its counts against an independent count of the
grid, the longest-first schedule against a hand-worked example, and the CLI's behaviour (exit 0,
no records written, a bad ``--cores`` refused)."""

from __future__ import annotations

import io
from contextlib import redirect_stderr

import pytest

import envs
from pbmorl.core.weights import das_dennis
from reproduce import table6, table7
from reproduce.grid import plan as plan_mod
from reproduce.grid import plan_estimate as estimate_mod
from reproduce.grid import plan_history, plan_text
from reproduce.grid.budgets import get_budget
from reproduce.grid.plan import (
    PlannedRun,
    Probe,
    Speed,
    SpeedCheck,
    column_costs,
    plan_runs,
    schedule,
)


def _items(exp, budget):
    smoke = get_budget("smoke").with_protocol(budget.protocol)
    return [(c.label, exp.spec(t, c, p, s, budget), exp.spec(t, c, p, 0, smoke))
            for t, c in exp.cells() for p in exp.preferences(t) for s in range(budget.seeds)]


def _k(task: str) -> int:  # Das–Dennis with H = 5: 6 weights for m = 2, 21 for m = 3
    return len(das_dennis(envs.task_spec(task).n_obj, 5))


@pytest.mark.parametrize("protocol", ["paper", "equal-compute"])
def test_run_count_and_env_steps_match_an_independent_count(protocol, tmp_path):
    budget = get_budget("small").with_protocol(protocol)
    exp = table7.EXPERIMENT
    runs = plan_runs(_items(exp, budget), str(tmp_path))
    costs = {c.label: c for c in column_costs(runs)}
    seeds = budget.seeds
    # PBMORL: every preference of every task; a-posteriori peers once per task and seed
    pb_tasks = exp.tasks
    assert costs["PBMORL"].runs == sum(envs.task_spec(t).n_obj for t in pb_tasks) * seeds
    expected = sum(envs.task_spec(t).n_obj * seeds * budget.steps(t)
                   * (_k(t) if protocol == "paper" else 1) for t in pb_tasks)
    assert costs["PBMORL"].env_steps == expected
    mujoco = [t for t in exp.tasks if envs.task_spec(t).kind == "mujoco"]
    assert costs["RA"].runs == len(mujoco) * seeds
    assert costs["RA"].env_steps == sum(seeds * budget.steps(t) * (_k(t) if protocol == "paper"
                                                                   else 1) for t in mujoco)
    assert costs["MOIA"].runs == seeds  # MMSD only
    assert len(runs) == sum(c.runs for c in costs.values())
    assert all(c.done == 0 and c.pending_env_steps == c.env_steps for c in costs.values())


def test_present_records_count_as_done(tmp_path):
    budget = get_budget("smoke")
    runs = plan_runs(_items(table6.EXPERIMENT, budget), str(tmp_path))
    path = tmp_path / runs[0].spec.record_path(str(tmp_path)).removeprefix(str(tmp_path) + "/")
    path.parent.mkdir(parents=True)
    path.write_text("{}")
    again = plan_runs(_items(table6.EXPERIMENT, budget), str(tmp_path))
    assert [r.done for r in again] == [True] + [False] * (len(again) - 1)
    first = column_costs(again)[0]
    assert first.done == 1
    assert first.pending_env_steps == first.env_steps - runs[0].spec.total_env_steps


def test_longest_first_schedule_by_hand():
    # jobs 7, 5, 4, 3, 3, 2 on 2 workers, longest first, each to the worker free first:
    # 7 → w0 (7); 5 → w1 (5); 4 → w1 (9); 3 → w0 (10); 3 → w1 (12); 2 → w0 (12): makespan 12
    makespan, jobs = schedule([3, 7, 2, 5, 4, 3], 2)
    assert makespan == 12
    assert jobs == [[1, 0, 2], [3, 4, 5]]
    assert schedule([3, 7, 2], 64)[0] == 7  # more cores than runs: the longest run
    assert schedule([], 4)[0] == 0
    with pytest.raises(ValueError, match="cores must be >= 1"):
        schedule([1.0], 0)


def _speed(task: str, K: int, train_rate: float, eval_rate: float, per: float,
           full_per: float) -> Speed:
    return Speed(task, K, 100 / train_rate, 100, 100 * per / eval_rate, int(100 * per),
                 int(100 * full_per))


def test_estimate_scales_with_measured_speeds(tmp_path):
    """A run is its probe's factor × (train / train rate + eval / eval rate) on its task, eval
    moved by MOPPO's; ``full_eval`` takes the evaluation at the horizon."""
    budget = get_budget("small")
    items = [i for i in _items(table6.EXPERIMENT, budget)
             if i[1].algorithm == "MOMPO" and i[1].task_id in ("MO-Swimmer-v2", "MO-Ant-v2")]
    runs = plan_runs(items, str(tmp_path))
    swim = next(r for r in runs if r.spec.task_id == "MO-Swimmer-v2")
    ant = next(r for r in runs if r.spec.task_id == "MO-Ant-v2")
    check = SpeedCheck()
    for r in runs + [PlannedRun(r.label, r.probe, r.probe) for r in runs]:
        key = plan_mod.speed_key(r.spec, runs)
        check.speeds[key] = (_speed(r.spec.task_id, key[2], 1000.0, 500.0, 1.0, 1.0)
                             if r.spec.task_id == "MO-Swimmer-v2"
                             else _speed(r.spec.task_id, key[2], 250.0, 125.0, 3.0, 6.0))
    # the probe (on Swimmer) took twice MOPPO's time and evaluated twice MOPPO's share
    probe_s = 2 * (1000 / 1000.0 + 2000 / 500.0)
    check.probes[("MOMPO", "mujoco")] = Probe(swim.probe, probe_s, 1000, 2000)
    train = swim.spec.total_env_steps
    assert estimate_mod.estimate_s(swim, check, runs) == pytest.approx(
        2 * (train / 1000 + 2 * train / 500))
    assert estimate_mod.estimate_s(swim, check, runs, full_eval=True) == pytest.approx(
        2 * (train / 1000 + 2 * train / 500))
    assert estimate_mod.estimate_s(ant, check, runs) == pytest.approx(
        2 * (train / 250 + train * 2 * 3 / 125))
    assert estimate_mod.estimate_s(ant, check, runs, full_eval=True) == pytest.approx(
        2 * (train / 250 + train * 2 * 6 / 125))
    assert estimate_mod.estimate_s(PlannedRun(swim.label, swim.spec, swim.probe, True), check,
                               runs) == 0.0


def test_a_population_is_measured_with_its_own_k(tmp_path):
    """PBMORL's runs are timed against MOPPO with K = 6 slots (Das–Dennis, m = 2), a
    one-policy peer's against one slot; the factor compares a probe with MOPPO of its K."""
    budget = get_budget("small")
    items = [i for i in _items(table6.EXPERIMENT, budget)
             if i[1].task_id == "MO-Swimmer-v2" and i[1].algorithm in ("PBMORL", "MOMPO")]
    runs = plan_runs(items, str(tmp_path))
    ks = {r.spec.algorithm: plan_mod.speed_key(r.spec, runs)[2] for r in runs}
    assert ks == {"PBMORL": 6, "MOMPO": 1}
    pb = next(r for r in runs if r.spec.algorithm == "PBMORL")
    check = SpeedCheck()
    check.speeds[plan_mod.speed_key(pb.probe, runs)] = _speed("MO-Swimmer-v2", 6, 600.0, 300.0,
                                                         0.5, 0.5)
    check.probes[("PBMORL", "mujoco")] = Probe(pb.probe, 3 * (600 / 600 + 300 / 300), 600, 300)
    factor, share = estimate_mod.factor(check.probes[("PBMORL", "mujoco")], check, runs)
    assert factor == pytest.approx(3.0) and share == pytest.approx(1.0)


def test_a_speed_without_measured_evaluation_uses_the_training_rate():
    speed = Speed("MO-Swimmer-v2", 1, 1.0, 1000, 0.0, 0, 500)
    assert speed.eval_rate == 1000.0
    assert speed.seconds(1000, 500) == pytest.approx(1.5)


def test_a_measured_speed_counts_full_length_evaluation():
    speed = plan_mod.moppo_speed("MO-Swimmer-v2", {"num_envs": 2, "num_steps": 64,
                                                   "torch_threads": 1}, K=3)
    horizon = envs.task_spec("MO-Swimmer-v2").horizon
    assert speed.K == 3 and speed.train_steps == 3 * 2 * 64
    assert speed.full_eval_steps == 3 * horizon  # 1 test episode a slot, never terminated
    assert speed.eval_steps == speed.full_eval_steps  # Swimmer never ends an episode early
    assert speed.train_rate > 0 and speed.eval_rate > 0


def test_plan_exits_zero_and_writes_nothing(tmp_path, capsys, monkeypatch):
    def no_training(*_a, **_k):
        raise AssertionError("--plan trained a grid")

    monkeypatch.setattr("reproduce.grid.cli.run_or_load", no_training)
    runs, out = tmp_path / "runs", tmp_path / "out"
    code = table6.main(["--budget", "smoke", "--only", "MMSD-v1", "--plan", "--cores", "4",
                        "--runs", str(runs), "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "table6 plan: 15 runs, 0 done" in printed
    assert "estimated wall time on this machine" in printed
    assert "estimated wall time on a 4-core Ray cluster" in printed
    assert not runs.exists() and not out.exists()


@pytest.mark.parametrize(("argv", "message"), [
    (["--plan", "--cores", "0"], "--cores must be >= 1 (the Ray cluster's cores), got 0"),
    (["--cores", "8"], "--cores goes with --plan"),
])
def test_bad_cores_is_refused(argv, message):
    with pytest.raises(SystemExit) as exit_info, redirect_stderr(io.StringIO()) as err:
        table6.main(["--budget", "smoke", *argv])
    assert exit_info.value.code == 2
    assert message in err.getvalue()


def test_the_plan_benchmark_refuses_a_module_without_a_grid():
    from reproduce.bench.bench_plan import bench_plan

    with pytest.raises(ValueError, match="not a grid module; choose from"):
        bench_plan("table1", "smoke", 2)  # the Go2 tables have their own driver


def test_the_speed_check_runs_on_one_core_and_gives_the_cpus_back():
    from envs.batched import default_threads

    before = default_threads()
    with plan_mod.one_core():
        assert default_threads() == 1  # physics threads follow the usable CPUs
    assert default_threads() == before


def test_every_algorithm_is_probed_even_when_the_time_box_is_spent(tmp_path):
    items = [i for i in _items(table6.EXPERIMENT, get_budget("smoke"))
             if i[1].task_id == "MO-Swimmer-v2" and i[1].seed == 0]
    runs = plan_runs(items, str(tmp_path))
    check = plan_mod.speed_check(runs, seconds=0.0)
    assert {a for a, _ in check.probes} == {r.spec.algorithm for r in runs}


def _swimmer_mompo(tmp_path):
    budget = get_budget("small")
    items = [i for i in _items(table6.EXPERIMENT, budget)
             if i[1].algorithm == "MOMPO" and i[1].task_id == "MO-Swimmer-v2"]
    runs = plan_runs(items, str(tmp_path))
    check = SpeedCheck()
    for r in runs + [PlannedRun(r.label, r.probe, r.probe) for r in runs]:
        key = plan_mod.speed_key(r.spec, runs)
        check.speeds[key] = _speed(r.spec.task_id, key[2], 1000.0, 500.0, 1.0, 1.0)
    return runs, check


def test_each_speed_line_says_whose_settings_it_measured(tmp_path):
    """The run's settings and the smoke probe's are two MOPPO lines with the same task and K:
    each says which it is and its settings (issue 35: two lines nothing told apart)."""
    runs, check = _swimmer_mompo(tmp_path)
    text = plan_text.format_plan("table6", runs, check, workers=2)
    lines = [ln for ln in text.splitlines() if ln.startswith("  MOPPO MO-Swimmer-v2, K = 1")]
    run_moppo = runs[0].spec.config["moppo"]
    probe_moppo = runs[0].probe.config["moppo"]
    assert run_moppo != probe_moppo and len(lines) == 2
    assert sum("(the grid's runs: " in ln for ln in lines) == 1
    assert sum("(the smoke probes: " in ln for ln in lines) == 1
    grid_line = next(ln for ln in lines if "the grid's runs" in ln)
    assert f"num_steps={run_moppo['num_steps']}" in grid_line


def test_runs_left_are_listed_longest_first_grouped_by_estimate(tmp_path):
    runs, _ = _swimmer_mompo(tmp_path)  # MOMPO on Swimmer: f1 and f2, seeds 0..4
    runs[0] = PlannedRun(runs[0].label, runs[0].spec, runs[0].probe, done=True)
    low = [3600.0 if r.spec.preference == "f2" else 60.0 for r in runs]
    high = [7200.0 if r.spec.preference == "f2" else 90.0 for r in runs]
    lines = plan_text.per_run_lines(runs, low, high)
    f1_seeds = sorted(r.spec.seed for r in runs if r.spec.preference == "f1" and not r.done)
    f2_seeds = sorted(r.spec.seed for r in runs if r.spec.preference == "f2" and not r.done)
    assert lines[1] == (f"  MOMPO MO-Swimmer-v2 f2 seeds {','.join(map(str, f2_seeds))} "
                        f"({len(f2_seeds)} runs): 1:00:00 – 2:00:00 each")
    assert lines[2] == (f"  MOMPO MO-Swimmer-v2 f1 seeds {','.join(map(str, f1_seeds))} "
                        f"({len(f1_seeds)} runs): 0:01:00 – 0:01:30 each")
    assert len(lines) == 3
    done = [PlannedRun(r.label, r.spec, r.probe, done=True) for r in runs]
    assert plan_text.per_run_lines(done, low, high) == ["no run left to train"]


ZEN4 = ("AuthenticAMD", "25", "17")


def _record(tmp_path, spec, wall, cpu=ZEN4, status="ok"):
    import json
    import os

    path = spec.record_path(str(tmp_path))
    os.makedirs(os.path.dirname(path), exist_ok=True)
    machine = {"vendor_id": cpu[0], "cpu family": cpu[1], "model": cpu[2]}
    with open(path, "w") as fh:
        json.dump({"status": status, "wall_time_s": wall, "extra": {"machine": machine}}, fh)


def test_other_seeds_records_on_this_cpu_set_the_estimate(tmp_path):
    """A pending run whose other seeds finished on this CPU is estimated from their wall times
    (shortest – longest); records of another CPU, unfinished ones and the run's own seed do
    not count, and a run without such siblings keeps the speed-check estimate."""
    import dataclasses

    runs, check = _swimmer_mompo(tmp_path)
    f1 = sorted((r for r in runs if r.spec.preference == "f1"), key=lambda r: r.spec.seed)
    _record(tmp_path, f1[0].spec, 1200.0)
    _record(tmp_path, f1[1].spec, 1500.0)
    _record(tmp_path, f1[2].spec, 100.0, cpu=("AuthenticAMD", "25", "1"))  # Zen 3: ignored
    _record(tmp_path, f1[3].spec, 50.0, status="interrupted")  # ignored
    runs = plan_runs([(r.label, r.spec, r.probe) for r in runs], str(tmp_path))
    history = plan_history.record_history(runs, str(tmp_path), cpu=ZEN4)
    pending = [r for r in runs if not r.done]
    f1_left = [r for r in pending if r.spec.preference == "f1"]
    assert {history[r.spec] for r in f1_left} == {(1200.0, 1500.0)}
    assert not any(r.spec.preference == "f2" for r in pending if r.spec in history)
    check.history = history
    seed4 = next(r for r in f1_left if r.spec.seed == 4)
    assert estimate_mod.estimate_s(seed4, check, runs) == 1200.0
    assert estimate_mod.estimate_s(seed4, check, runs, full_eval=True) == 1500.0
    f2 = next(r for r in pending if r.spec.preference == "f2")
    before = estimate_mod.estimate_s(f2, dataclasses.replace(check, history={}), runs)
    assert estimate_mod.estimate_s(f2, check, runs) == before > 0
    # a whole-machine check does not take one-core wall times
    whole = dataclasses.replace(check, whole_machine=True)
    assert estimate_mod.estimate_s(seed4, whole, runs) != 1200.0
    assert plan_history.record_history(runs, str(tmp_path), cpu=("", "", "")) == {}
    lines = plan_text.per_run_lines(runs, [estimate_mod.estimate_s(r, check, runs) for r in runs],
                                    [estimate_mod.estimate_s(r, check, runs, True) for r in runs],
                                    notes={r.spec: estimate_mod.estimate_note(r, check, runs)
                                           for r in runs})
    assert any(ln.endswith("0:20:00 – 0:25:00 each (measured: the wall times of 2 other "
                           "seeds' records on this CPU)") for ln in lines)


def test_a_columns_finished_runs_calibrate_its_speed_check_estimate(tmp_path):
    """A run without siblings of its own is the speed check's estimate times the median of
    measured ÷ estimated over the plan's finished runs of its algorithm and budget on this CPU:
    its task's where any, else its other tasks'; another algorithm's runs never calibrate it."""
    import dataclasses

    budget = get_budget("small")
    items = [i for i in _items(table6.EXPERIMENT, budget)
             if i[1].algorithm in ("MOMPO", "MORAL") and i[1].seed < 2
             and i[1].task_id in ("MO-Swimmer-v2", "MO-Ant-v2")]
    runs = plan_runs(items, str(tmp_path))
    check = SpeedCheck()
    for r in runs + [PlannedRun(r.label, r.probe, r.probe) for r in runs]:
        key = plan_mod.speed_key(r.spec, runs)
        check.speeds[key] = _speed(r.spec.task_id, key[2], 1000.0, 500.0, 1.0, 1.0)
    for r in runs:  # factor 1 and MOPPO's evaluation share: the estimate is MOPPO's own time
        check.probes[(r.spec.algorithm, "mujoco")] = Probe(r.probe, 1.0 / 1000 + 1.0 / 500, 1, 1)

    def run(algorithm, task, pref, seed):
        return next(r for r in runs if (r.spec.algorithm, r.spec.task_id, r.spec.preference,
                                        r.spec.seed) == (algorithm, task, pref, seed))

    def raw(r):
        return r.spec.total_env_steps / 1000 + r.spec.total_env_steps / 500

    swim_done, ant_done = run("MOMPO", "MO-Swimmer-v2", "f1", 0), run("MOMPO", "MO-Ant-v2", "f1", 0)
    assert estimate_mod.estimate_s(swim_done, check, runs) == pytest.approx(raw(swim_done))
    finished = {swim_done.spec, ant_done.spec}
    done = [dataclasses.replace(r, done=True) if r.spec in finished else r for r in runs]
    # on this CPU MOMPO took 0.5 × its estimate on the Swimmer and 0.8 × on the Ant
    check.measured = {swim_done.spec: 0.5 * raw(swim_done), ant_done.spec: 0.8 * raw(ant_done)}
    swim_f2 = run("MOMPO", "MO-Swimmer-v2", "f2", 0)
    assert estimate_mod.calibration(swim_f2.spec, check, done) == (pytest.approx(0.5), 1)
    assert estimate_mod.estimate_s(swim_f2, check, done) == pytest.approx(0.5 * raw(swim_f2))
    assert "×0.50, as 1 finished run of this column, task and budget" in (
        estimate_mod.estimate_note(swim_f2, check, done))
    ant_f2 = run("MOMPO", "MO-Ant-v2", "f2", 1)
    assert estimate_mod.calibration(ant_f2.spec, check, done) == (pytest.approx(0.8), 1)
    # without a finished run of its task, the column's other tasks calibrate it
    only_swim = dataclasses.replace(check, measured={swim_done.spec: 0.5 * raw(swim_done)})
    assert estimate_mod.calibration(ant_f2.spec, only_swim, done) == (pytest.approx(0.5), 1)
    assert "×0.50, as 1 finished run of this column and budget on this CPU" in (
        estimate_mod.estimate_note(ant_f2, only_swim, done))
    # another column's finished runs do not calibrate (MORAL keeps the speed check's estimate)
    moral = run("MORAL", "MO-Swimmer-v2", "f1", 0)
    assert estimate_mod.calibration(moral.spec, check, done) is None
    assert estimate_mod.estimate_s(moral, check, done) == pytest.approx(raw(moral))
    assert estimate_mod.estimate_note(moral, check, done) == ""
    # its own siblings win over the calibration, and a whole-machine check takes none
    swim_s1 = run("MOMPO", "MO-Swimmer-v2", "f1", 1)
    check.history = {swim_s1.spec: (100.0,)}
    assert estimate_mod.estimate_s(swim_s1, check, done) == 100.0
    assert "1 other seed's record" in estimate_mod.estimate_note(swim_s1, check, done)
    assert estimate_mod.calibration(swim_f2.spec, dataclasses.replace(check, whole_machine=True),
                                    done) is None
