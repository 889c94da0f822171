"""The random streams of a MOPPO trainer: one seed for all slots, or one seed per slot.

With one seed s (every run of the suite), the slots share the streams of that seed: torch's
generator seeded s (initialisation, then minibatch permutations), numpy's
``default_rng(SeedSequence([s, 1]))`` (action noise), env copy i seeded s + i and evaluation
copy j of every slot seeded s + 1,000,003 + j.

With one seed s_k per slot, slot k gets exactly the streams a one-slot trainer seeded s_k has:
its own torch generator, its own numpy generator (the noise of its rows), its copies seeded
s_k + i and its evaluation copies s_k + 1,000,003 + j. Independent runs of one task (seeds of a
grid cell) then train side by side as slots of one batched trainer, each with its own parameters,
normalisers, optimiser state and streams, and give the numbers of the separate runs
(``tests/test_moppo_streams.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

__all__ = ["EVAL_SEED_OFFSET", "SlotNormal", "Streams", "make_streams"]

EVAL_SEED_OFFSET = 1_000_003  # evaluation copies draw from a stream apart from training's


class SlotNormal:
    """Standard normal draws of shape (K, ...) whose row k comes from slot k's own generator,
    as a one-slot trainer draws its (1, ...) noise (the interface of ``Generator.standard_normal``
    that :meth:`PolicyPopulation.act_np` uses)."""

    def __init__(self, rngs: Sequence[np.random.Generator]) -> None:
        self.rngs = list(rngs)

    def standard_normal(self, size: tuple[int, ...], dtype: type = np.float64) -> np.ndarray:
        if size[0] != len(self.rngs):
            raise ValueError(f"draws for {size[0]} slots from {len(self.rngs)} generators")
        return np.stack([r.standard_normal(size[1:], dtype=dtype) for r in self.rngs])


@dataclass
class Streams:
    """A trainer's random streams (module docstring).

    Attributes:
        seeds: one seed, or one per slot.
        generator: torch's generator of slot 0 (of all slots with one seed).
        slot_generators: one torch generator per slot (with one seed per slot), else None.
        rng: numpy's noise source: a ``Generator``, or a :class:`SlotNormal`.
    """

    seeds: list[int]
    generator: torch.Generator
    slot_generators: list[torch.Generator] | None
    rng: np.random.Generator | SlotNormal

    @property
    def per_slot(self) -> bool:
        """Whether every slot has its own seed."""
        return self.slot_generators is not None

    def init_generators(self, K: int) -> list[torch.Generator]:
        """The generator that initialises each of the K slots."""
        return self.slot_generators or [self.generator] * K

    def copy_seeds(self, n: int) -> list[int] | None:
        """Seeds of the K × n training copies (None: the simulator's own, seed + i)."""
        if not self.per_slot:
            return None
        return [s + i for s in self.seeds for i in range(n)]

    def eval_seeds(self, eval_seed: int | None) -> int | list[int]:
        """The evaluation copies' seed (one for every slot) or seeds (one per slot)."""
        if eval_seed is not None:
            return int(eval_seed)
        if not self.per_slot:
            return self.seeds[0] + EVAL_SEED_OFFSET
        return [s + EVAL_SEED_OFFSET for s in self.seeds]


def make_streams(seed: int | Sequence[int], K: int) -> Streams:
    """The streams of ``seed``: an int, or a sequence of K ints (one per slot)."""
    seeds = [int(s) for s in np.atleast_1d(np.asarray(seed, dtype=np.int64))]
    if len(seeds) not in (1, K) or (np.ndim(seed) == 1 and len(seeds) != K):
        raise ValueError(f"seed must be an int or one seed per slot ({K}), got {seed!r}")

    def numpy_rng(s: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence([s, 1]))

    if np.ndim(seed) == 0 or K == 1:
        return Streams(seeds[:1], torch.Generator().manual_seed(seeds[0]), None,
                       numpy_rng(seeds[0]))
    gens = [torch.Generator().manual_seed(s) for s in seeds]
    return Streams(seeds, gens[0], gens, SlotNormal([numpy_rng(s) for s in seeds]))
