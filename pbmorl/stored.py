"""PBMORL's population Π_c: stored policies from every iteration, kept by PGMORL's performance
buffers, from which translation restores its next tasks into the trainer's slots.

The authors' code (``morl/population.py``: ``Population.update`` then ``preference_learning``)
keeps, after every round, the union of the old population and every new offspring (one per MOPPO
iteration and task) filtered by the performance buffers, and starts the next round's tasks from
those stored samples (each a deep copy of the actor-critic with its normalisers). Here an entry's
payload is a :meth:`~pbmorl.core.moppo.MOPPO.snapshot` (parameters, observation and return
normalisers, Adam state, weight) with the policy's id; snapshots are taken only for points the
buffers admit, and the buffers bound the population (2 per direction: at most 200 for m = 2, 420 for
m = 3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pbmorl.core.buffers import PerformanceBuffers
from pbmorl.core.moppo import MOPPO
from pbmorl.translate import Task

__all__ = ["StoredPolicy", "StoredPopulation"]


@dataclass(frozen=True)
class StoredPolicy:
    """A candidate of translation: objective vector F (m,), weight (m,), policy id, snapshot."""

    objectives: np.ndarray
    weight: np.ndarray
    policy: int
    snapshot: dict[str, Any]


class StoredPopulation:
    """The buffers' stored policies of one run.

    Args:
        m: number of objectives. size, n_directions: the buffers' (PGMORL's 2 and 100).
    """

    def __init__(self, m: int, size: int = 2, n_directions: int = 100) -> None:
        self.buffers = PerformanceBuffers(m, size, n_directions)

    def __len__(self) -> int:
        return len(self.buffers)

    def offer(self, trainer: MOPPO, objectives: np.ndarray, lineage: np.ndarray) -> int:
        """Offer every slot's policy as just evaluated, F (K, m) and ids (K,); returns how many
        entered the buffers."""
        kept = 0
        for k in range(trainer.K):
            def payload(k: int = k) -> StoredPolicy:
                return StoredPolicy(np.array(objectives[k], dtype=float),
                                    trainer.weights[k].copy(), int(lineage[k]),
                                    trainer.snapshot(k))
            kept += self.buffers.insert(objectives[k], payload)
        return kept

    def candidates(self, trainer: MOPPO, objectives: np.ndarray,
                   lineage: np.ndarray) -> list[StoredPolicy]:
        """Π_c: the stored policies; while they are fewer than the K slots (early, or where
        objectives are not positive, which the buffers ignore), the live slots' current
        policies not stored already are added, so translation always has K candidates."""
        out = [payload for _F, payload in self.buffers.entries()]
        if len(out) < trainer.K:
            stored = {(p.policy, tuple(p.objectives)) for p in out}
            for k in range(trainer.K):
                key = (int(lineage[k]), tuple(float(x) for x in objectives[k]))
                if key not in stored and len(out) < trainer.K:
                    out.append(StoredPolicy(np.array(objectives[k], dtype=float),
                                            trainer.weights[k].copy(), int(lineage[k]),
                                            trainer.snapshot(k)))
        return out

    @staticmethod
    def apply(trainer: MOPPO, tasks: list[Task], candidates: list[StoredPolicy],
              lineage: np.ndarray, next_id: int) -> int:
        """Slot j takes task j: the source's stored state (parameters, normalisers, optimiser)
        restored into it, then the task's weight. An exploitation task continues its source's
        id (unless an earlier slot already took it); an exploration task is a new policy.
        Updates ``lineage`` in place and returns the next free id."""
        if len(tasks) != trainer.K:
            raise ValueError(f"{len(tasks)} tasks for {trainer.K} slots")
        taken: set[int] = set()
        for slot, task in enumerate(tasks):
            source = candidates[task.source]
            trainer.restore(slot, source.snapshot)
            trainer.set_weight(slot, task.weight)
            if task.kind == "exploit" and source.policy not in taken:
                lineage[slot] = source.policy
            else:
                lineage[slot] = next_id
                next_id += 1
            taken.add(int(lineage[slot]))
        return next_id
