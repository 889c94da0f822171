"""A run on the whole machine gives the record of a run on one core.

``--whole-machine`` trains one run at a time in the grid's process with its physics on every
usable CPU and MOPPO's PPO update as two groups of slots in two threads
(:mod:`pbmorl.core.moppo.execution`). Both are meant not to change a number; here whole runs of
the population methods (the ones whose update has slots to split) are compared field by field
with the same runs on one core, and the options' guards are checked.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from envs.batched import default_threads
from pbmorl.core.moppo import MOPPO, MOPPOConfig
from pbmorl.core.moppo.execution import update_threads, updating_in_threads
from reproduce.grid import cli
from reproduce.grid.budgets import get_budget
from reproduce.grid.experiments import get_experiment
from reproduce.grid.plan import SpeedCheck
from reproduce.grid.plan_text import per_run_lines
from reproduce.grid.runner import execute, run_grid
from tests.test_records_unchanged import _strip  # records without timings and machine


def _spec(table: str, label: str):
    exp = get_experiment(table)
    column = next(c for c in exp.columns if c.label == label)
    return exp.spec("MO-Swimmer-v2", column, exp.preferences("MO-Swimmer-v2")[0], 0,
                    get_budget("smoke"))


@pytest.mark.skipif(default_threads() < 2, reason="needs two usable CPUs")
@pytest.mark.parametrize("table,label", [
    ("table6", "PBMORL"), pytest.param("table6", "META-MORL", marks=pytest.mark.slow),
    pytest.param("table7", "PGMORL", marks=pytest.mark.slow),
    pytest.param("table7", "RA", marks=pytest.mark.slow)])
def test_a_whole_machine_run_gives_the_one_core_record(table, label):
    spec = _spec(table, label)
    one = execute(spec)
    whole = execute(spec, whole_machine=True)
    assert one.extra["machine"]["threads"]["update"] == 1
    assert whole.extra["machine"]["threads"] == {"physics": default_threads(), "update": 2}
    a, b = _strip(json.loads(one.to_json())), _strip(json.loads(whole.to_json()))
    for key in sorted(set(a) | set(b)):
        assert a.get(key) == b.get(key), f"{spec.label()}: field {key!r} differs"


def test_trainers_take_the_process_setting_and_it_is_restored():
    w = np.array([[1.0, 0.0], [0.0, 1.0]])
    cfg = MOPPOConfig(num_steps=8, num_envs=1, num_minibatches=2)
    assert update_threads() == 1
    with updating_in_threads(2):
        assert MOPPO("MO-Swimmer-v2", w, cfg).update_threads == 2
    assert update_threads() == 1 and MOPPO("MO-Swimmer-v2", w, cfg).update_threads == 1
    with pytest.raises(ValueError, match="1 or 2"):
        with updating_in_threads(3):
            pass


def test_a_whole_machine_grid_refuses_a_pool_or_ray(tmp_path):
    spec = _spec("table6", "MOMPO")
    for kwargs in ({"workers": 2}, {"executor": "ray"}):
        with pytest.raises(ValueError, match="one run at a time"):
            run_grid([spec], tmp_path, whole_machine=True, progress=False, **kwargs)
    assert not any(tmp_path.iterdir())  # refused before any work


@pytest.mark.parametrize("extra", [["--workers", "2"], ["--executor", "ray"]])
def test_the_command_line_refuses_whole_machine_with_workers_or_ray(extra, capsys):
    with pytest.raises(SystemExit):
        cli.parse(get_experiment("table6"), ["--whole-machine", *extra], "Table 6")
    assert "--whole-machine runs one run at a time" in capsys.readouterr().err


def test_the_plan_says_where_it_measured():
    assert SpeedCheck(whole_machine=True).where.startswith("on the whole machine")
    assert SpeedCheck().where == "on one core of this machine"
    assert per_run_lines([], [], [], whole_machine=True) == ["no run left to train"]
