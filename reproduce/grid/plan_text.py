"""The plan as text (``--plan``): the grid's runs and env steps per column, the speed check's
measurements, each column's estimated core time, the runs left longest first, and the wall time
over this machine's workers and a Ray cluster's cores (:mod:`reproduce.grid.plan` computes)."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence

from reproduce.grid.plan import (
    PlannedRun,
    SpeedCheck,
    column_costs,
    schedule,
    speed_key,
)
from reproduce.grid.plan_estimate import estimate_note, estimate_s, factor
from reproduce.grid.store import RunSpec

__all__ = ["brief", "format_plan", "per_run_lines"]


def _hms(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def brief(name: str, runs: Sequence[PlannedRun]) -> str:
    """The short block printed before a grid starts: runs, done, env steps per column."""
    lines = [f"{name} plan: {len(runs)} runs, {sum(r.done for r in runs)} done (records "
             f"present, loaded), {sum(not r.done for r in runs)} to train"]
    for c in column_costs(runs):
        ks = "/".join(map(str, c.ks))
        bs = "/".join(f"{b:,}" for b in c.bs)
        lines.append(f"  {c.label}: {c.runs} runs ({c.done} done), K = {ks}, B = {bs}, "
                     f"{c.env_steps:,} training env steps ({c.pending_env_steps:,} to train)")
    return "\n".join(lines)


def format_plan(name: str, runs: Sequence[PlannedRun], check: SpeedCheck, workers: int,
                cores: int | None = None) -> str:
    """The whole plan: :func:`brief`, the speed check's measurements, each column's estimated
    core time and the estimated wall time over ``workers`` here and ``cores`` on Ray, each as
    low–high (test episodes as short as in the speed check – all at the horizon)."""
    low = [estimate_s(r, check, runs) for r in runs]
    high = [estimate_s(r, check, runs, full_eval=True) for r in runs]
    lines = [brief(name, runs), f"speed check ({check.seconds:.1f} s {check.where}):"]
    grid = {speed_key(r.spec, runs) for r in runs if not r.done}
    for key, s in sorted(check.speeds.items()):
        task, settings, K = key
        whose = ("the grid's runs" if key in grid else "the smoke probes") + ": " + (
            _settings(settings) or "task defaults")
        lines.append(f"  MOPPO {task}, K = {K} ({whose}): training {s.train_rate:,.0f} env "
                     f"steps/s, evaluation {s.eval_rate:,.0f} env steps/s, "
                     f"{s.eval_per_train():.2f} evaluation steps per training step "
                     f"({s.eval_per_train(True):.2f} at the horizon)")
    for (alg, kind), p in sorted(check.probes.items()):
        scale, share = factor(p, check, runs)
        lines.append(f"  {alg} ({kind}, probed on {p.spec.task_id}): {p.seconds:.1f} s, "
                     f"×{scale:.2f} MOPPO's time, ×{share:.2f} its evaluation share")
    per: dict[str, list[float]] = {}
    for r, lo, hi in zip(runs, low, high, strict=True):
        acc = per.setdefault(r.label, [0.0, 0.0])
        acc[0], acc[1] = acc[0] + lo, acc[1] + hi
    lines.append("estimated core time per column (test episodes as in the check – at the "
                 "horizon): " + "; ".join(f"{k} {_span(*v)}" for k, v in per.items()))
    lines += per_run_lines(runs, low, high, check.whole_machine,
                           {r.spec: estimate_note(r, check, runs) for r in runs})
    here = _span(schedule(low, workers)[0], schedule(high, workers)[0])
    lines.append(f"estimated wall time on this machine ({workers} worker(s)): {here} "
                 f"(total core time {_span(sum(low), sum(high))})")
    if cores is not None:
        ray = _span(schedule(low, cores)[0], schedule(high, cores)[0])
        lines.append(f"estimated wall time on a {cores}-core Ray cluster (one core a run, "
                     f"longest first): {ray}")
    return "\n".join(lines)


def _settings(settings: str) -> str:
    """MOPPO settings (JSON) as ``k=v`` pairs, without the thread count (the same for all)."""
    d = {k: v for k, v in json.loads(settings).items() if k != "torch_threads"}
    return ", ".join(f"{k}={v}" for k, v in sorted(d.items()))


def per_run_lines(runs: Sequence[PlannedRun], low: Sequence[float], high: Sequence[float],
                  whole_machine: bool = False,
                  notes: Mapping[RunSpec, str] | None = None) -> list[str]:
    """The pending runs, longest first, one line per (column, task, estimate, note): which
    preferences and seeds, and the estimate of each (low – high) on one core, or on the whole
    machine, followed by its note (:func:`reproduce.grid.plan_estimate.estimate_note`: where it
    comes from)."""
    notes = notes or {}
    groups: dict[tuple[str, str, float, float, str], list[PlannedRun]] = {}
    for r, lo, hi in zip(runs, low, high, strict=True):
        if not r.done:
            key = (r.label, r.spec.task_id, round(lo), round(hi), notes.get(r.spec, ""))
            groups.setdefault(key, []).append(r)
    if not groups:
        return ["no run left to train"]
    each = "the whole machine each" if whole_machine else "one core each"
    lines = [f"runs left, longest first ({each}; test episodes as in the check – at the "
             "horizon):"]
    for (label, task, lo, hi, note), rs in sorted(groups.items(),
                                                  key=lambda g: (-g[0][3], g[0][:2])):
        prefs = ",".join(dict.fromkeys(r.spec.preference for r in rs))
        seeds = ",".join(map(str, sorted({r.spec.seed for r in rs})))
        lines.append(f"  {label} {task} {prefs} seeds {seeds} ({len(rs)} run"
                     f"{'s' if len(rs) > 1 else ''}): {_span(lo, hi)} each{note}")
    return lines


def _span(low: float, high: float) -> str:
    """``h:mm:ss``, or ``low – high`` where they differ."""
    a, b = _hms(low), _hms(high)
    return a if a == b else f"{a} – {b}"
