"""What a grid costs before it runs (issue 21, item 5): ``python -m reproduce.<name> --plan``.

The plan lists the grid's runs per column (K policies in parallel, the per-policy budget B, the
training env steps each run spends under the budget's protocol, :attr:`RunSpec.total_env_steps`),
counts the runs whose record is already present as done (they are loaded, not retrained), and
estimates the wall time of the rest from a short speed check on this machine:

The whole check runs on one core (a grid runs one run per core, and physics threads follow the
usable CPUs).

- **Task speed**: one real MOPPO iteration of K slots (the run's K, its MOPPO settings on its
  task), training and its evaluation timed apart: training env steps per second, evaluation env
  steps per second, and the evaluation steps per training step. K matters: batching K slots of
  few copies is much cheaper per step than one slot, of many copies hardly (the smoke budget's
  2 copies a slot against go2-walk's 256), so a factor measured at one K does not carry over.
- **Algorithm factor**: each algorithm of the pending runs runs once, for real
  (:func:`reproduce.grid.runner.execute`, no record written), as its column at the ``smoke`` budget
  on the cheapest task of each task kind it has (``probe``). Its factor is the probe's wall time
  over what MOPPO with the probe's K would take for the probe's training and evaluation steps there;
  its evaluation share is the probe's evaluation steps per training step over that MOPPO's.

A pending run on task t is then estimated as
``factor × (train / train_rate_t + eval / eval_rate_t)`` with ``train`` its training env steps and
``eval = train × share × eval-per-train_t`` (the algorithm's evaluation share moved to task t by
MOPPO's, and scaled by the run's share of evaluated iterations over its probe's,
:func:`reproduce.grid.registry.evaluated_share`: below 1 where PBMORL or PGMORL evaluate at round
or generation ends only). The speed check evaluates untrained policies, which fall early on tasks
that terminate (the Go2, Hopper, Walker2d, Ant, Humanoid), so the plan gives two figures:
evaluation episodes as short as in the check (``low``), and every test episode running to the
horizon (``high``, what policies that learned to walk or stand cost; on tasks that never terminate
early both agree).
**Measured history first** (:mod:`reproduce.grid.plan_history`): a pending run whose other
seeds' records were made on this CPU is estimated from their wall times; one without is the
speed check's estimate calibrated by the plan's finished runs of its algorithm and budget. The
estimates themselves are :mod:`reproduce.grid.plan_estimate`'s; this module measures.

Runs are scheduled longest-first over the workers (one core each): on this machine over
``--workers`` (default its usable CPUs), and with ``--cores N`` over an N-core Ray cluster too
(Graham's LPT rule, makespan at most 4/3 of the optimum; Graham 1969, "Bounds on
multiprocessing timing anomalies").
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import envs
from reproduce.grid import registry
from reproduce.grid.idle_cpu import idlest_cpu
from reproduce.grid.store import RecordStore, RunSpec

__all__ = ["PlannedRun", "ColumnCost", "Speed", "Probe", "SpeedCheck", "plan_runs",
           "column_costs", "moppo_speed", "speed_check", "one_core", "schedule", "speed_key"]

CHECK_S = 10.0  # the speed check's time box (seconds); a probe started before it ends finishes


@dataclass(frozen=True)
class PlannedRun:
    """One run of the grid: its column (or Go2 row) ``label``, its ``spec``, the same column at
    the smoke budget (``probe``, what the speed check runs) and whether its record is present."""

    label: str
    spec: RunSpec
    probe: RunSpec
    done: bool = False


@dataclass(frozen=True)
class ColumnCost:
    """A column's runs: how many, how many done, its K and B values and its training env steps
    (all runs, and the runs still to train)."""

    label: str
    algorithm: str
    runs: int
    done: int
    ks: tuple[int, ...]
    bs: tuple[int, ...]
    env_steps: int
    pending_env_steps: int


@dataclass(frozen=True)
class Speed:
    """One measured MOPPO iteration of ``K`` slots on ``task``: training and evaluation each
    timed (seconds) with their env steps, and ``full_eval_steps``, the evaluation steps of
    policies whose every test episode runs to the horizon (K × episodes × horizon)."""

    task: str
    K: int
    train_seconds: float
    train_steps: int
    eval_seconds: float
    eval_steps: int
    full_eval_steps: int

    @property
    def train_rate(self) -> float:
        """Training env steps per second."""
        return self.train_steps / max(self.train_seconds, 1e-9)

    @property
    def eval_rate(self) -> float:
        """Evaluation env steps per second (the training rate where none were measured)."""
        if self.eval_steps == 0:
            return self.train_rate
        return self.eval_steps / max(self.eval_seconds, 1e-9)

    def eval_per_train(self, full: bool = False) -> float:
        """Evaluation env steps per training step: as measured, or (``full``) at the horizon."""
        return (self.full_eval_steps if full else self.eval_steps) / max(self.train_steps, 1)

    def seconds(self, train: float, evals: float) -> float:
        """MOPPO's wall seconds for ``train`` training and ``evals`` evaluation env steps."""
        return train / self.train_rate + evals / self.eval_rate


@dataclass(frozen=True)
class Probe:
    """One real run of an algorithm (its smoke-budget spec) and what it cost."""

    spec: RunSpec
    seconds: float
    train_steps: int
    eval_steps: int


@dataclass
class SpeedCheck:
    """The speed check's measurements: MOPPO per (task, MOPPO settings, K) and a probe per
    (algorithm, task kind); ``seconds`` it took."""

    speeds: dict[tuple[str, str, int], Speed] = field(default_factory=dict)
    probes: dict[tuple[str, str], Probe] = field(default_factory=dict)
    seconds: float = 0.0
    whole_machine: bool = False  # measured as a --whole-machine grid runs, not on one core
    # per pending run: the wall times (s) of its other seeds' records made on this CPU
    history: dict[RunSpec, tuple[float, ...]] = field(default_factory=dict)
    # per finished run of the plan: its record's wall time (s), where made on this CPU
    measured: dict[RunSpec, float] = field(default_factory=dict)

    @property
    def where(self) -> str:
        """Where the check ran, in words."""
        return ("on the whole machine (every usable CPU, update in 2 threads)"
                if self.whole_machine else "on one core of this machine")


def plan_runs(items: Sequence[tuple[str, RunSpec, RunSpec]], root: str) -> list[PlannedRun]:
    """The grid's unique runs (first label wins) from (label, spec, probe) triples, each marked
    done when its record file is present under ``root``."""
    store, seen = RecordStore(root), {}
    for label, spec, probe in items:
        if spec not in seen:
            seen[spec] = PlannedRun(label, spec, probe, os.path.exists(store.path(spec)))
    return list(seen.values())


def column_costs(runs: Sequence[PlannedRun]) -> list[ColumnCost]:
    """One :class:`ColumnCost` per label, in the grid's order."""
    out: dict[str, list[PlannedRun]] = {}
    for r in runs:
        out.setdefault(r.label, []).append(r)
    costs = []
    for label, rs in out.items():
        ks = sorted({registry.parallel_policies(r.spec.algorithm, r.spec.task_id, r.spec.config)
                     for r in rs})
        costs.append(ColumnCost(label, rs[0].spec.algorithm, len(rs), sum(r.done for r in rs),
                                tuple(ks), tuple(sorted({r.spec.env_steps for r in rs})),
                                sum(r.spec.total_env_steps for r in rs),
                                sum(r.spec.total_env_steps for r in rs if not r.done)))
    return costs


def _moppo_of(spec: RunSpec, runs: Sequence[PlannedRun]) -> dict:
    """The MOPPO settings a spec trains with: its own, else (MOIA, PD-MORL) another run's on
    the same task, else the task defaults."""
    if "moppo" in spec.config:
        return dict(spec.config["moppo"])
    for r in runs:
        if r.spec.task_id == spec.task_id and "moppo" in r.spec.config:
            return dict(r.spec.config["moppo"])
    return {}


def speed_key(spec: RunSpec, runs: Sequence[PlannedRun]) -> tuple[str, str, int]:
    """(task, MOPPO settings as JSON, K): what a spec's MOPPO speed is measured with."""
    K = registry.parallel_policies(spec.algorithm, spec.task_id, spec.config)
    return spec.task_id, json.dumps(_moppo_of(spec, runs), sort_keys=True), K


def moppo_speed(task: str, moppo: dict, K: int = 1, seed: int = 0) -> Speed:
    """Time one MOPPO iteration of ``K`` slots (all on the first objective) on ``task`` with the
    MOPPO overrides ``moppo``: its training, then its evaluation; the trainer's construction is
    not timed."""
    import numpy as np
    import torch

    from pbmorl.core.moppo import MOPPO, MOPPOConfig

    spec = envs.task_spec(task)
    cfg = MOPPOConfig(**moppo).resolve(task)
    before = torch.get_num_threads()
    torch.set_num_threads(cfg.torch_threads or 1)
    try:
        trainer = MOPPO(task, np.tile(np.eye(spec.n_obj)[:1], (K, 1)), cfg, seed=seed,
                        total_iterations=1)
        t0 = time.perf_counter()
        trainer.train_iteration()
        t1 = time.perf_counter()
        _, eval_steps = trainer.evaluate()
        t2 = time.perf_counter()
    finally:
        torch.set_num_threads(before)
    return Speed(task, K, t1 - t0, int(trainer.steps_per_iteration), t2 - t1, int(eval_steps),
                 K * int(cfg.eval_episodes) * int(spec.horizon))


def _probe_tasks(runs: Sequence[PlannedRun], check: SpeedCheck) -> list[tuple[tuple[str, str],
                                                                              RunSpec]]:
    """Per (algorithm, task kind) of the pending runs: the probe spec on the kind's cheapest task
    (fewest measured MOPPO seconds per training step, evaluation included). Every algorithm's
    cheapest probe comes first, then the other kinds', each group cheapest first."""
    best: dict[tuple[str, str], tuple[float, RunSpec]] = {}
    for r in runs:
        if r.done:
            continue
        speed = check.speeds[speed_key(r.spec, runs)]
        cost = speed.seconds(1.0, speed.eval_per_train())
        key = (r.spec.algorithm, envs.task_spec(r.spec.task_id).kind)
        if key not in best or cost < best[key][0]:
            best[key] = (cost, r.probe)
    order = sorted(best, key=lambda k: best[k][0])
    first = {k[0]: k for k in reversed(order)}  # each algorithm's cheapest pair
    ranked = [k for k in order if first[k[0]] == k] + [k for k in order if first[k[0]] != k]
    return [(k, best[k][1]) for k in ranked]


@contextmanager
def one_core() -> Iterator[None]:
    """Run the body on one CPU, as a grid's worker does: the grid runs one run per core, so a run
    measured on two cores would look up to twice as fast as it runs there (physics threads
    follow the usable CPUs). The CPU is the idlest this process may use
    (:func:`reproduce.grid.idle_cpu.idlest_cpu`), so that a busy process on a fixed first CPU
    does not halve the measured speed. No-op where affinity is not supported."""
    try:
        allowed = os.sched_getaffinity(0)
    except AttributeError:  # not on Linux
        yield
        return
    os.sched_setaffinity(0, {idlest_cpu(allowed)})
    try:
        yield
    finally:
        os.sched_setaffinity(0, allowed)


def speed_check(runs: Sequence[PlannedRun], seconds: float = CHECK_S,
                whole_machine: bool = False) -> SpeedCheck:
    """Measure MOPPO on every (task, settings, K) of the pending runs, then probe each
    (algorithm, task kind): every algorithm's cheapest pair, then the others, fastest first,
    until ``seconds`` have passed since the probes began (an unprobed pair borrows its
    algorithm's other probe); all on one core (:func:`one_core`), or, with ``whole_machine``,
    as such a grid runs: on every usable CPU with MOPPO's update in two threads
    (:mod:`pbmorl.core.moppo.execution`)."""
    if whole_machine:
        from pbmorl.core.moppo.execution import updating_in_threads, whole_machine_update_threads

        with updating_in_threads(whole_machine_update_threads()):
            return _speed_check(runs, seconds, whole_machine=True)
    with one_core():
        return _speed_check(runs, seconds)


def _speed_check(runs: Sequence[PlannedRun], seconds: float,
                 whole_machine: bool = False) -> SpeedCheck:
    from reproduce.grid.runner import execute

    t0, check = time.perf_counter(), SpeedCheck(whole_machine=whole_machine)
    pending = [r for r in runs if not r.done]
    for r in pending + [_as_planned(r) for r in pending]:
        key = speed_key(r.spec, runs)
        if key not in check.speeds:
            check.speeds[key] = moppo_speed(key[0], json.loads(key[1]), key[2])
    algorithms = len({r.spec.algorithm for r in pending})
    t_probes = time.perf_counter()
    for i, (key, spec) in enumerate(_probe_tasks(runs, check)):
        # each algorithm's cheapest probe (the first ones) always runs; the rest in the time box
        if i >= algorithms and time.perf_counter() - t_probes > seconds:
            break
        t1 = time.perf_counter()
        result = execute(spec, whole_machine=whole_machine)
        check.probes[key] = Probe(spec, time.perf_counter() - t1, int(result.train_env_steps),
                                  int(result.eval_env_steps))
    check.seconds = time.perf_counter() - t0
    return check


def _as_planned(run: PlannedRun) -> PlannedRun:
    """The probe of ``run`` as a planned run of its own (its MOPPO settings are measured too)."""
    return PlannedRun(run.label, run.probe, run.probe)


def schedule(durations: Sequence[float], cores: int) -> tuple[float, list[list[int]]]:
    """Longest-first (LPT) over ``cores`` workers: each job, longest first (ties in input order),
    goes to the worker that frees first (lowest index on ties). Returns the makespan and each
    worker's job indices.

    Raises:
        ValueError: ``cores`` below 1.
    """
    if cores < 1:
        raise ValueError(f"cores must be >= 1, got {cores}")
    loads, jobs = [0.0] * cores, [[] for _ in range(cores)]
    for i in sorted(range(len(durations)), key=lambda j: -durations[j]):
        w = min(range(cores), key=lambda c: loads[c])
        loads[w] += durations[i]
        jobs[w].append(i)
    return max(loads), jobs
