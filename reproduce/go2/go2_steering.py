"""Where PBMORL steered on the Go2 (issue 33, item 3): every evaluated policy of each PBMORL run
of a Go2 table, with the weight it trained under, its speed and whether it walks.

A Go2 table row scores one policy, the DM's choice from the EP. Whether the method *could* have
offered a walking policy is a question about the rest of the run: which weights translation gave
the slots (``extra["predictions"]``: the K tasks of every translation, exploitation keeping the
stored policy's weight, exploration moving it), and which of the evaluated policies moved. A
policy **walks** when its average speed is at least :data:`reproduce.go2.go2_experiments.WALK_SPEED`
(1.0 m/s) with every test episode surviving (the learning check's criterion).

Written beside the table (``<out>/<name>_pbmorl.*``):

- ``.csv``: one row per evaluation of a slot (a record's ``points``): row, seed, env steps per
  policy before it, iteration, slot, weight on the speed objective f1, speed (m/s), torque (N·m),
  survived fraction, walks;
- ``.md``: per run, the chosen policy, the fastest evaluated policy and the walking ones, the EP's
  speeds, and the mean training weight on f1 of the slots after seeding and of each translation's
  tasks (first and last translation, exploitation and exploration apart);
- ``.png``/``.pdf``: per run, the speed of every evaluated policy against env steps, coloured by
  its weight on f1, the EP and the chosen policy marked; below it each slot's weight on f1.
"""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from pbmorl.core.interface import RunResult  # noqa: E402
from reproduce.go2.go2_experiments import WALK_SPEED  # noqa: E402
from reproduce.report.figures import save_as  # noqa: E402

__all__ = ["steering_frame", "steering_summary", "write_steering"]

# ``ctx`` below is a :class:`reproduce.go2.go2_tables.Go2Context` (not imported: go2_tables calls
# this module, as it calls :mod:`reproduce.go2.go2_outputs`)

COLUMNS = ["row", "seed", "env_steps", "iteration", "slot", "w_speed", "speed", "torque",
           "survived", "walks"]


def _pbmorl_runs(ctx) -> list[tuple[str, int, RunResult]]:
    """(row name, seed, record) of each PBMORL run: the row's label with its preference (the
    three profiles of Table 1 share the label "PBMORL")."""
    return [(f"{row.label} ({row.paper_preference})" if row.paper_preference else row.label,
             seed, r) for (row, seed), r in ctx.results.items() if row.algorithm == "PBMORL"]


def _walks(speed: float, survived: float) -> bool:
    return bool(speed >= WALK_SPEED and survived >= 1.0)


def steering_frame(ctx) -> pd.DataFrame:
    """One row per evaluated slot of every PBMORL run of ``ctx`` (:data:`COLUMNS`); env steps
    are the training env steps per policy before the evaluation (the record's count over K)."""
    out = []
    for label, seed, r in _pbmorl_runs(ctx):
        K = max(1, len({p.slot for p in r.points}))
        for p in r.points:
            m = p.measures or {}
            speed, survived = float(m.get("speed", np.nan)), float(m.get("survived", np.nan))
            out.append({"row": label, "seed": seed, "env_steps": int(p.env_steps) // K,
                        "iteration": int(p.iteration), "slot": int(p.slot),
                        "w_speed": round(float(p.weight[0]), 6), "speed": speed,
                        "torque": float(m.get("torque", np.nan)), "survived": survived,
                        "walks": _walks(speed, survived)})
    return pd.DataFrame(out, columns=COLUMNS)


def _weights_line(r: RunResult) -> str:
    """The mean weight on f1 of each translation's tasks, first and last, by kind."""
    preds = r.extra.get("predictions") or []
    if not preds:
        return "no translation (no query was asked)"

    def mean_of(pred: dict, kind: str) -> str:
        ws = [t["weight"][0] for t in pred["tasks"] if t["kind"] == kind]
        return f"{np.mean(ws):.3f} ({len(ws)})" if ws else "—"

    first, last = preds[0], preds[-1]
    every = [t["weight"][0] for p in preds for t in p["tasks"]]
    return (f"{len(preds)} translations; mean weight on f1 over all their tasks "
            f"{np.mean(every):.3f}; "
            f"first (round {first['round']}): exploitation {mean_of(first, 'exploit')}, "
            f"exploration {mean_of(first, 'explore')}; last (round {last['round']}): "
            f"exploitation {mean_of(last, 'exploit')}, exploration {mean_of(last, 'explore')}")


def _run_lines(label: str, seed: int, r: RunResult, part: pd.DataFrame) -> list[str]:
    chosen = (r.extra.get("chosen") or {}).get("measures") or {}
    lines = [f"## {label}, seed {seed}", ""]
    if chosen:
        walk = "walks" if _walks(chosen["speed"], chosen["survived"]) else "does not walk"
        lines.append(f"- Chosen policy: {chosen['speed']:.3f} m/s, {chosen['torque']:.2f} N·m, "
                     f"survived {chosen['survived']:.3f}: **{walk}**.")
    if len(part) and part.speed.isna().all():
        lines.append(f"- None of the {len(part)} evaluated policies reports a speed.")
    elif len(part):
        best = part.loc[part.speed.idxmax()]  # NaN speeds skipped
        lines.append(f"- Fastest of {len(part)} evaluated policies: {best.speed:.3f} m/s "
                     f"(survived {best.survived:.3f}) at {int(best.env_steps):,} env steps per "
                     f"policy, slot {int(best.slot)}, weight on f1 {best.w_speed:.3f}.")
        walking = part[part.walks]
        lines.append(
            f"- Walking evaluations: {len(walking)} of {len(part)}" + (
                f", the first at {int(walking.env_steps.min()):,} env steps per policy; their "
                f"weights on f1 {walking.w_speed.min():.3f}–{walking.w_speed.max():.3f}."
                if len(walking) else "."))
        after = part[part.iteration >= int(r.extra.get("seeding_iterations", 0)) - 1]
        lines.append(f"- Mean training weight on f1 of the slots' evaluations from the end of "
                     f"seeding on: {after.w_speed.mean():.3f} (all evaluations "
                     f"{part.w_speed.mean():.3f}).")
    ep = r.extra.get("ep_measures") or []
    if ep:
        speeds = np.array([m["speed"] for m in ep])
        n_walk = sum(_walks(m["speed"], m["survived"]) for m in ep)
        lines.append(f"- EP: {len(ep)} policies, speeds {speeds.min():.3f} to {speeds.max():.3f} "
                     f"m/s, {n_walk} walking.")
    lines.append(f"- Translation: {_weights_line(r)}.")
    return lines + [""]


def steering_summary(ctx, frame: pd.DataFrame) -> str:
    """The Markdown report (module docstring), with the command."""
    lines = [f"# {ctx.exp.name}: where PBMORL steered", "", f"Command: `{ctx.command}`", "",
             f"A policy walks at ≥ {WALK_SPEED} m/s with every test episode surviving. "
             "Weights are on f1, the speed objective (f2: energy). Env steps are per policy.", ""]
    for label, seed, r in _pbmorl_runs(ctx):
        part = frame[(frame.row == label) & (frame.seed == seed)]
        lines += _run_lines(label, seed, r, part)
    return "\n".join(lines)


def _figure(ctx, frame: pd.DataFrame) -> plt.Figure:
    runs = _pbmorl_runs(ctx)
    fig, axes = plt.subplots(2, len(runs), figsize=(4.6 * len(runs), 6.2), squeeze=False,
                             sharex="col", layout="constrained")
    for j, (label, seed, r) in enumerate(runs):
        part = frame[(frame.row == label) & (frame.seed == seed)]
        top, bottom = axes[0, j], axes[1, j]
        x = part.env_steps / 1e6
        sc = top.scatter(x, part.speed, c=part.w_speed, cmap="viridis", vmin=0, vmax=1, s=6)
        top.axhline(WALK_SPEED, color="k", lw=0.8, ls="--")
        ep = r.extra.get("ep_measures") or []
        if ep:  # the EP's speeds at the end of the run
            end = part.env_steps.max() / 1e6
            top.scatter([end] * len(ep), [m["speed"] for m in ep], marker="_", s=80,
                        color="C3", label="EP (end)")
        chosen = (r.extra.get("chosen") or {}).get("measures")
        if chosen:
            top.scatter([part.env_steps.max() / 1e6], [chosen["speed"]], marker="*", s=120,
                        color="C1", edgecolor="k", label="chosen", zorder=3)
        top.set_title(f"{label}, seed {seed}", fontsize=9)
        top.set_ylabel("average speed (m/s)")
        top.legend(fontsize=7, loc="upper left")
        for slot, s in part.groupby("slot"):
            bottom.step(s.env_steps / 1e6, s.w_speed, where="post", lw=0.9, label=f"slot {slot}")
        bottom.set_ylim(-0.05, 1.05)
        bottom.set_ylabel("training weight on f1 (speed)")
        bottom.set_xlabel("training env steps per policy (millions)")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
    fig.colorbar(sc, ax=axes[0, :].tolist(), label="weight on f1 (speed)", shrink=0.9)
    fig.suptitle(f"{ctx.exp.name}: PBMORL's evaluated policies on {ctx.exp.task_id}, budget "
                 f"{ctx.budget.name}", fontsize=10)
    return fig


def write_steering(ctx) -> list[str]:
    """Write the three outputs for the PBMORL runs of ``ctx`` (none where it has none); returns
    the paths written."""
    if not _pbmorl_runs(ctx):
        return []
    frame = steering_frame(ctx)
    base = os.path.join(ctx.out, f"{ctx.exp.name}_pbmorl")
    frame.to_csv(f"{base}.csv", index=False)
    with open(f"{base}.md", "w") as fh:
        fh.write(steering_summary(ctx, frame))
    fig = _figure(ctx, frame)
    fig.text(0.01, 0.002, ctx.command, fontsize=5, color="gray")
    save_as(fig, base)
    return [f"{base}.csv", f"{base}.md", f"{base}.png", f"{base}.pdf"]
