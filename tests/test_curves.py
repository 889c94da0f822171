"""reproduce.runs.curves: best-so-far and ε* learning curves against hand computations on synthetic
records, the seeds' alignment and band, the figure's labels and the errors."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from envs.mmsd_golden import golden_point
from pbmorl.core.interface import Budget, EvaluatedPoint, RunResult
from reproduce.runs import curves
from reproduce.runs.curves import algorithm_curves, align, best_so_far, curves_figure

SWIM = "MO-Swimmer-v2"
B1000 = Budget(1000)


def _result(algorithm, seed, points, task=SWIM, pref="f1", budget=B1000):
    """A record whose ``points`` are (env_steps, objectives) pairs, in the given order."""
    pts = [EvaluatedPoint(tuple(map(float, f)), (0.5,) * len(f), s, j, 0)
           for j, (s, f) in enumerate(points)]
    m = len(points[0][1]) if points else 2
    extra = {} if pref is None else {"run_spec": {"preference": pref}}
    return RunResult(algorithm, task, seed, budget, {}, np.zeros((0, m)), np.zeros((0, m)),
                     points=pts, extra=extra)


def test_best_so_far_of_an_objective_takes_every_point_up_to_each_step():
    # out of order on purpose; two points (two slots) at step 100
    r = _result("PBMORL", 0, [(300, (4, 2)), (100, (1, 5)), (100, (3, 0)), (200, (2, 1))])
    steps, f1 = best_so_far(r, "objective", 0)
    assert steps.tolist() == [100, 200, 300] and f1.tolist() == [3, 3, 4]
    _, f2 = best_so_far(r, "objective", 1)
    assert f2.tolist() == [5, 5, 5]


def test_eps_star_so_far_on_mujoco_is_thousands_from_the_golden_hyperplane():
    # golden f_i = 10000, ε = |10000 − f_i| / 1000
    r = _result("PBMORL", 0, [(10, (9000, 0)), (20, (7000, 50)), (30, (9800, -5))], pref="f1")
    steps, eps = best_so_far(r, "eps_star", 0, 10000.0, 1000.0)
    assert steps.tolist() == [10, 20, 30] and np.allclose(eps, [1.0, 1.0, 0.2])
    c = algorithm_curves([r], "eps_star")["PBMORL"]
    assert np.allclose(c.mean, [1.0, 1.0, 0.2])
    # an a-posteriori run (preference "none") beside it is scored for the set's preference, f1
    ra = _result("RA", 0, [(15, (9900, 0)), (25, (0, 9990))], pref="none")
    out = algorithm_curves([r, ra], "eps_star")
    assert np.allclose(out["RA"].mean, [0.1, 0.1])
    assert np.allclose(algorithm_curves([ra], "eps_star", preference="f2")["RA"].mean,
                       [10.0, 0.01])


def test_eps_star_so_far_on_mmsd_is_the_distance_to_the_golden_point():
    g = np.array(golden_point(1, "MMSD-v1").objectives)  # f2 preferred
    a, b = np.array([0.2, 0.3, 0.4]), np.array([0.9, 0.45, 0.05])
    r = _result("MOIA", 0, [(5, a), (9, b)], task="MMSD-v1", pref="f2")
    c = algorithm_curves([r], "eps_star")["MOIA"]
    da, db = math.dist(a, g), math.dist(b, g)
    assert c.steps.tolist() == [5, 9] and np.allclose(c.mean, [da, min(da, db)])


def test_align_holds_each_value_and_is_undefined_outside_a_curve():
    grid, v = align([(np.array([100, 300]), np.array([1.0, 2.0])),
                     (np.array([200, 300, 400]), np.array([5.0, 6.0, 7.0]))])
    assert grid.tolist() == [100, 200, 300, 400]
    assert np.array_equal(v, [[1, 1, 2, np.nan], [np.nan, 5, 6, 7]], equal_nan=True)


def test_seeds_are_averaged_where_all_are_defined_and_the_band_is_their_spread():
    s0 = _result("PBMORL", 0, [(100, (1, 0)), (300, (4, 0))])
    s1 = _result("PBMORL", 1, [(200, (2, 0)), (300, (3, 0)), (400, (9, 0))])
    s2 = _result("PBMORL", 2, [(100, (0, 0)), (200, (6, 0)), (350, (1, 0))])
    pg = _result("PGMORL", 0, [(50, (7, 0))])
    out = algorithm_curves([s0, pg, s1, s2], "objective", 0)
    assert list(out) == ["PBMORL", "PGMORL"]
    c = out["PBMORL"]
    # grid 100..400; seed 1 starts at 200, seed 0 ends at 300: common range 200, 300
    assert c.seeds == (0, 1, 2) and c.steps.tolist() == [200, 300]
    per_seed = np.array([[1, 4], [2, 3], [6, 6]], dtype=float)
    assert np.array_equal(c.values, per_seed)
    assert np.allclose(c.mean, [3, 13 / 3])
    low, high = c.band("minmax")
    assert low.tolist() == [1, 3] and high.tolist() == [6, 6]
    lo, hi = c.band("std")
    sd = np.array([np.std(col, ddof=1) for col in per_seed.T])
    assert np.allclose(hi - c.mean, sd) and np.allclose(c.mean - lo, sd)
    one = out["PGMORL"]
    assert one.steps.tolist() == [50] and one.band("std")[0].tolist() == [7]


def test_figure_names_the_objective_unit_task_preference_and_command():
    runs = [_result("PBMORL", s, [(100, (s, 1)), (200, (s + 2, 1))]) for s in range(3)]
    fig = curves_figure(runs, "objective", None, None, "minmax", "python -m reproduce.curves x")
    ax = fig.axes[0]
    assert ax.get_ylabel() == "best f1 speed (Σ m/s)"
    assert ax.get_xlabel() == "training env steps of the run"
    assert SWIM in ax.get_title() and "f1" in ax.get_title() and "min–max" in ax.get_title()
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["PBMORL (3 seeds)"]
    assert np.allclose(ax.lines[0].get_ydata(), [1, 3])
    assert any("reproduce.curves" in t.get_text() for t in fig.texts)
    plt.close(fig)
    fig = curves_figure(runs, "eps_star", band="std")
    assert fig.axes[0].get_ylabel() == "ε* (thousands)"
    assert "std" in fig.axes[0].get_title()
    plt.close(fig)


def test_main_writes_png_and_pdf(tmp_path):
    paths = []
    for s in range(2):
        p = tmp_path / f"r{s}.json"
        _result("PBMORL", s, [(100, (9000, 1)), (200, (9500, 1))]).save(p)
        paths.append(str(p))
    out = tmp_path / "fig" / "c.png"
    assert curves.main([*paths, "--metric", "eps_star", "--out", str(out)]) == 0
    for ext in ("png", "pdf"):
        assert (tmp_path / "fig" / f"c.{ext}").stat().st_size > 1000


@pytest.mark.parametrize("runs, kwargs, match", [
    ([], {}, "no records"),
    ([_result("A", 0, [(1, (1, 2))]), _result("A", 1, [(1, (1, 2, 3))], task="MMSD-v1")], {},
     r"different tasks mixed \(MMSD-v1, MO-Swimmer-v2\)"),
    ([_result("A", 0, [(1, (1, 2))], task="Go2-v0")], {"metric": "eps_star"},
     "Go2-v0 has no golden value"),
    ([_result("RA", 0, [(1, (1, 2))], pref="none")], {"metric": "eps_star"},
     "ε\\* needs a preference"),
    ([_result("A", 0, [(1, (1, 2))]), _result("A", 1, [(1, (1, 2))], pref="f2")], {},
     r"different preferences mixed \(f1, f2\)"),
    ([_result("A", 3, [(1, (1, 2))])], {"preference": "f2"},
     "A seed 3 was run for a DM preferring f1, not f2"),
    ([_result("A", 0, [(1, (1, 2))])], {"preference": "best"}, "must be f1, f2"),
    ([_result("A", 0, [(1, (1, 2))]), _result("A", 0, [(1, (1, 2))])], {},
     "A: seed 0 appears twice"),
    ([_result("A", 0, [])], {}, "A seed 0 .* has no evaluated points"),
    ([_result("A", 0, [(1, (1, 2))]), _result("A", 1, [(5, (1, 2))])], {},
     "share no env-step range"),
    ([_result("A", 0, [(1, (1, 2))])], {"objective": 2}, "objectives f1..f2; got f3"),
    ([_result("A", 0, [(1, (1, 2))])], {"metric": "eps_star", "objective": 1},
     "preferred objective f1"),
    ([_result("A", 0, [(1, (1, 2))])], {"metric": "hv"}, "unknown metric"),
])
def test_errors_are_precise(runs, kwargs, match):
    with pytest.raises(ValueError, match=match):
        algorithm_curves(runs, **kwargs)


def test_cli_refuses_unreadable_records_and_bad_sets(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    with pytest.raises(SystemExit):
        curves.main([str(bad)])
    assert "bad.json: not a readable run record" in capsys.readouterr().err
    good = tmp_path / "a.json"
    _result("RA", 0, [(1, (1, 2))], pref="none").save(good)
    with pytest.raises(SystemExit):
        curves.main([str(good), "--metric", "eps_star"])
    assert "pass --preference" in capsys.readouterr().err


def test_per_policy_axis_divides_each_run_by_its_k():
    """On the per-policy axis a population of K = 6 (PBMORL on a 2-objective task: Das–Dennis
    with 5 divisions) ends where a one-network peer with the same per-policy budget does."""
    pb = _result("PBMORL", 0, [(600, (1, 0)), (6000, (5, 0))])
    peer = _result("MOMPO", 0, [(100, (2, 0)), (1000, (3, 0))])
    run_axis = algorithm_curves([pb, peer], "objective", 0)
    assert run_axis["PBMORL"].steps.tolist() == [600, 6000]
    per = algorithm_curves([pb, peer], "objective", 0, x="policy")
    assert per["PBMORL"].steps.tolist() == [100.0, 1000.0]
    assert per["MOMPO"].steps.tolist() == [100, 1000]
    assert per["PBMORL"].values.tolist() == [[1.0, 5.0]]
    fig = curves_figure([pb, peer], "objective", x="policy")
    assert "per policy" in fig.axes[0].get_xlabel()
    plt.close(fig)
    with pytest.raises(ValueError, match="unknown x axis"):
        algorithm_curves([pb], "objective", 0, x="slot")


def test_one_algorithm_at_two_budgets_is_two_curves_in_one_colour():
    """The small budget's seeds beside the paper budget's: the same seed numbers at different
    budgets are different runs, one curve per budget, the larger budget solid."""
    paper, small = Budget(8000, per_task=True), Budget(500, per_task=True)
    runs = [_result("PBMORL", s, [(100, (s, 0)), (8000, (s + 4, 0))], budget=paper)
            for s in range(2)]
    runs += [_result("PBMORL", s, [(100, (2 * s, 0)), (500, (2 * s + 1, 0))], budget=small)
             for s in range(3)]
    runs.append(_result("MOMPO", 0, [(200, (7, 0))], budget=small))
    out = algorithm_curves(runs, "objective", 0)
    assert list(out) == ["PBMORL at B = 8,000", "PBMORL at B = 500", "MOMPO at B = 500"]
    assert out["PBMORL at B = 8,000"].mean.tolist() == [0.5, 4.5]
    assert out["PBMORL at B = 500"].mean.tolist() == [2.0, 3.0]  # seeds 0-2: (0,1), (2,3), (4,5)
    assert out["PBMORL at B = 500"].budget == small and out["MOMPO at B = 500"].seeds == (0,)
    fig = curves_figure(runs, "objective", log_x=True)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "PBMORL at B = 8,000 (2 seeds)", "PBMORL at B = 500 (3 seeds)",
        "MOMPO at B = 500 (1 seed)"]
    big, little = ax.lines[:2]
    assert big.get_color() == little.get_color()
    assert big.get_linestyle() == "-" and little.get_linestyle() == "--"
    assert ax.get_xscale() == "log"
    plt.close(fig)
    assert algorithm_curves(runs[:2], "objective", 0).keys() == {"PBMORL"}  # one budget: plain
    assert curves.budget_label(Budget(1000)) == "B = 1,000 in all"
