"""reproduce.plot_front with many records: a bounded legend inside the figure, grouped by
algorithm and preference, axes named by objective and unit, the CLI writing PNG and PDF."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from pbmorl.core.interface import Budget, RunResult
from reproduce import plot_front
from reproduce.plot_front import MAX_LEGEND, front_figure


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
    assert labels[-1] == f"… {15 - (MAX_LEGEND - 1)} more groups"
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
    assert "x.csv: not a readable run record" in capsys.readouterr().err
    with pytest.raises(ValueError, match="no records"):
        front_figure([])
