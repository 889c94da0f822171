"""The Go2 learning-curve check (issue 23): ``python -m reproduce.go2_walk [--plan] [--no-run]``.

Does the suite's PPO teach the Go2 to walk on this machine, and within how many env steps?
Scalarised PPO with the basic reward (eq. 5, weighted) for the speed-leaning weights
[0.9, 0.1] and, for contrast, the stationary-leaning [0.1, 0.9], seed 0, at the ``go2-walk``
budget (:mod:`reproduce.grid.budgets`: its per-policy B and the PPO set up for legged robots). These
are Table 1's own scalarised-PPO runs at that budget: the records are shared with
``python -m reproduce.table1 --budget go2-walk``.

Every ``eval_every`` iterations the run evaluates its policy on the task's evaluation protocol
(5 test episodes of 20 s, deterministic actions, go2.md §7): average forward speed (m/s), average
torque ‖τ‖₂ (N·m) and the survived fraction of the episodes' steps. The record's evaluation points
are the curve. The check: the speed-leaning run reaches an average speed ≥ 1.0 m/s with every
test episode surviving its 20 s (survived = 1) within at most 2×10^7 env steps.

Writes ``results/<budget>/go2_walk.csv`` (one row per evaluation), ``go2_walk.png``/``.pdf``
(speed, torque and survival against env steps) and ``go2_walk.md`` (the check, with the command).
Runs go through the runner: checkpointed every few minutes, resumable after an interruption, and
a finished record is loaded, not retrained.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from pbmorl.core.interface import RunResult  # noqa: E402
from reproduce.go2.go2_experiments import WALK_SPEED, Go2Row, get_go2_experiment  # noqa: E402
from reproduce.go2.go2_tables import run_go2  # noqa: E402
from reproduce.report.figures import save_as  # noqa: E402

__all__ = ["ROWS", "SPEED_TARGET", "STEP_LIMIT", "curve_frame", "first_walking", "main",
           "speed_leaning_runs", "trained_to_limit"]

ROWS = ("Scalarized PPO basic reward [0.9, 0.1]", "Scalarized PPO basic reward [0.1, 0.9]")
SPEED_TARGET = WALK_SPEED  # m/s, average over the test episodes (issue 23)
STEP_LIMIT = 20_000_000  # env steps within which the speed-leaning run must reach it


def _rows() -> list[Go2Row]:
    table1 = get_go2_experiment("table1")
    by_label = {row.label: row for row in table1.rows}
    return [by_label[label] for label in ROWS]


def curve_frame(results: dict[str, RunResult]) -> pd.DataFrame:
    """One row per evaluation of each run: ``row`` (its Table 1 label), ``weights``,
    ``env_steps`` (training env steps before it), ``speed`` (m/s), ``torque`` (N·m),
    ``survived`` (fraction of the test episodes' steps) and the two objectives."""
    out = []
    for label, result in results.items():
        for p in result.points:
            m = p.measures or {}
            out.append({"row": label, "weights": str(list(p.weight)),
                        "env_steps": int(p.env_steps), "speed": m.get("speed"),
                        "torque": m.get("torque"), "survived": m.get("survived"),
                        "f_speed": p.objectives[0], "f_energy": p.objectives[1]})
    return pd.DataFrame(out)


def first_walking(curve: pd.DataFrame, label: str = ROWS[0]) -> int | None:
    """The env steps of the first evaluation of run ``label`` with speed ≥ :data:`SPEED_TARGET`
    and survived = 1, or None."""
    rows = curve[(curve.row == label) & (curve.speed >= SPEED_TARGET) & (curve.survived >= 1.0)]
    return None if rows.empty else int(rows.env_steps.min())


def speed_leaning_runs(curve: pd.DataFrame) -> list[str]:
    """The labels of the speed-leaning row's runs in ``curve``: its label, or with several seeds
    its label and `` seed s`` (as :func:`main` names them), in order."""
    labels = dict.fromkeys(curve.row)
    return [lab for lab in labels if lab == ROWS[0] or lab.startswith(f"{ROWS[0]} seed ")]


def _colors(labels: list[str]) -> list[str]:
    """The check's two rows in red and blue; with several seeds each run its own colour (reds
    and oranges for the speed-leaning seeds, blues and greens for the others)."""
    if len(labels) <= 2:
        return ["C3", "C0"][:len(labels)]
    fast, slow = iter(("C3", "C1", "C6", "C5", "C8")), iter(("C0", "C9", "C2", "C4", "C7"))
    return [next(fast) if lab.startswith(ROWS[0]) else next(slow) for lab in labels]


def _figure(curve: pd.DataFrame, title: str) -> plt.Figure:
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.0), layout="constrained")
    fig.get_layout_engine().set(rect=(0, 0.04, 1, 0.96))  # room for the command line below
    groups = list(curve.groupby("row", sort=False))
    for (label, part), color in zip(groups, _colors([g[0] for g in groups]), strict=True):
        x = part.env_steps / 1e6
        style = {"color": color, "marker": "o", "ms": 2, "lw": 1}
        axes[0].plot(x, part.speed, label=label.replace("Scalarized PPO ", ""), **style)
        axes[1].plot(x, part.torque, **style)
        axes[2].plot(x, part.survived, **style)
    axes[0].axhline(SPEED_TARGET, color="k", lw=0.8, ls="--", label=f"{SPEED_TARGET} m/s")
    fast = speed_leaning_runs(curve)
    colors = dict(zip([g[0] for g in groups], _colors([g[0] for g in groups]), strict=True))
    for i, label in enumerate(fast):  # each speed-leaning run's first walk
        walking = first_walking(curve, label)
        if walking is None:
            continue
        for ax in axes:
            ax.axvline(walking / 1e6, color=colors[label], lw=0.8, ls=":")
        axes[0].annotate(f"walks at {walking / 1e6:.2f}M steps", (walking / 1e6, SPEED_TARGET),
                         xytext=(4, 6 + 10 * i), textcoords="offset points", fontsize=8,
                         color=colors[label])
    for ax, name in zip(axes, ("average speed (m/s)", "average torque ‖τ‖₂ (N·m)",
                               "survived fraction"), strict=True):
        ax.set_xlabel("training env steps (millions)")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return fig


def trained_to_limit(result: RunResult) -> bool:
    """Whether a run trained up to :data:`STEP_LIMIT`: no further whole iteration (its copies ×
    rollout steps) fits under it, so a budget of 2×10^7 (19,998,720 steps in iterations of
    6,144) counts, while one of 8×10^6 does not."""
    moppo = result.config.get("moppo", {})
    per_iteration = int(moppo.get("num_envs", 1)) * int(moppo.get("num_steps", 1))
    return int(result.train_env_steps) + per_iteration > STEP_LIMIT


def _summary(curve: pd.DataFrame, command: str, budget_line: str,
             reached: dict[str, bool]) -> str:
    """The check's text; ``reached`` says per run label whether it trained to the limit."""
    walking = first_walking(curve)
    lines = ["# Go2 learning-curve check", "", f"Command: `{command}`", "", budget_line, ""]
    for label, part in curve.groupby("row", sort=False):
        last = part.iloc[-1]
        best = part.loc[part.speed.idxmax()]
        lines.append(f"- {label}: last evaluation at {int(last.env_steps):,} env steps: speed "
                     f"{last.speed:.3f} m/s, torque {last.torque:.2f} N·m, survived "
                     f"{last.survived:.3f}; fastest evaluation {best.speed:.3f} m/s at "
                     f"{int(best.env_steps):,} steps (survived {best.survived:.3f}).")
    fast = speed_leaning_runs(curve)
    if len(fast) > 1:
        lines += ["", _several_seeds(curve, fast, reached), ""]
        return "\n".join(lines)
    trained = int(curve.env_steps.max())
    if walking is not None and walking <= STEP_LIMIT:
        verdict = "**holds**"
    elif not all(reached.get(label, False) for label in fast):
        verdict = f"**not tested** (the runs trained {trained:,} env steps, fewer than the limit)"
    else:
        verdict = "**does not hold**"
    when = (f"first at {walking:,} env steps" if walking is not None
            else "at no evaluation")
    lines += ["", f"Check (speed-leaning run reaches ≥ {SPEED_TARGET} m/s with every test "
              f"episode surviving, within {STEP_LIMIT:,} env steps): {verdict}; {when}.", ""]
    return "\n".join(lines)


def _several_seeds(curve: pd.DataFrame, fast: list[str], reached: dict[str, bool]) -> str:
    """The check over several seeds of the speed-leaning row: it holds when every seed walks
    within the limit; the latest first walk is what a budget level must lie above."""
    onsets = {label: first_walking(curve, label) for label in fast}
    walked = [v for v in onsets.values() if v is not None and v <= STEP_LIMIT]
    # the seeds that did not walk in time, and the fewest steps one of them trained
    late = [label for label, v in onsets.items() if v is None or v > STEP_LIMIT]
    trained = min((int(curve[curve.row == label].env_steps.max()) for label in late),
                  default=STEP_LIMIT)
    if len(walked) == len(fast):
        verdict = "**holds** for every seed"
    elif not all(reached.get(label, False) for label in late):
        verdict = (f"**not tested** for every seed (the runs trained {trained:,} env steps, "
                   f"fewer than the limit; {len(walked)} of {len(fast)} seeds walked)")
    else:
        verdict = f"**does not hold** ({len(walked)} of {len(fast)} seeds walked)"
    each = "; ".join(f"{label.removeprefix(ROWS[0]).strip()}: "
                     + (f"first at {v:,}" if v is not None else "at no evaluation")
                     for label, v in onsets.items())
    latest = (f" The latest first walk is at {max(walked):,} env steps."
              if len(walked) == len(fast) else "")
    return (f"Check (every seed of the speed-leaning run reaches ≥ {SPEED_TARGET} m/s with every "
            f"test episode surviving, within {STEP_LIMIT:,} env steps): {verdict}; {each}."
            f"{latest}")


def main(argv: Sequence[str] | None = None) -> int:
    # Table 1's grid restricted to the check's two rows (the same specs, so the same records),
    # run through the Go2 tables' driver: parsing, --plan, --only, --no-run, partial outputs
    exp = dataclasses.replace(get_go2_experiment("table1"), name="go2_walk", paper_table=None,
                              title="the Go2 learning-curve check", rows=tuple(_rows()))
    ctx = run_go2(exp, argv, budget="go2-walk")
    if ctx.skipped or ctx.planned:
        return 0
    multi = len(ctx.seeds) > 1
    done = {f"{row.label} seed {seed}" if multi else row.label: r
            for (row, seed), r in ctx.results.items()}
    if not done:
        print("go2_walk: no finished runs to draw", flush=True)
        return 0
    curve = curve_frame(done)
    base = os.path.join(ctx.out, "go2_walk")
    curve.to_csv(f"{base}.csv", index=False)
    budget = ctx.budget
    fig = _figure(curve, f"Go2-v0, scalarised PPO (basic reward), budget {budget.name}")
    fig.text(0.01, 0.005, f"{ctx.command}  |  budget {budget.name}, protocol {budget.protocol}, "
             f"B = {budget.steps('Go2-v0'):,} env steps per policy", fontsize=5, color="gray")
    save_as(fig, base)
    text = _summary(curve, ctx.command, budget.summary(),
                    {label: trained_to_limit(r) for label, r in done.items()})
    with open(f"{base}.md", "w") as fh:
        fh.write(text)
    print(text, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
