"""A pending run's wall-time estimate from the plan's speed check and the records on this CPU
(:mod:`reproduce.grid.plan`'s module docstring gives the model): the algorithm factor of a probe,
the speed check's estimate, its calibration by the plan's finished runs, the measured wall times
of other seeds' records (:mod:`reproduce.grid.plan_history`), and the note ``--plan`` prints
beside each estimate."""

from __future__ import annotations

import statistics
from collections.abc import Sequence

import envs
from reproduce.grid import registry
from reproduce.grid.plan import PlannedRun, Probe, SpeedCheck, speed_key
from reproduce.grid.plan_history import finished_walls, record_history
from reproduce.grid.store import RunSpec

__all__ = ["factor", "attach_records", "estimate_s", "calibration", "calibration_scope",
           "estimate_note"]


def factor(probe: Probe | None, check: SpeedCheck, runs: Sequence[PlannedRun]
            ) -> tuple[float, float]:
    """(wall-time factor, evaluation share) of a probe against MOPPO of its K on its task."""
    if probe is None:
        return 1.0, 1.0
    speed = check.speeds[speed_key(probe.spec, runs)]
    share = (probe.eval_steps / max(probe.train_steps, 1)) / max(speed.eval_per_train(), 1e-9)
    moppo_s = speed.seconds(probe.train_steps, probe.eval_steps)
    return probe.seconds / max(moppo_s, 1e-9), share


def _evaluated_share(spec: RunSpec) -> float:
    return registry.evaluated_share(spec.algorithm, spec.task_id, spec.run_budget, spec.config)


def attach_records(check: SpeedCheck, runs: Sequence[PlannedRun], root: str) -> SpeedCheck:
    """Fill ``check.history`` and ``check.measured`` from the records under ``root`` made on this
    CPU (:mod:`reproduce.grid.plan_history`); returns ``check``."""
    check.history = record_history(runs, root)
    check.measured = finished_walls(runs, root)
    return check


def estimate_s(run: PlannedRun, check: SpeedCheck, runs: Sequence[PlannedRun],
               full_eval: bool = False) -> float:
    """The estimated wall seconds of ``run`` on one core, or on the whole machine where the
    check was made so (module docstring): test episodes as
    short as in the speed check, or (``full_eval``) all running to the horizon; 0 when done.
    A one-core run with measured siblings (``check.history``) gets their shortest wall time, or
    (``full_eval``) their longest; else the speed-check estimate times :func:`calibration`."""
    if run.done:
        return 0.0
    history = check.history.get(run.spec)
    if history and not check.whole_machine:  # measured siblings (module docstring)
        return history[-1] if full_eval else history[0]
    # one ratio for both figures (taken at the horizon), so that low stays at most high
    ratio = calibration(run.spec, check, runs, full_eval=True)
    return _speed_estimate(run.spec, check, runs, full_eval) * (1.0 if ratio is None
                                                               else ratio[0])


def calibration(spec: RunSpec, check: SpeedCheck, runs: Sequence[PlannedRun],
                full_eval: bool = False) -> tuple[float, int] | None:
    """(median of measured ÷ speed-check estimate, how many runs) over the plan's finished runs
    of the same algorithm, budget and protocol whose records were made on this CPU
    (``check.measured``) and whose MOPPO settings the check measured: those of the same task
    where there are any, else those of the algorithm's other tasks (:func:`calibration_scope`).
    None where there is none, or on a whole-machine check (module docstring)."""
    scope = calibration_scope(spec, check, runs)
    return None if scope is None else _median_ratio(scope[0], check, runs, full_eval)


def _median_ratio(finished: list[tuple[RunSpec, float]], check: SpeedCheck,
                  runs: Sequence[PlannedRun], full_eval: bool) -> tuple[float, int]:
    """(median of wall ÷ speed-check estimate, how many) over ``finished`` (spec, wall s)."""
    ratios = [wall / max(_speed_estimate(done, check, runs, full_eval), 1e-9)
              for done, wall in finished]
    return statistics.median(ratios), len(ratios)


def calibration_scope(spec: RunSpec, check: SpeedCheck, runs: Sequence[PlannedRun]
                      ) -> tuple[list[tuple[RunSpec, float]], bool] | None:
    """The finished runs (spec, wall s) that calibrate ``spec``'s estimate and whether they are
    of its task: the same algorithm, budget and protocol, on this CPU; its task's where any
    finished, else its other tasks'. Other algorithms never calibrate it: on one task the
    speed check's error differs by algorithm far more than by task. On MO-Hopper-v2 at the paper
    budget (Zen 4, one core each beside another run, 2026-12-24) measured ÷ estimated was 0.27
    for PBMORL and 0.48–0.59 for MORL-Adaptation, MORAL and MOMPO; META-MORL's first seed, put
    at 1:34–1:44 h by their median, had done 37 % of its steps after 66 min (the speed check
    alone: 3:04–3:43 h). None where there is none, or on a whole-machine check."""
    if check.whole_machine:
        return None
    mine = [(done, wall) for done, wall in check.measured.items()  # the few finished runs
            if (done.algorithm, done.budget, done.protocol) == (
                spec.algorithm, spec.budget, spec.protocol)
            and _probe_of(done, check) is not None and speed_key(done, runs) in check.speeds]
    same_task = [(done, wall) for done, wall in mine if done.task_id == spec.task_id]
    if same_task:
        return same_task, True
    return (mine, False) if mine else None


def estimate_note(run: PlannedRun, check: SpeedCheck, runs: Sequence[PlannedRun]) -> str:
    """Where a pending run's estimate comes from, for ``--plan``'s line: its siblings' records,
    a calibration, or (empty) the speed check alone."""
    if run.done or check.whole_machine:
        return ""
    n = len(check.history.get(run.spec, ()))
    if n:
        return (" (measured: the wall time of 1 other seed's record on this CPU)" if n == 1 else
                f" (measured: the wall times of {n} other seeds' records on this CPU)")
    scope = calibration_scope(run.spec, check, runs)
    if scope is None:
        return ""
    ratio = _median_ratio(scope[0], check, runs, full_eval=True)
    where = "this column, task and budget" if scope[1] else "this column and budget"
    return (f" (the speed check ×{ratio[0]:.2f}, as {ratio[1]} finished run"
            f"{'s' if ratio[1] > 1 else ''} of {where} on this CPU took)")


def _probe_of(spec: RunSpec, check: SpeedCheck) -> Probe | None:
    kind = envs.task_spec(spec.task_id).kind
    return check.probes.get((spec.algorithm, kind)) or next(
        (p for (a, _), p in check.probes.items() if a == spec.algorithm), None)


def _speed_estimate(spec: RunSpec, check: SpeedCheck, runs: Sequence[PlannedRun],
                    full_eval: bool) -> float:
    """The speed check's estimate of ``spec`` (module docstring), whether or not it has run."""
    probe = _probe_of(spec, check)
    scale, share = factor(probe, check, runs)
    if probe is not None:  # a run that evaluates at round ends only, against its probe
        share *= _evaluated_share(spec) / _evaluated_share(probe.spec)
    speed = check.speeds[speed_key(spec, runs)]
    train = spec.total_env_steps
    return scale * speed.seconds(train, train * share * speed.eval_per_train(full_eval))
