"""Decision makers: the interface a person or a simulation answers through.

A decision maker compares two objective vectors, ``compare(F1, F2)``, and answers
:class:`Answer.BETTER` (F1 preferred), :class:`Answer.WORSE` (F2 preferred) or
:class:`Answer.INDIFFERENT`. PBMORL only ever sees these three answers; a simulated DM answers by
a hidden utility (method.md "Decision makers"), a human through the console here or, later, the
browser (:mod:`pbmorl.interactive`).

A decision maker that sets ``wants_context = True`` and has ``receive_context(ctx)`` is also given
a :class:`QueryContext` before each ``compare`` and once at the end of the run; every other
decision maker (the simulated and console ones) sees only the two vectors, exactly as before.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum
from typing import IO, Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Answer", "DecisionMaker", "SimulatedDM", "ConsoleDM", "DecisionMakerStopped",
           "prefers_objective", "fuzzy_preference", "ObjectiveUtility", "LinearUtility", "ask",
           "a_priori_weights", "QueryContext", "wants_context",
           "checkpointable", "final_choice"]


class Answer(IntEnum):
    """The three answers; the integer value is the comparison outcome of the preference data."""

    BETTER = 1
    WORSE = -1
    INDIFFERENT = 0


class DecisionMakerStopped(RuntimeError):
    """The decision maker ended the session (e.g. end of input); the run stops cleanly."""


@runtime_checkable
class DecisionMaker(Protocol):
    def compare(self, F1: np.ndarray, F2: np.ndarray) -> Answer:
        """Compare two objective vectors (m,): BETTER if F1 is preferred."""
        ...


@dataclass
class QueryContext:
    """What a context-aware decision maker is told besides the two vectors (see the module doc).

    Attributes:
        task_id: the task. pair: the two objective vectors about to be compared, or None for the
            final context given when the run ends.
        query_index: queries asked before this one. n_queries: the run's query budget q.
        env_steps: training env steps so far.
        ep: the current EP's objective vectors (n, m).
        ep_mean, ep_var: the preference model's predictions on ``ep`` (None before its first fit).
        snapshots: ``MOPPO.snapshot`` of the policy behind each vector of ``pair`` and ``ep``,
            keyed by the vector as a tuple of floats.
        obs_clip, norm_eps: the observation normaliser's settings (to run a snapshot).
        measures: the evaluation measures (the Go2's speed, torque, survived) of the policy
            behind each vector of ``pair`` and ``ep``, keyed like ``snapshots``; empty for tasks
            without measures.
    """

    task_id: str
    pair: tuple[np.ndarray, np.ndarray] | None
    query_index: int
    n_queries: int
    env_steps: int
    ep: np.ndarray
    ep_mean: np.ndarray | None = None
    ep_var: np.ndarray | None = None
    snapshots: dict[tuple[float, ...], dict[str, Any]] = field(default_factory=dict)
    obs_clip: float = 10.0
    norm_eps: float = 1e-8
    measures: dict[tuple[float, ...], dict[str, float]] = field(default_factory=dict)

    def snapshot(self, F: np.ndarray) -> dict[str, Any] | None:
        """The snapshot of the policy with objective vector F, if known."""
        return self.snapshots.get(tuple(float(x) for x in np.asarray(F)))


def wants_context(dm: object) -> bool:
    """Whether ``dm`` asked for :class:`QueryContext` (``wants_context`` true and a
    ``receive_context`` method)."""
    return getattr(dm, "wants_context", False) is True and callable(
        getattr(dm, "receive_context", None))


def checkpointable(dm: object) -> bool:
    """Whether a run may pickle ``dm`` into its checkpoints: true unless it sets
    ``checkpointable = False`` (a live session, such as the browser page, replays its logged
    answers instead of being restored)."""
    return getattr(dm, "checkpointable", True) is not False


def final_choice(dm: object) -> dict[str, Any] | None:
    """The policy ``dm`` chose from the final context (its ``choice``: the Go2 profiles), or None.
    The run puts it into its record (``extra["chosen"]``), so a resumed run reports the choice of
    the checkpoint's copy of the decision maker."""
    choice = getattr(dm, "choice", None)
    return choice if isinstance(choice, dict) else None


def ask(dm: DecisionMaker, F1: np.ndarray, F2: np.ndarray) -> Answer:
    """Query ``dm`` and check its answer; anything but the three answers is an error."""
    F1, F2 = np.asarray(F1, dtype=np.float64), np.asarray(F2, dtype=np.float64)
    if F1.shape != F2.shape or F1.ndim != 1:
        raise ValueError(f"compare needs two objective vectors of one shape, got {F1.shape}, "
                         f"{F2.shape}")
    if not (np.isfinite(F1).all() and np.isfinite(F2).all()):
        raise ValueError("compare needs finite objective vectors")
    answer = dm.compare(F1, F2)
    if isinstance(answer, Answer):
        return answer
    if isinstance(answer, int | np.integer) and not isinstance(answer, bool) and answer in (
            -1, 0, 1):
        return Answer(int(answer))
    raise TypeError(f"{type(dm).__name__}.compare returned {answer!r}; expected an Answer "
                    "(BETTER, WORSE or INDIFFERENT)")


class ObjectiveUtility:
    """u(F) = F_i: the DM who prefers objective i (golden hyperplane f_i = g, App. C.5).

    A class rather than a closure so that a simulated DM pickles (run checkpoints).
    ``linear_weights`` (the index i: e_i) is read by :func:`a_priori_weights`."""

    def __init__(self, i: int) -> None:
        self.i = int(i)
        self.linear_weights = self.i
        self.__name__ = f"prefers_f{self.i + 1}"

    def __call__(self, F: np.ndarray) -> np.ndarray:
        return np.asarray(F, dtype=np.float64)[..., self.i]


class LinearUtility:
    """u(F) = w·F (a fuzzy preference, App. D.5); picklable, ``linear_weights`` = w."""

    def __init__(self, weights: np.ndarray) -> None:
        w = np.asarray(weights, dtype=np.float64)
        if w.ndim != 1 or (w < 0).any() or not np.isclose(w.sum(), 1.0):
            raise ValueError(f"fuzzy preference weights must be non-negative and sum to 1, "
                             f"got {w}")
        self.linear_weights = w.copy()
        self.__name__ = f"fuzzy_{'_'.join(f'{x:g}' for x in w)}"

    def __call__(self, F: np.ndarray) -> np.ndarray:
        return np.asarray(F, dtype=np.float64) @ self.linear_weights


def prefers_objective(i: int) -> ObjectiveUtility:
    """Utility u(F) = F_i: the DM who prefers objective i (golden hyperplane f_i = g, App. C.5)."""
    return ObjectiveUtility(i)


def fuzzy_preference(weights: np.ndarray) -> LinearUtility:
    """Utility u(F) = w·F, e.g. w = (0.7, 0.3): the fuzzy preferences of App. D.5."""
    return LinearUtility(weights)


class SimulatedDM:
    """Answers by a hidden utility.

    Indifferent when |u(F1) − u(F2)| ≤ ``tie_margin`` × the spread (max − min) of the utilities of
    every vector it has been shown; with ``noise`` > 0 each utility is perturbed by
    N(0, (noise × spread)²) before comparing (probit answer noise, for robustness studies).

    Args:
        utility: maps (..., m) objective vectors to utilities.
        tie_margin: relative indifference margin (0 disables indifference).
        noise: relative answer noise.
        seed: seeds the noise.
    """

    def __init__(self, utility: Callable[[np.ndarray], np.ndarray], tie_margin: float = 0.01,
                 noise: float = 0.0, seed: int = 0) -> None:
        if tie_margin < 0 or noise < 0:
            raise ValueError("tie_margin and noise must be >= 0")
        self.utility, self.tie_margin, self.noise = utility, float(tie_margin), float(noise)
        self._rng = np.random.default_rng(seed)
        self._lo, self._hi = np.inf, -np.inf
        self.n_queries = 0

    def compare(self, F1: np.ndarray, F2: np.ndarray) -> Answer:
        u1, u2 = float(self.utility(F1)), float(self.utility(F2))
        self._lo, self._hi = min(self._lo, u1, u2), max(self._hi, u1, u2)
        spread = self._hi - self._lo
        self.n_queries += 1
        if self.noise > 0 and spread > 0:
            u1 += self._rng.normal(0.0, self.noise * spread)
            u2 += self._rng.normal(0.0, self.noise * spread)
        if abs(u1 - u2) <= self.tie_margin * spread:
            return Answer.INDIFFERENT
        return Answer.BETTER if u1 > u2 else Answer.WORSE


class ConsoleDM:
    """A person answering at the terminal: shows both vectors, reads 1, 2 or =.

    Malformed input is asked again; end of input raises :class:`DecisionMakerStopped`, which the
    algorithm turns into a clean stop with everything so far kept.

    Args:
        names: objective names shown beside the values.
        stdin, stdout: streams (default the process's).
    """

    PROMPT = "Which policy do you prefer? [1] first, [2] second, [=] indifferent: "

    def __init__(self, names: tuple[str, ...] | None = None, stdin: IO[str] | None = None,
                 stdout: IO[str] | None = None) -> None:
        self.names = names
        self.stdin, self.stdout = stdin or sys.stdin, stdout or sys.stdout
        self.n_queries = 0

    def _show(self, label: str, F: np.ndarray) -> str:
        names = self.names or tuple(f"f{i + 1}" for i in range(len(F)))
        return f"  policy {label}: " + ", ".join(f"{n} = {v:.4g}"
                                                  for n, v in zip(names, F, strict=True))

    def compare(self, F1: np.ndarray, F2: np.ndarray) -> Answer:
        self.n_queries += 1
        print(f"\nQuery {self.n_queries}", file=self.stdout)
        print(self._show("1", F1), file=self.stdout)
        print(self._show("2", F2), file=self.stdout)
        while True:
            print(self.PROMPT, end="", file=self.stdout, flush=True)
            line = self.stdin.readline()
            if line == "":
                raise DecisionMakerStopped("end of input at the console")
            reply = line.strip()
            if reply == "1":
                return Answer.BETTER
            if reply == "2":
                return Answer.WORSE
            if reply == "=":
                return Answer.INDIFFERENT
            print(f"  please type 1, 2 or = (got {reply!r})", file=self.stdout)


def a_priori_weights(dm: object, m: int, floor: float = 0.05) -> np.ndarray:
    """The weights an a-priori method receives from a simulated DM with a linear utility
    (baselines.md §0): "prefers f_i" is e_i, a fuzzy preference its w; each weight is floored at
    ``floor`` and the vector renormalised, so that no method degenerates at a simplex vertex.

    Raises:
        ValueError: the decision maker has no linear utility to read weights from.
    """
    utility = getattr(dm, "utility", None)
    lw = getattr(utility, "linear_weights", None)
    if lw is None:
        raise ValueError("a-priori methods need a simulated DM with a linear utility "
                         "(prefers_objective or fuzzy_preference)")
    w = np.zeros(m)
    if np.ndim(lw) == 0:
        w[int(lw)] = 1.0
    else:
        w[:] = lw
    w = np.maximum(w, floor)
    return w / w.sum()
