"""The browser command refuses bad options in one line before it touches the session folder,
and its default session folder is outside the work tree and named (issue 35, items 2 and 6)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from pbmorl.interactive import app

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = {"moppo": {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 2,
                  "torch_threads": 1}, "n_queries": 4, "iterations_per_round": 1}


def _refused(capsys, argv: list[str]) -> str:
    """Run the command in-process; it must exit 2 with one line on stderr and print no URL."""
    assert app.main(argv) == 2
    out, err = capsys.readouterr()
    assert "open http" not in out and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


@pytest.mark.parametrize("config, words", [
    ("{moppo: 1}", ["--config", "not JSON", "double-quoted"]),
    ('{"moppo": 1}', ["field moppo", "JSON object of MOPPOConfig fields", "a number"]),
    ('{"moppo": {"num_envs": "2"}}', ["field moppo.num_envs", "an integer", "a string"]),
    ('{"n_queries": 4.5}', ["field n_queries", "an integer", "a number"]),
    ('{"consultation": "best"}', ["field consultation", '"ucb"', '"random"']),
    ('{"ep_prune": 1}', ["field ep_prune", "true or false"]),
    ("[1, 2]", ["--config must be a JSON object"]),
])
def test_bad_config_is_one_line_naming_the_field(tmp_path, capsys, config, words):
    session = tmp_path / "s"
    line = _refused(capsys, ["--task", "MMSD-v1", "--budget", "6720", "--config", config,
                             "--session", str(session)])
    for w in words:
        assert w in line, line
    assert not session.exists()


@pytest.mark.parametrize("budget, why", [
    (2000, ("smaller than one rollout",)),  # 6 tasks × 4 copies × 2,048 steps = 49,152
    (200000, ("leaves no round", "queries")),
])
def test_budget_pbmorl_cannot_spend_is_refused_before_anything_is_written(tmp_path, capsys,
                                                                         budget, why):
    session = tmp_path / "s"
    line = _refused(capsys, ["--task", "MO-Swimmer-v2", "--budget", str(budget),
                             "--session", str(session)])
    assert f"--budget {budget}" in line and any(w in line for w in why), line
    assert not session.exists()  # a new session: no folder, no run.json
    session.mkdir()
    (session / "notes.txt").write_text("mine")
    _refused(capsys, ["--task", "MO-Swimmer-v2", "--budget", str(budget),
                      "--session", str(session)])
    assert sorted(os.listdir(session)) == ["notes.txt"]  # an existing folder stays as it was


def test_a_refused_start_does_not_block_the_session(tmp_path, capsys):
    """After a refused budget, the same --session starts with a budget that works."""
    session = tmp_path / "s"
    _refused(capsys, ["--task", "MMSD-v1", "--budget", "700", "--config", json.dumps(TINY),
                      "--session", str(session)])
    proc = subprocess.run(
        [sys.executable, "-m", "pbmorl.interactive", "--task", "MMSD-v1", "--budget", "6720",
         "--config", json.dumps(TINY), "--session", str(session), "--quiet", "--console"],
        cwd=tmp_path, input="", text=True, capture_output=True, timeout=300,
        env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "was started with" not in proc.stderr
    assert json.load(open(session / "run.json"))["budget"] == 6720


def test_default_session_folder_is_outside_the_work_tree_and_named(tmp_path):
    data = tmp_path / "data"
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    proc = subprocess.run(
        [sys.executable, "-m", "pbmorl.interactive", "--task", "MMSD-v1", "--budget", "6720",
         "--config", json.dumps(TINY), "--quiet", "--console"],
        cwd=cwd, input="", text=True, capture_output=True, timeout=300,
        env={**os.environ, "OMP_NUM_THREADS": "1", "XDG_DATA_HOME": str(data)})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    expected = data / "pbmorl-suite" / "sessions" / "default"
    assert (expected / "run.json").exists()
    assert os.listdir(cwd) == []  # nothing in the working directory
    assert str(expected) in proc.stdout.splitlines()[0]  # the folder is named on stdout
    assert not os.path.exists(os.path.join(ROOT, "pbmorl-session"))
