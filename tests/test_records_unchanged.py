"""Refactors leave behaviour unchanged: fixed smoke runs give the records committed before them.

``tests/data/records_before/`` holds the records these runs produced with the code as it was
before the shared core (issue 20) was built (commit 88abdd8, smoke budget, paper protocol, seed 0,
1 torch thread): every algorithm on MO-Swimmer-v2 and MMSD-v1 where it applies, with the columns
of Tables 6, 7, 8, 10, 11 and 12 (PBMORL's variants), and the Go2 peers on Go2-v0. A
refactor must reproduce them field by field; only the wall times (whole run and per phase) may
differ. The three Go2 records were regenerated once, deliberately, when the Go2 model took go2.md
§8's fast contact (pyramidal cone, condim-3 feet; issue 23), after the shared core had been
checked against the old ones. If a change means to alter behaviour, regenerate them with
``python -m tests.test_records_unchanged --write`` and say why in the commit.

Records are equal bit for bit only on the same kind of machine: another CPU (AVX2 against
AVX-512, Intel against AMD) takes other MKL and ATen kernels, floats differ in the last bits and
the runs' discrete choices drift. So the fixtures carry the machine they were written on
(``MACHINE.json``: CPU model and SIMD flags, torch's CPU capability, library versions) and the
commit whose code wrote them (``BASELINE``). On another machine the test first rewrites the
fixtures with that commit's code on this machine (``git archive`` into a temporary folder,
about as long as the test itself) and compares with those; without git or that commit it skips
and says why. After a deliberate behaviour change, commit the code, then ``--write`` and put that
commit in ``BASELINE``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from reproduce.go2.go2_experiments import get_go2_experiment
from reproduce.grid.budgets import get_budget
from reproduce.grid.experiments import get_experiment
from reproduce.grid.machine import machine_info as machine
from reproduce.grid.runner import RunSpec, execute

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data" / "records_before"
MACHINE = DATA / "MACHINE.json"  # the machine the fixtures were written on
BASELINE = DATA / "BASELINE"  # the commit whose code wrote them
TASKS = ("MO-Swimmer-v2", "MMSD-v1")
TABLES = ("table6", "table7", "table8", "table10", "table12")
# keys whose values are timings or where the run was made (reproduce.grid.machine), not behaviour
_TIMING = {"wall_time_s", "seconds", "elapsed_s", "time_s", "machine"}
# config fields added after the fixtures were written, at the defaults that keep the behaviour
# the fixtures recorded (MOPPOConfig's legged-robot options, issue 23): a record that has one
# of them at this value is compared without it
_ADDED_DEFAULTS = {"desired_kl": None, "activation": "tanh", "init": "orthogonal"}


def cases() -> list[RunSpec]:
    """One run per (table column, task), preference f1 (or the table's first), seed 0."""
    budget = get_budget("smoke")
    out: dict[str, RunSpec] = {}
    for table in TABLES:
        exp = get_experiment(table)
        tasks = [t for t in exp.tasks if t in TASKS] or list(exp.tasks[:1])
        for task, column in exp.cells(tasks):
            spec = exp.spec(task, column, exp.preferences(task)[0], 0, budget)
            out.setdefault(spec.spec_hash, spec)
    go2 = get_go2_experiment("fig2")  # PBMORL (one profile), a scalarised PPO row, PGMORL
    for row in (go2.rows[0], go2.rows[3], go2.rows[-1]):
        spec = go2.spec(row, 0, budget)
        out.setdefault(spec.spec_hash, spec)
    return sorted(out.values(), key=lambda s: (s.task_id, s.algorithm, s.spec_hash))


def _name(spec: RunSpec) -> str:
    return f"{spec.task_id}_{spec.algorithm}_{spec.preference}_{spec.spec_hash[:12]}.json"


def _strip(obj):
    """``obj`` without timing fields; floats kept exactly (JSON round trip)."""
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items()
                if k not in _TIMING and not k.endswith("_seconds") and not k.endswith("_wall_s")}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    if isinstance(obj, float) and math.isnan(obj):
        return "nan"
    return obj


def _without_added(obj):
    """``obj`` without the fields of :data:`_ADDED_DEFAULTS` that hold their default."""
    if isinstance(obj, dict):
        return {k: _without_added(v) for k, v in obj.items()
                if not (k in _ADDED_DEFAULTS and v == _ADDED_DEFAULTS[k])}
    if isinstance(obj, list):
        return [_without_added(v) for v in obj]
    return obj


def _record(spec: RunSpec) -> dict:
    record = _strip(json.loads(execute(spec, threads=1).to_json()))
    record["config"] = _without_added(record.get("config"))
    return record


def _baseline_records(folder: Path) -> Path:
    """The fixtures rewritten on this machine by the code of the commit in ``BASELINE``."""
    commit = BASELINE.read_text().strip()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "pbmorl", "baselines",
                              "envs", "reproduce", "tests"], capture_output=True)
    if archive.returncode != 0:
        pytest.skip(f"the fixtures were written on another machine and commit {commit} is not "
                    f"in this clone to rewrite them here: {archive.stderr.decode().strip()}")
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive.stdout, check=True)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "-m", "tests.test_records_unchanged", "--write"],
                   cwd=folder, env=env, check=True, capture_output=True, timeout=3600)
    return folder / "tests" / "data" / "records_before"


@pytest.fixture(scope="module")
def before(tmp_path_factory) -> Path:
    """The folder of the records to compare with (module docstring)."""
    if json.loads(MACHINE.read_text()) == machine():
        return DATA
    return _baseline_records(tmp_path_factory.mktemp("baseline"))


def test_the_fixtures_name_their_machine_and_commit():
    assert set(json.loads(MACHINE.read_text())) == set(machine())
    commit = BASELINE.read_text().strip()
    assert len(commit) == 40 and int(commit, 16) >= 0


CASES = cases()


@pytest.mark.parametrize("spec", CASES, ids=[_name(s)[:-5] for s in CASES])
def test_record_equals_the_one_before_the_refactor(spec: RunSpec, before: Path) -> None:
    path = before / _name(spec)
    assert path.exists(), f"no record before the change for {spec.label()}: {path.name}"
    old = json.loads(path.read_text())
    after = _record(spec)
    for key in sorted(set(old) | set(after)):
        assert after.get(key) == old.get(key), f"{spec.label()}: field {key!r} differs"


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m tests.test_records_unchanged --write")
    DATA.mkdir(parents=True, exist_ok=True)
    for old in DATA.glob("*.json"):
        old.unlink()
    for spec in CASES:
        (DATA / _name(spec)).write_text(json.dumps(_record(spec), sort_keys=True) + "\n")
        print("wrote", _name(spec))
    MACHINE.write_text(json.dumps(machine(), indent=1) + "\n")
