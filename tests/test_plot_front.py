"""reproduce.runs.plot_front with many records: a bounded legend inside the figure, grouped by
algorithm and preference, axes named by objective and unit, the CLI writing PNG and PDF."""

from __future__ import annotations

import json
import os

import matplotlib.pyplot as plt
import numpy as np
import pytest

from pbmorl.core.interface import Budget, RunResult
from reproduce.runs import plot_front
from reproduce.runs.plot_front import MAX_LEGEND, front_figure

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _result(algorithm, seed, task="MO-Swimmer-v2", pref="f1", m=2):
    F = np.random.default_rng(seed).uniform(0, 100, size=(4, m))
    return RunResult(algorithm, task, seed, Budget(1000), {}, F, np.full_like(F, 1 / m),
                     extra={"run_spec": {"preference": pref}})


def _legend(fig):
    legend = fig.axes[0].get_legend()
    return legend, [t.get_text() for t in legend.get_texts()]


def _inside(fig, artist):
    fig.canvas.draw()
    box, page = artist.get_window_extent(), fig.bbox
    return (box.x0 >= page.x0 and box.y0 >= page.y0 and box.x1 <= page.x1
            and box.y1 <= page.y1)


def test_fifteen_records_give_one_entry_per_algorithm_and_preference():
    runs = [_result(a, s) for a in ("PBMORL", "PGMORL", "RA") for s in range(5)]
    fig = front_figure(runs)
    legend, labels = _legend(fig)
    assert labels == ["PBMORL f1 (5 seeds)", "PGMORL f1 (5 seeds)", "RA f1 (5 seeds)"]
    assert _inside(fig, legend)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "speed (Σ m/s)" and ax.get_ylabel() == "energy (Σ reward)"
    # each group's merged EPs: 5 seeds × 4 points in one set, one colour
    sets = [c for c in ax.collections if c.get_label() in labels]
    assert [len(c.get_offsets()) for c in sets] == [20, 20, 20]
    assert len({tuple(c.get_facecolor()[0]) for c in sets}) == 3
    plt.close(fig)


def test_the_legend_is_bounded_when_groups_exceed_it():
    runs = [_result(f"ALG{k}", 0) for k in range(15)]
    fig = front_figure(runs)
    legend, labels = _legend(fig)
    assert len(labels) == MAX_LEGEND <= 10
    assert labels[:2] == ["ALG0 f1 (seed 0)", "ALG1 f1 (seed 0)"]
    assert labels[-1] == f"… {15 - (MAX_LEGEND - 1)} more groups (grey)"
    assert _inside(fig, legend)
    plt.close(fig)


def test_three_objectives_and_two_tasks_get_their_own_labelled_panels():
    runs = [_result("PBMORL", s, task="MO-Hopper-v3", pref="f2", m=3) for s in range(2)]
    runs += [_result("MOIA", 0, task="MMSD-v1", m=3)]
    fig = front_figure(runs, all_points=True)
    hopper, mmsd = fig.axes
    assert hopper.get_zlabel() == "energy (Σ reward)" and hopper.get_title() == "MO-Hopper-v3"
    assert [t.get_text() for t in hopper.get_legend().get_texts()] == ["PBMORL f2 (2 seeds)"]
    assert mmsd.get_xlabel() == "consumer (return, 0 to 1)"
    plt.close(fig)


def test_cli_writes_png_and_pdf_and_refuses_unreadable_records(tmp_path, capsys):
    paths = []
    for s in range(15):
        p = tmp_path / f"r{s}.json"
        _result("PBMORL", s).save(p)
        paths.append(str(p))
    assert plot_front.main([*paths, "--out", str(tmp_path / "f.png")]) == 0
    for ext in ("png", "pdf"):
        assert (tmp_path / f"f.{ext}").stat().st_size > 1000
    (tmp_path / "x.csv").write_text("a,b\n")
    with pytest.raises(SystemExit):
        plot_front.main([str(tmp_path / "x.csv")])
    assert "x.csv: unreadable (JSONDecodeError" in capsys.readouterr().err
    with pytest.raises(ValueError, match="no records"):
        front_figure([])


def _tasks(n):
    return ["MO-Swimmer-v2", "MO-HalfCheetah-v2", "MO-Ant-v2", "MO-Hopper-v2", "MO-Walker2d-v2",
            "MO-Humanoid-v2", "MO-Hopper-v3", "MMSD-v1"][:n]


@pytest.mark.parametrize("n, rows, cols", [(1, 1, 1), (3, 1, 3), (4, 2, 3), (8, 3, 3)])
def test_several_tasks_are_a_grid_of_at_most_three_columns(n, rows, cols):
    runs = [_result("PBMORL", 0, task=t, m=3 if t in ("MO-Hopper-v3", "MMSD-v1") else 2)
            for t in _tasks(n)]
    fig = front_figure(runs)
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title() for ax in panels] == _tasks(n)
    assert {ax.get_subplotspec().get_geometry()[:2] for ax in panels} == {(rows, cols)}
    width, height = fig.get_size_inches()
    assert width <= 3 * 4.0 + 1e-9 and height >= rows * 3.0  # readable panels, not a strip
    plt.close(fig)


@pytest.mark.parametrize("groups", [2, 15])
def test_every_mark_has_a_legend_entry(groups):
    runs = [_result(f"ALG{k}", 0) for k in range(groups)]
    for r in runs:  # two evaluated policies per run, drawn with --all-points
        r.points = [type("P", (), {"objectives": F})() for F in r.ep_objectives[:2]]
    fig = front_figure(runs, all_points=True)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "every evaluated policy" in labels and len(labels) <= MAX_LEGEND
    drawn = [c for c in ax.collections if len(c.get_offsets())]
    assert drawn and all(c.get_label() in labels for c in drawn)  # no mark without an entry
    plt.close(fig)


def test_default_output_is_git_ignored_and_printed(tmp_path, monkeypatch, capsys):
    import subprocess

    record = tmp_path / "r.json"
    _result("PBMORL", 0).save(record)
    monkeypatch.chdir(tmp_path)
    assert plot_front.main([str(record)]) == 0
    out = capsys.readouterr().out
    assert sorted(os.listdir(tmp_path)) == ["local", "r.json"]  # nothing beside the record
    for ext in ("png", "pdf"):
        rel = os.path.join("local", "fronts", f"fronts.{ext}")
        assert (tmp_path / rel).stat().st_size > 1000 and rel in out
        ignored = subprocess.run(["git", "check-ignore", "-q", rel], cwd=ROOT)
        assert ignored.returncode == 0, f"{rel} is not git-ignored in the repository"


def test_an_edited_record_is_refused_with_the_grids_message(tmp_path, capsys):
    from reproduce.grid.store import RecordStore, RunSpec

    spec = RunSpec("PBMORL", "MO-Swimmer-v2", "f1", 0, "smoke", 1000)
    result = _result("PBMORL", 0)
    result.budget = spec.run_budget
    result.extra.update({"run_spec": spec.to_dict(), "run_spec_hash": spec.spec_hash})
    store = RecordStore(str(tmp_path / "runs"))
    store.save(spec, result)
    path = store.path(spec)
    assert plot_front.main([path, "--out", str(tmp_path / "ok.png")]) == 0  # intact: plotted
    record = json.load(open(path))
    record["ep_objectives"][0][0] += 1.0  # a hand edit
    with open(path, "w") as fh:
        json.dump(record, fh)
    with pytest.warns(RuntimeWarning) as grid:
        assert store.load(spec) is None  # the grid refuses it and would rerun it
    grid_text = str(grid[0].message)
    capsys.readouterr()
    with pytest.raises(SystemExit):
        plot_front.main([path, "--out", str(tmp_path / "f.png")])
    err = capsys.readouterr().err
    assert grid_text.split("; it will be rerun")[0] in err
    assert "content does not match its checksum" in err
    assert not (tmp_path / "f.png").exists()


def test_by_algorithm_gives_a_panel_per_column_with_the_golden_line_and_the_nearest_policy():
    import envs

    runs = [_result(a, s, task="MO-Hopper-v2", pref="f2") for a in ("MOMPO", "RA")
            for s in range(2)]
    fig = front_figure(runs, by_algorithm=True, golden=1)
    assert [ax.get_title() for ax in fig.axes] == ["MO-Hopper-v2: MOMPO", "MO-Hopper-v2: RA"]
    g = envs.task_spec("MO-Hopper-v2").golden[1]  # the spec's hyperplane f2 = g
    for ax, algorithm in zip(fig.axes, ("MOMPO", "RA"), strict=True):
        lines = [ln for ln in ax.get_lines() if ln.get_label() == "golden f2"]
        assert len(lines) == 1 and set(lines[0].get_ydata()) == {g}
        # all points lie below g, so the nearest to the hyperplane is the highest f2
        F = np.concatenate([r.ep_objectives for r in runs if r.algorithm == algorithm])
        ring = next(c for c in ax.collections if c.get_label() == "ε*-setting policy")
        np.testing.assert_allclose(ring.get_offsets()[0], F[np.argmax(F[:, 1])])
    plt.close(fig)
