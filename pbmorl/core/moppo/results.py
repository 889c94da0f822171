"""What a MOPPO iteration hands back: its result, its rollout, and the error that stops a run
whose loss or actions became non-finite."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pbmorl.core.moppo.rollout import RolloutBuffer
from pbmorl.core.moppo.update import UpdateStats

__all__ = ["MOPPODivergedError", "IterationResult", "Rollout"]


class MOPPODivergedError(FloatingPointError):
    """A PPO loss or a policy's actions became non-finite; the message names the task, the slots
    and the iteration."""

    def __init__(self, task_id: str, slots: list[int], iteration: int,
                 what: str = "PPO loss") -> None:
        super().__init__(f"{task_id}: non-finite {what} in slot(s) {slots} at iteration "
                         f"{iteration}; the run stops here")
        self.task_id, self.slots, self.iteration = task_id, slots, iteration


@dataclass(frozen=True)
class IterationResult:
    """One MOPPO iteration of every slot followed by their evaluation.

    Attributes:
        iteration: index of the iteration just completed (0-based).
        objectives: (K, m) evaluated objective vectors after the update.
        weights: (K, m) the weights the slots trained on.
        train_env_steps, eval_env_steps: steps this iteration used.
        stats: per-slot update statistics.
        measures: the task's evaluation measures, name → (K,) (the Go2's speed, torque and
            survived share; empty for the other tasks; see :mod:`pbmorl.core.moppo.evaluate`).
    """

    iteration: int
    objectives: np.ndarray
    weights: np.ndarray
    train_env_steps: int
    eval_env_steps: int
    stats: UpdateStats
    measures: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class Rollout:
    """One iteration's collected transitions with their per-objective targets, as
    :meth:`MOPPO.update` receives them.

    Attributes:
        buffer: the transitions, (T, K, n, ...) (its ``obs`` are the network inputs, with the
            conditioning inputs; ``next_obs`` is kept when the trainer was built with
            ``keep_next_obs``).
        advantages, returns: (T, K, n, m) per-objective GAE and returns in normalised units.
        episodes_before: (K,) each slot's ended-episode count before this rollout.
    """

    buffer: RolloutBuffer
    advantages: np.ndarray
    returns: np.ndarray
    episodes_before: np.ndarray
