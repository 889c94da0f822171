"""pytest-benchmark cases for the simulators (``pytest tests/test_benchmarks.py
--benchmark-enable``); with the default ``--benchmark-disable`` each runs once as a test.

Also checks that ``python -m reproduce.benchmark envs`` prints well-formed JSON lines.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from envs import make_batched
from reproduce.bench import benchmark


@pytest.mark.parametrize("task", ["MO-HalfCheetah-v2", "MO-Humanoid-v2", "MMSD-v1", "Go2-v0"])
def test_batched_step_speed(benchmark, task):
    env = make_batched(task, 16, seed=0)
    env.reset()
    actions = np.random.default_rng(0).uniform(-0.4, 0.4, size=(16, env.act_dim))
    result = benchmark(env.step, actions)
    assert result.obs.shape == (16, env.obs_dim)


def test_benchmark_cli_prints_json_lines(capsys, tmp_path):
    out = tmp_path / "envs.jsonl"
    code = benchmark.main(["envs", "--tasks", "MO-Swimmer-v2", "MMSD-v1", "--num-envs", "4",
                           "--steps", "5", "--repeats", "1", "--output", str(out)])
    assert code == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2 and out.read_text().strip().splitlines() == lines
    swim, mmsd = (json.loads(x) for x in lines)
    assert swim["task"] == "MO-Swimmer-v2" and swim["env_steps_per_s"] > 0
    assert swim["ratio"] == pytest.approx(
        swim["env_steps_per_s"] / swim["physics_limit_steps_per_s"], rel=1e-2)
    assert mmsd["physics_limit_steps_per_s"] is None
    assert "reproduce.benchmark envs" in swim["command"]


def test_benchmark_cli_rejects_unknown_task():
    with pytest.raises(Exception, match="unknown task id"):
        benchmark.main(["envs", "--tasks", "MO-Nope-v0"])


def test_preference_gp_fit_predict_speed(benchmark):
    from pbmorl.preference.gp import PreferenceGP
    from reproduce.bench.bench_gp import problem

    X, C, Xq = problem()

    def fit_predict():
        return PreferenceGP(normalize=False).fit(X, C).predict(Xq)

    mean, var = benchmark(fit_predict)
    assert mean.shape == (200,) and (var >= 0).all()


def test_moppo_benchmark_rows_have_ratios_and_profiles(capsys):
    code = benchmark.main(["moppo", "--tasks", "MO-Swimmer-v2", "--iterations", "1",
                           "--repeats", "1", "--num-steps", "32", "--no-sb3"])
    assert code == 0
    rows = [json.loads(x) for x in capsys.readouterr().out.strip().splitlines()]
    assert [r["label"] for r in rows] == ["6 tasks", "1 task", "1 task x 5 seeds batched"]
    assert [r["copies"] for r in rows] == [24, 4, 20]
    for r in rows:
        assert {"task", "env_steps_per_s", "peak_rss_mb", "label"} <= set(r)
        assert r["ratio"] == pytest.approx(  # one repeat: the ratio of the two, rounded
            r["env_steps_per_s"] / r["physics_limit_steps_per_s"], rel=1e-2, abs=6e-4)
        assert sum(r["profile"].values()) == pytest.approx(1.0, abs=0.01)
        assert r["profile"]["physics"] > 0 and r["profile"]["update"] > 0
