"""``python -m reproduce.status`` checks each record's checksum as the grid does and lists torn
or edited records apart (issue 35, item 5)."""

from __future__ import annotations

import json
import os
import warnings

import numpy as np
import pytest

from pbmorl.core.interface import RunResult
from reproduce.grid import status
from reproduce.grid.store import RecordStore, RunSpec


def _spec(pref: str) -> RunSpec:
    return RunSpec("PBMORL", "MO-Swimmer-v2", pref, 0, "smoke", 1000)


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A record folder with one intact, one hand-edited and one torn grid record."""
    monkeypatch.setenv("PBMORL_CHECKPOINTS", str(tmp_path / "checkpoints"))
    store = RecordStore(str(tmp_path / "runs"))
    for pref in ("f1", "f2", "f3"):
        spec = _spec(pref)
        F = np.random.default_rng(0).uniform(0, 100, size=(3, 2))
        result = RunResult("PBMORL", "MO-Swimmer-v2", 0, spec.run_budget, {}, F,
                           np.full_like(F, 0.5),
                           extra={"run_spec": spec.to_dict(), "run_spec_hash": spec.spec_hash})
        store.save(spec, result)
    edited = store.path(_spec("f2"))
    record = json.load(open(edited))
    record["ep_objectives"][0][0] = 1e6  # a better number, by hand
    with open(edited, "w") as fh:
        json.dump(record, fh)
    torn = store.path(_spec("f3"))
    text = open(torn).read()
    with open(torn, "w") as fh:
        fh.write(text[: len(text) // 2])  # a write cut off halfway
    return store


def test_torn_and_edited_records_are_not_counted_as_finished(folder):
    runs = {os.path.basename(r.name): r for r in status.scan(folder.root)}
    stem = {p: os.path.basename(folder.path(_spec(p)))[:-5] for p in ("f1", "f2", "f3")}
    assert {k: r.state for k, r in runs.items()} == {
        stem["f1"]: "finished", stem["f2"]: "invalid", stem["f3"]: "invalid"}
    assert runs[stem["f2"]].problem == ("content does not match its checksum "
                                        "(edited or corrupted)")
    assert runs[stem["f3"]].problem.startswith("unreadable (JSONDecodeError")
    for pref in ("f2", "f3"):  # the reason is the grid's own, word for word
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            assert folder.load(_spec(pref)) is None
        assert f": {runs[stem[pref]].problem}; it will be rerun" in str(caught[0].message)


def test_the_report_lists_invalid_records_apart(folder, capsys):
    text = status.report(status.scan(folder.root))
    lines = text.splitlines()
    assert lines[0] == "smoke: 1 finished, 2 invalid"
    invalid = [ln for ln in lines if ln.startswith("  invalid ")]
    assert len(invalid) == 2 and all("its grid reruns it" in ln for ln in invalid)
    assert any("content does not match its checksum" in ln for ln in invalid)
    assert status.main(["--runs", folder.root]) == 0
    assert "2 invalid" in capsys.readouterr().out
