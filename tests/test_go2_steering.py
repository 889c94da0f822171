"""The Go2 steering report (reproduce.go2.go2_steering): per PBMORL run, which evaluated policies
walk, at which weight, and what translation gave the slots, on records built by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pbmorl.core.interface import Budget, EvaluatedPoint, RunResult
from reproduce.go2 import go2_steering
from reproduce.go2.go2_experiments import Go2Row, get_go2_experiment
from reproduce.go2.go2_tables import Go2Context
from reproduce.grid.budgets import get_budget

K = 2


def _pbmorl(evals: list[tuple[int, int, float, float, float]], predictions: list[dict],
            ep: list[tuple[float, float]]) -> RunResult:
    """A 2-slot record from (iteration, slot, weight on f1, speed m/s, survived) evaluations;
    each iteration trains 100 env steps per slot (200 in the record's count)."""
    points = [EvaluatedPoint((1.0, 2.0), (w, 1 - w), 200 * (it + 1), it, slot,
                             {"speed": v, "torque": 10.0, "survived": alive})
              for it, slot, w, v, alive in evals]
    extra = {"seeding_iterations": 1, "predictions": predictions,
             "ep_measures": [{"speed": v, "torque": 9.0, "survived": a} for v, a in ep],
             "chosen": {"measures": {"speed": ep[0][0], "torque": 9.0, "survived": ep[0][1]}}}
    return RunResult("PBMORL", "Go2-v0", 0, Budget(1000), {}, np.zeros((len(ep), 2)),
                     np.zeros((len(ep), 2)), points, extra=extra)


def _ctx(tmp_path, result: RunResult) -> Go2Context:
    row = Go2Row("PBMORL", "PBMORL", preference="high")
    ppo = Go2Row("Scalarized PPO basic reward [0.9, 0.1]", "Scalarized-PPO")
    other = RunResult("Scalarized-PPO", "Go2-v0", 0, Budget(1000), {}, np.zeros((1, 2)),
                      np.zeros((1, 2)), [])
    return Go2Context(get_go2_experiment("table1"), get_budget("smoke"), [0],
                      {(row, 0): result, (ppo, 0): other}, str(tmp_path), "cmd", 2)


def _tasks(*pairs: tuple[str, float]) -> dict:
    return {"round": 0, "tasks": [{"kind": k, "weight": [w, 1 - w]} for k, w in pairs]}


EVALS = [(0, 0, 0.9, 0.2, 1.0), (0, 1, 0.1, 0.0, 1.0),   # seeding's last iteration
         (1, 0, 0.8, 1.2, 0.8),                          # fast, but falls: no walk
         (1, 1, 0.3, 1.0, 1.0),                          # exactly the target, survives: walks
         (2, 0, 0.6, 1.5, 1.0), (2, 1, 0.2, 0.1, 1.0)]


def test_walking_needs_the_speed_and_every_episode_surviving(tmp_path):
    ctx = _ctx(tmp_path, _pbmorl(EVALS, [_tasks(("exploit", 0.8), ("explore", 0.4))],
                                 [(1.5, 1.0), (0.1, 1.0)]))
    frame = go2_steering.steering_frame(ctx)
    assert len(frame) == len(EVALS)  # the scalarised-PPO run is not PBMORL's
    assert frame.walks.tolist() == [False, False, False, True, True, False]
    assert frame.env_steps.tolist() == [100, 100, 200, 200, 300, 300]  # per policy: record / K
    assert set(frame.row) == {"PBMORL (High speed)"}


def test_summary_counts_walks_weights_and_the_ep(tmp_path):
    preds = [_tasks(("exploit", 0.8), ("explore", 0.4)),
             _tasks(("exploit", 0.2), ("exploit", 0.6), ("explore", 1.0))]
    ctx = _ctx(tmp_path, _pbmorl(EVALS, preds, [(1.5, 1.0), (0.1, 1.0)]))
    text = go2_steering.steering_summary(ctx, go2_steering.steering_frame(ctx))
    assert "Chosen policy: 1.500 m/s, 9.00 N·m, survived 1.000: **walks**" in text
    assert "Fastest of 6 evaluated policies: 1.500 m/s" in text and "weight on f1 0.600" in text
    assert "Walking evaluations: 2 of 6, the first at 200 env steps" in text
    assert "weights on f1 0.300–0.600" in text
    # from the end of seeding (iteration 0) on: every evaluation; mean of the six weights
    assert f"{np.mean([e[2] for e in EVALS]):.3f}" in text
    assert "EP: 2 policies, speeds 0.100 to 1.500 m/s, 1 walking" in text
    # all five tasks' weights; the last translation's exploitation mean (0.2 + 0.6) / 2
    assert f"mean weight on f1 over all their tasks {np.mean([.8, .4, .2, .6, 1.0]):.3f}" in text
    assert "exploitation 0.400 (2), exploration 1.000 (1)" in text


def test_a_run_that_never_walks_says_so_and_the_files_are_written(tmp_path):
    slow = [(it, s, 0.5, 0.05, 1.0) for it in range(3) for s in range(K)]
    ctx = _ctx(tmp_path, _pbmorl(slow, [], [(0.05, 1.0)]))
    paths = go2_steering.write_steering(ctx)
    assert [p.rsplit(".", 1)[1] for p in paths] == ["csv", "md", "png", "pdf"]
    text = open(paths[1]).read()
    assert "**does not walk**" in text and "Walking evaluations: 0 of 6." in text
    assert "no translation (no query was asked)" in text
    assert len(pd.read_csv(paths[0])) == 6


def test_no_pbmorl_run_writes_nothing(tmp_path):
    ppo = Go2Row("Scalarized PPO basic reward [0.9, 0.1]", "Scalarized-PPO")
    run = RunResult("Scalarized-PPO", "Go2-v0", 0, Budget(1000), {}, np.zeros((1, 2)),
                    np.zeros((1, 2)), [])
    ctx = Go2Context(get_go2_experiment("table1"), get_budget("smoke"), [0], {(ppo, 0): run},
                     str(tmp_path), "cmd", 1)
    assert go2_steering.write_steering(ctx) == []
    assert not list(tmp_path.iterdir())
