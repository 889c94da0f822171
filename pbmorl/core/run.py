"""The skeleton every algorithm's ``run`` shares.

An algorithm's ``run`` is: coerce its config, look up the task, turn the budget into MOPPO
iterations (:func:`iterations_for`), build the trainer and a
:class:`~pbmorl.core.recording.RunRecorder`, then loop ``trainer.step()`` → :func:`record_step`
inside :func:`stops_keep_partial`, which turns a stop (a diverged loss, the DM closing the session,
Ctrl-C) into a :class:`~pbmorl.core.interface.RunStoppedError` carrying everything recorded so far,
and closes the progress bar (:func:`progress_bar`) however the loop ends. :func:`train_recorded`
is that loop for a run whose every step is recorded alike (RA, PGMORL's phases, a toy peer).

Typical use::

    iterations = iterations_for(self.name, task_id, budget.total(1), cfg.batch_size)
    trainer = MOPPO(task_id, weights, cfg, seed=seed, total_iterations=iterations)
    rec = RunRecorder(self.name, task_id, seed, budget, config, m)
    bar = progress_bar(iterations, f"{self.name} {task_id} seed {seed}", progress)
    with stops_keep_partial(rec, bar):
        for it in range(iterations):
            record_step(rec, trainer.step(), it)
            bar.update()
    return rec.result()
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from tqdm import tqdm

from pbmorl.core.recording import STOPS, RunRecorder, SlotSnapshot

if TYPE_CHECKING:
    from pbmorl.core.moppo import MOPPO
    from pbmorl.core.moppo.population import IterationResult

__all__ = ["iterations_for", "progress_bar", "stops_keep_partial", "record_step",
           "train_recorded"]


def iterations_for(algorithm: str, task_id: str, env_steps: int, steps_per_iteration: int,
                   what: str = "one MOPPO iteration", *, spent: int = 0) -> int:
    """Whole iterations of ``steps_per_iteration`` env steps that ``env_steps`` pays for.

    Args:
        algorithm, task_id: named in the error.
        env_steps: the steps this phase may spend (e.g. ``budget.total(K)``).
        steps_per_iteration: env steps one iteration takes (K slots × the MOPPO batch).
        what: what one iteration is, for the error (e.g. ``"one rollout of all 6 tasks"``).
        spent: env steps the run spends before its iterations (MOIA's initial population);
            the iterations get ``env_steps - spent``.

    Raises:
        ValueError: fewer than one iteration fits, worded the same for every algorithm.
    """
    if steps_per_iteration < 1:
        raise ValueError(f"{algorithm} on {task_id}: an iteration must take at least one env "
                         f"step, got {steps_per_iteration}")
    iterations = (int(env_steps) - int(spent)) // int(steps_per_iteration)
    if iterations < 1:
        after = f" after the {int(spent):,} steps spent before it" if spent else ""
        raise ValueError(f"{algorithm} on {task_id}: budget {int(env_steps):,} env steps is "
                         f"smaller than one rollout ({what}: {int(steps_per_iteration):,} "
                         f"steps){after}")
    return iterations


def progress_bar(total: int, desc: str, enabled: bool, unit: str = "it") -> tqdm:
    """A tqdm bar of ``total`` units (silent when not ``enabled``); close it with
    :func:`stops_keep_partial` or ``bar.close()``."""
    return tqdm(total=total, desc=desc, disable=not enabled, unit=unit)


@contextmanager
def stops_keep_partial(rec: RunRecorder, bar: tqdm | None = None) -> Iterator[RunRecorder]:
    """Run the body; a stop (:data:`~pbmorl.core.recording.STOPS`) becomes the recorder's
    :meth:`~pbmorl.core.recording.RunRecorder.stopped` error with the partial record, and ``bar``
    is closed however the body ends."""
    try:
        yield rec
    except STOPS as err:  # a clean stop keeps everything recorded so far
        raise rec.stopped(err) from err
    finally:
        if bar is not None:
            bar.close()


def record_step(rec: RunRecorder, step: IterationResult, iteration: int, *, offer: bool = True,
                snapshot: SlotSnapshot | None = None,
                tags: list[dict[str, Any]] | None = None) -> None:
    """Count a MOPPO step's training env steps and record its evaluation (K slots) at
    ``iteration``: objectives, weights, evaluation steps and measures; ``offer`` the points to
    the EP, keeping each admitted point's policy when ``snapshot`` is given."""
    rec.train_env_steps += step.train_env_steps
    rec.record(step.objectives, step.weights, iteration, step.eval_env_steps, offer=offer,
               tags=tags, measures=step.measures, snapshot=snapshot)


def train_recorded(trainer: MOPPO, rec: RunRecorder, iterations: int, *, first: int = 0,
                   bar: tqdm | None = None,
                   snapshot: SlotSnapshot | None = None) -> IterationResult:
    """``iterations`` (>= 1) MOPPO steps, each recorded by :func:`record_step` at iteration
    ``first``, ``first + 1``, … and offered to the EP (keeping policies by ``snapshot``);
    ``bar`` advances one unit a step. Returns the last step."""
    if iterations < 1:
        raise ValueError(f"train_recorded needs at least one iteration, got {iterations}")
    for i in range(iterations):
        step = trainer.step()
        record_step(rec, step, first + i, snapshot=snapshot)
        if bar is not None:
            bar.update()
            bar.set_postfix(env_steps=rec.train_env_steps, ep=len(rec.archive))
    return step
