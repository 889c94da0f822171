"""Fig. 2 of the paper (Go2): ``python -m reproduce.fig2 [--budget smoke|small|paper] [--seeds K]
[--no-run]``.

A: every policy of Table 1 in objective space (eq. 5's speed and energy objectives of the chosen
policy of each run, seed 0 marked, other seeds faded). B: offscreen snapshots of PBMORL's three
chosen policies at 0.5, 1, 2 and 4 s of a test run (:mod:`reproduce.go2.go2_render`). C: under the
moderate preference, PBMORL's final EP beside PGMORL's (seed 0), each one's best policy for the
moderate profile's utility ringed. The runs are Table 1's (shared records) and one PGMORL run.
"""

from __future__ import annotations

import os
import re

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is imported (reproduce.go2.go2_render)


import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pbmorl.core.go2_profiles import go2_utility  # noqa: E402
from pbmorl.core.snapshots import decode_policy  # noqa: E402
from reproduce.entry import go2_figure  # noqa: E402
from reproduce.go2.go2_experiments import get_go2_experiment  # noqa: E402
from reproduce.go2.go2_render import policy_frames  # noqa: E402
from reproduce.go2.go2_tables import Go2Context  # noqa: E402

EXPERIMENT = get_go2_experiment("fig2")
TIMES_S = (0.5, 1.0, 2.0, 4.0)
_STYLE = {"PBMORL": ("*", 180), "basic": ("o", 60), "complex": ("s", 60)}


def _name(policy: str | None) -> str:
    """``pi^{p_1}`` → ``π p1``."""
    m = re.fullmatch(r"pi\^\{(\w)_(\d+)\}", policy or "")
    return f"π {m.group(1)}{m.group(2)}" if m else (policy or "")


def _kind(label: str) -> str:
    return "PBMORL" if label.startswith("PBMORL") else label.split()[2]


def draw(ctx: Go2Context) -> plt.Figure:
    pb_rows = [r for r in ctx.exp.rows if r.algorithm == "PBMORL"]
    fig = plt.figure(figsize=(13, 9))
    grid = fig.add_gridspec(len(pb_rows), 1 + len(TIMES_S), width_ratios=[3.2] + [1] * len(TIMES_S))
    ax = fig.add_subplot(grid[:2, 0])
    colors = plt.get_cmap("tab10")
    for i, row in enumerate(r for r in ctx.exp.rows if r.algorithm != "PGMORL"):
        for seed in ctx.seeds:
            result = ctx.results.get((row, seed))
            if result is None or "chosen" not in result.extra:
                continue
            F = np.asarray(result.extra["chosen"]["objectives"])
            marker, size = _STYLE[_kind(row.label)]
            ax.scatter(F[0], F[1], marker=marker, s=size, color=colors(i % 10),
                       alpha=1.0 if seed == ctx.seeds[0] else 0.35, edgecolor="black",
                       linewidth=0.4, label=f"{_name(row.policy)}: "
                       f"{row.paper_preference or row.label.replace('Scalarized ', '')}"
                       if seed == ctx.seeds[0] else None)
            if seed == ctx.seeds[0] and row.policy:
                ax.annotate(_name(row.policy), F[:2], textcoords="offset points",
                            xytext=(4, 4), fontsize=7)
    ax.set_xlabel("speed objective f_v = Σ (v_x + 1) dt")
    ax.set_ylabel("energy objective f_e = Σ (5 − C_τ Στ²) dt")
    ax.set_title("A: Table 1's policies in objective space")
    ax.legend(fontsize=6, loc="best")
    _panel_c(fig.add_subplot(grid[2, 0]), ctx)
    for r, row in enumerate(pb_rows):
        result = ctx.results.get((row, ctx.seeds[0]))
        policy = (result.extra.get("chosen") or {}).get("policy") if result else None
        frames, note = ([], "no run") if policy is None else policy_frames(
            decode_policy(policy), TIMES_S, seed=0)
        for c, t in enumerate(TIMES_S):
            sub = fig.add_subplot(grid[r, 1 + c])
            sub.set_xticks([])
            sub.set_yticks([])
            if c < len(frames):
                sub.imshow(frames[c])
            elif c == len(frames):
                sub.text(0.5, 0.5, note, ha="center", va="center", fontsize=6, wrap=True,
                         transform=sub.transAxes)
            else:
                sub.axis("off")
            if r == 0:
                sub.set_title(f"B: t = {t:g} s", fontsize=8)
            if c == 0:
                sub.set_ylabel(row.paper_preference, fontsize=8)
    fig.suptitle(f"Go2 ({ctx.budget.name} budget): PBMORL vs scalarised PPO", fontsize=10)
    fig.tight_layout()
    return fig


def _panel_c(ax: plt.Axes, ctx: Go2Context) -> None:
    """PBMORL's EP (moderate profile) beside PGMORL's, best moderate utility ringed."""
    runs = {("PBMORL" if r.algorithm == "PBMORL" else "PGMORL"): ctx.results.get((r, ctx.seeds[0]))
            for r in ctx.exp.rows if r.algorithm == "PGMORL" or r.preference == "moderate"}
    for (name, result), color in zip(runs.items(), ("tab:orange", "tab:gray"), strict=True):
        if result is None or not len(result.ep_objectives):
            continue
        F = result.ep_objectives
        ax.scatter(F[:, 0], F[:, 1], s=16, color=color, label=f"{name} EP ({len(F)})")
        ms = result.extra.get("ep_measures") or []
        if len(ms) == len(F) and all(ms):
            u = [go2_utility("moderate", m["speed"], m["torque"], m["survived"]) for m in ms]
            best = F[int(np.argmax(u))]
            ax.scatter(*best[:2], s=120, facecolor="none", edgecolor=color, linewidth=1.5,
                       label=f"{name} best for moderate (u = {max(u):.2f})")
    ax.set_title("C: moderate preference: PBMORL vs PGMORL", fontsize=9)
    ax.set_xlabel("speed objective")
    ax.set_ylabel("energy objective")
    ax.legend(fontsize=6)


main = go2_figure(EXPERIMENT, draw, __name__)
