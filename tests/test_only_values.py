"""Every ``--only`` value a table or figure module offers works (issue 19, item 8).

Each module of ``reproduce.all`` is asked which tasks ``--only`` accepts (the argparse error for
an unknown one names them), then run with each of them: on an empty record folder with
``--no-run`` (nothing to tabulate) and on synthetic records (the runner replaced, nothing
trains). It must write its outputs, or, for a Go2 module whose task is not listed, say it skipped.
A value a module does not offer is an argparse error naming the ones it does (``fig3`` draws four
tasks of Table 6's grid and used to crash with "cannot write empty image" on the others).
"""

from __future__ import annotations

import importlib
import io
import re
from contextlib import redirect_stderr

import numpy as np
import pytest
from matplotlib.figure import Figure

import envs
import reproduce.go2.go2_tables as go2_tables
import reproduce.grid.cli as cli
from pbmorl.core.interface import EvaluatedPoint, RunResult
from reproduce.all import MODULES

GO2 = ("table1", "table5", "table13", "table14", "table15", "fig2", "fig9")
GO2_TASK = {"table5": "Go2-5obj-v0"}  # the others are on Go2-v0
FIG3_TASKS = ["MO-Hopper-v2", "MO-Humanoid-v2", "MO-Walker2d-v2", "MMSD-v1"]


def _main(name: str, argv: list[str]) -> int:
    return importlib.import_module(f"reproduce.{name}").main(argv)


_OFFERED: dict[str, list[str]] = {}


def offered(name: str) -> list[str]:
    """The tasks ``--only`` of ``reproduce.<name>`` accepts, as its own error message lists them."""
    if name not in _OFFERED:
        with pytest.raises(SystemExit) as exit_info, redirect_stderr(io.StringIO()) as err:
            _main(name, ["--budget", "smoke", "--no-run", "--only", "NOT-A-TASK"])
        assert exit_info.value.code == 2
        text = err.getvalue().strip()
        match = re.search(r"unknown task\(s\).*NOT-A-TASK; choose from (.+)$", text)
        assert match, text
        _OFFERED[name] = match.group(1).split(", ")
    return _OFFERED[name]


def _fake(spec) -> RunResult:
    """A finished run of ``spec`` with a small EP, points and the Go2's chosen policy."""
    m = envs.task_spec(spec.task_id).n_obj
    rng = np.random.default_rng(spec.seed)
    F, W = rng.uniform(0, 100, size=(4, m)), rng.dirichlet(np.ones(m), size=4)
    points = [EvaluatedPoint(tuple(F[i]), tuple(W[i]), 100 * (i + 1), i // 2, i % 2)
              for i in range(4)]
    measures = {"speed": 1.0, "torque": 10.0, "survived": 1.0, "torque_abs_mean": 1.0,
                "torque_abs_sum": 12.0}
    return RunResult(spec.algorithm, spec.task_id, spec.seed, spec.run_budget, dict(spec.config),
                     F, W, points=points, train_env_steps=400,
                     extra={"chosen": {"objectives": list(F[0]), "measures": measures},
                            "seeding_iterations": 1})


def _outputs(name: str) -> tuple[str, ...]:
    if name.startswith("fig"):
        return (f"{name}.png", f"{name}.pdf")
    return (f"{name}.csv", f"{name}.md", f"{name}.tex")


def _check(name, task, tmp_path, capsys, extra):
    out = tmp_path / "out"
    argv = ["--budget", "smoke", "--runs", str(tmp_path / "runs"), "--out", str(out),
            "--no-progress", "--only", task, *extra]
    assert _main(name, argv) == 0
    written = {p.name for p in out.rglob("*") if p.is_file()}
    if name in GO2 and task != GO2_TASK.get(name, "Go2-v0"):
        assert "skipped" in capsys.readouterr().out and not written
    else:
        assert set(_outputs(name)) <= written, (name, task, sorted(written))


def _cases():
    """Every (module, offered value); for the figures but fig3 (slow to draw: ~0.5 s each) one
    value runs by default (a three-objective task where offered: the 3-D panels), the others
    under ``-m slow``."""
    for name in MODULES:
        tasks = offered(name)
        first = next((t for t in tasks if envs.task_spec(t).n_obj == 3), tasks[0])
        for task in tasks:
            slow = name.startswith("fig") and name != "fig3" and task != first
            yield pytest.param(name, task, id=f"{name}-{task}",
                               marks=[pytest.mark.slow] if slow else [])


CASES = list(_cases())


def test_offered_values():
    for name in MODULES:
        tasks = offered(name)
        assert tasks and set(tasks) <= set(envs.TASKS), name
    assert offered("fig3") == FIG3_TASKS
    assert all(offered(name) == list(envs.TASKS) for name in GO2)  # they skip, see below


@pytest.fixture
def quick_savefig(monkeypatch):
    """Every figure saved as a 30 dpi PNG (under its own name, .pdf included): the whole figure
    is still laid out and drawn (an empty one still fails), in a fraction of the time."""
    original = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        kwargs.update(dpi=30, format="png", metadata=None)
        return original(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)


@pytest.mark.parametrize(("name", "task"), CASES)
def test_each_value_on_no_records(name, task, tmp_path, capsys, quick_savefig):
    _check(name, task, tmp_path, capsys, ["--no-run"])


@pytest.mark.parametrize(("name", "task"), CASES)
def test_each_value_on_synthetic_records(name, task, tmp_path, capsys, monkeypatch):
    def run_or_load(specs, *args, **kwargs):
        return [_fake(s) for s in specs]

    monkeypatch.setattr(cli, "run_or_load", run_or_load)
    monkeypatch.setattr(go2_tables, "run_or_load", run_or_load)
    _check(name, task, tmp_path, capsys, [])


@pytest.mark.parametrize("task", ["MO-Swimmer-v2", "MO-Ant-v2", "MO-HalfCheetah-v2",
                                  "MO-Hopper-v3"])
def test_fig3_refuses_the_tasks_it_does_not_draw_before_running(task, tmp_path, capsys,
                                                                monkeypatch):
    def run_or_load(*args, **kwargs):
        raise AssertionError("fig3 ran a grid for a task it does not draw")

    monkeypatch.setattr(cli, "run_or_load", run_or_load)
    with pytest.raises(SystemExit) as exit_info:
        _main("fig3", ["--budget", "smoke", "--runs", str(tmp_path), "--out", str(tmp_path),
                       "--only", "MO-Hopper-v2", task])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"unknown task(s) for fig3: {task}; choose from {', '.join(FIG3_TASKS)}" in err
    assert not list(tmp_path.iterdir())


def test_go2_modules_refuse_a_task_id_that_does_not_exist(capsys):
    with pytest.raises(SystemExit) as exit_info:
        _main("table1", ["--budget", "smoke", "--no-run", "--only", "MO-Swimer-v2"])
    assert exit_info.value.code == 2
    assert "unknown task(s): MO-Swimer-v2; choose from MO-Ant-v2" in capsys.readouterr().err
