"""The committed smoke records name their machine, and comparing smoke outputs across machines
says what a difference means (issue 35, item 8)."""

from __future__ import annotations

import glob
import json
import os

import pandas as pd

from reproduce.report import check_outputs

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_every_committed_smoke_record_names_its_machine():
    paths = glob.glob(os.path.join(ROOT, "results", "runs", "smoke", "*", "*", "*.json"))
    assert len(paths) == 90  # the smoke Table 6: 18 rows × 5 columns
    for path in paths:
        with open(path) as fh:
            machine = json.load(fh)["extra"].get("machine")
        assert isinstance(machine, dict), f"{path}: no extra['machine']"
        assert machine.get("model name") and machine.get("simd") is not None, path
        assert machine.get("torch", "").startswith("2."), path


def test_compare_says_other_cpus_differ_in_their_digits(tmp_path, capsys):
    ref = os.path.join(ROOT, "results", "smoke")
    out = tmp_path / "smoke"
    out.mkdir()
    for suffix in (".csv", "_signs.csv", "_seeds.csv", ".md", ".tex"):
        with open(os.path.join(ref, "table6" + suffix), "rb") as src:
            (out / ("table6" + suffix)).write_bytes(src.read())
    table = pd.read_csv(out / "table6.csv")
    table.loc[0, "mean"] += 0.5  # one mean as another machine might give it
    table.to_csv(out / "table6.csv", index=False)
    assert check_outputs.main(["--out", str(out), "--compare", ref, "table6"]) == 0
    text = capsys.readouterr().out
    assert "1 of 90 means differ" in text
    assert "different CPUs" in text and "checks the pipeline, not the numbers" in text
    assert check_outputs.main(["--out", ref, "--compare", ref, "table6"]) == 0
    assert "different CPUs" not in capsys.readouterr().out  # nothing differs: no caveat
