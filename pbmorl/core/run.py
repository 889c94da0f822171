"""The skeleton every algorithm's ``run`` shares.

An algorithm's ``run`` is: coerce its config, look up the task, turn the budget into MOPPO
iterations (:func:`iterations_for`), build the trainer and a
:class:`~pbmorl.core.recording.RunRecorder`, then loop ``trainer.step()`` → :func:`record_step`
inside :func:`stops_keep_partial`, which turns a stop (a diverged loss, the DM closing the session,
Ctrl-C) into a :class:`~pbmorl.core.interface.RunStoppedError` carrying everything recorded so far,
and closes the progress bar (:func:`progress_bar`) however the loop ends. :func:`train_recorded`
is that loop for a run whose every step is recorded alike (RA, PGMORL's phases, a toy peer).

A checkpointed run (:mod:`pbmorl.core.checkpoint`) keeps what its loop needs in one picklable
state object (a :class:`RunState`, or the algorithm's own :class:`Resumable` class): the
trainer, the recorder, the algorithm's own parts and the loop position. :func:`resume_or_start`
loads it from the checkpoint or builds it afresh; :func:`resumable_range` loops over the units of
work from the saved position and offers the state to the checkpoint after each
(:func:`save_point` where only some steps end a unit); the progress bar
(:func:`resumed_bar`) and closures such as ``slot_snapshots(...)`` are not pickled and are
remade after loading.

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

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

from tqdm import tqdm

from pbmorl.core.decision import checkpointable
from pbmorl.core.progress import progress_bar
from pbmorl.core.recording import STOPS, RunRecorder, SlotSnapshot, slot_snapshots

if TYPE_CHECKING:
    from pbmorl.core.checkpoint import Checkpoint
    from pbmorl.core.moppo import MOPPO
    from pbmorl.core.moppo.results import IterationResult

__all__ = ["iterations_for", "progress_bar", "stops_keep_partial", "record_step",
           "train_recorded", "train_unrecorded", "Resumable", "RunState", "resume_or_start",
           "resumable_range", "save_point", "resumed_bar", "checkpoint_for", "train_resumable",
           "checkpointed_units"]

S = TypeVar("S")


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


def train_unrecorded(trainer: MOPPO, rec: RunRecorder, bar: tqdm | None = None) -> None:
    """One MOPPO iteration of every slot without an evaluation: train, count its env steps in
    ``rec``, advance ``bar`` one unit."""
    trainer.train_iteration()
    rec.train_env_steps += trainer.steps_per_iteration
    if bar is not None:
        bar.update()


def train_recorded(trainer: MOPPO, rec: RunRecorder, iterations: int, *, first: int = 0,
                   bar: tqdm | None = None, snapshot: SlotSnapshot | None = None,
                   evaluate_all: bool = True) -> IterationResult:
    """``iterations`` (>= 1) MOPPO steps, each recorded by :func:`record_step` at iteration
    ``first``, ``first + 1``, … and offered to the EP (keeping policies by ``snapshot``);
    ``bar`` advances one unit a step. With ``evaluate_all=False`` only the last step evaluates
    (and is recorded and offered); the others train only, their env steps counted. Returns the
    last step."""
    if iterations < 1:
        raise ValueError(f"train_recorded needs at least one iteration, got {iterations}")
    for i in range(iterations):
        if not evaluate_all and i < iterations - 1:
            train_unrecorded(trainer, rec, bar)
            continue
        step = trainer.step()
        record_step(rec, step, first + i, snapshot=snapshot)
        if bar is not None:
            bar.update()
            bar.set_postfix(env_steps=rec.train_env_steps, ep=len(rec.archive))
    return step


class Resumable:
    """A checkpointed run's state object: its pickle leaves out the attributes named in
    ``transient`` (the progress bar, closures such as ``slot_snapshots(...)``), which come back
    as None and are remade by the run after loading."""

    transient: ClassVar[tuple[str, ...]] = ("bar", "keep")

    def __getstate__(self) -> dict[str, Any]:
        return {k: None if k in self.transient else v for k, v in self.__dict__.items()}


@dataclass(eq=False)
class RunState(Resumable):
    """The state of a checkpointed run whose loop is one kind of unit (an iteration, a
    generation).

    Attributes:
        rec: the recorder (points, EP, queries, step counts, wall time spent so far).
        trainer: the learner (e.g. a MOPPO with its parameters, normalisers, optimiser, RNG
            streams and simulator states) or whatever the loop steps.
        parts: the algorithm's own picklable parts by name (RNG streams, a posterior, the
            decision maker, loop variables).
        position: units of work done; a resumed loop starts with the next.
        bar, keep: the progress bar and the recorder's slot snapshots (not pickled).
    """

    rec: RunRecorder
    trainer: Any = None
    parts: dict[str, Any] = field(default_factory=dict)
    position: int = 0
    bar: Any = None
    keep: SlotSnapshot | None = None


def checkpoint_for(checkpoint: Checkpoint | None, decision_maker: Any) -> Checkpoint | None:
    """``checkpoint``, or None where ``decision_maker`` may not be pickled (``checkpointable =
    False``: the browser page's live session replays its answers instead)."""
    return None if decision_maker is not None and not checkpointable(decision_maker) else checkpoint


def resume_or_start(checkpoint: Checkpoint | None, start: Callable[[], S]) -> S:
    """The state ``checkpoint`` holds (a killed run's, to go on from), else ``start()``'s."""
    state = checkpoint.load() if checkpoint is not None else None
    return start() if state is None else state


def save_point(state: Any, position: int, checkpoint: Checkpoint | None,
               attr: str = "position") -> None:
    """The end of a unit of work: ``state.<attr>`` becomes ``position`` (the next unit) and the
    state is offered to ``checkpoint`` (saved when due)."""
    setattr(state, attr, position)
    if checkpoint is not None:
        checkpoint.maybe_save(state)


def resumable_range(state: Any, stop: int, checkpoint: Checkpoint | None,
                    attr: str = "position") -> Iterator[int]:
    """``range(state.<attr>, stop)``, each index a unit of work: after the loop body of index
    i, :func:`save_point` with i + 1, so a resumed run starts with the unit after the last
    saved one."""
    for i in range(getattr(state, attr), stop):
        yield i
        save_point(state, i + 1, checkpoint, attr)


def resumed_bar(total: int, desc: str, enabled: bool, done: int, unit: str = "it") -> tqdm:
    """:func:`progress_bar` standing at ``done`` of ``total`` units (a resumed run's)."""
    bar = progress_bar(total, desc, enabled, unit)
    if done:
        bar.update(done)
    return bar


@contextmanager
def checkpointed_units(state: Any, stop: int, checkpoint: Checkpoint | None, desc: str,
                       progress: bool, *, bar_total: int | None = None,
                       bar_done: int | None = None, unit: str = "it",
                       rec: RunRecorder | None = None) -> Iterator[Iterator[int]]:
    """A resumable run's loop over its units of work, in one ``with``: ``state.bar`` is the
    progress bar standing where the state is (:func:`resumed_bar`: ``bar_total`` units, default
    ``stop``; ``bar_done`` of them done, default ``state.position``), the body runs under
    :func:`stops_keep_partial` (of ``rec``, default ``state.rec``), and the value is
    :func:`resumable_range` from ``state.position`` to ``stop``, saving after each unit.

    Usage: ``with checkpointed_units(st, n, checkpoint, "MORAL …", progress) as units:
    for it in units: …``."""
    done = state.position if bar_done is None else bar_done
    state.bar = resumed_bar(stop if bar_total is None else bar_total, desc, progress, done, unit)
    with stops_keep_partial(state.rec if rec is None else rec, state.bar):
        yield resumable_range(state, stop, checkpoint)


def train_resumable(st: RunState, iterations: int, checkpoint: Checkpoint | None, desc: str,
                    progress: bool, env_options: dict[str, Any] | None = None) -> None:
    """:func:`train_recorded` of ``st.trainer`` (a MOPPO) for ``iterations`` iterations in all,
    each a unit of work (:func:`resumable_range`) from ``st.position``; the progress bar and the
    EP's slot snapshots (over ``env_options``, the trainer's simulator options) are remade
    first, and a stop keeps the partial record (:func:`stops_keep_partial`)."""
    st.keep = slot_snapshots(st.trainer, env_options)
    st.bar = resumed_bar(iterations, desc, progress, st.position)
    with stops_keep_partial(st.rec, st.bar):
        for it in resumable_range(st, iterations, checkpoint):
            train_recorded(st.trainer, st.rec, 1, first=it, bar=st.bar, snapshot=st.keep)
