"""Bookkeeping shared by the population-based algorithms: every evaluated policy is recorded and
offered to the EP, env steps are counted, and a :class:`RunResult` is built at the end (or when a
run stops early, with everything evaluated so far)."""

from __future__ import annotations

import time
from dataclasses import asdict, is_dataclass
from typing import Any

import numpy as np

from pbmorl.archive import ParetoArchive
from pbmorl.decision import DecisionMakerStopped
from pbmorl.interface import Budget, EvaluatedPoint, RunResult, RunStoppedError
from pbmorl.moppo.population import MOPPODivergedError

__all__ = ["RunRecorder", "STOPS"]

# what ends a run early: a non-finite loss or policy, the DM closing the session, Ctrl-C
STOPS = (MOPPODivergedError, DecisionMakerStopped, KeyboardInterrupt)


class RunRecorder:
    """Collects the evaluated points, the EP and the step counts of one run.

    The EP keeps points with a negative component by default (method.md lists PGMORL's dropping of
    them among the reference code's defects); PGMORL-lite opts out, as PGMORL's own EP does.
    """

    def __init__(self, algorithm: str, task_id: str, seed: int, budget: Budget, config: Any,
                 m: int, allow_negative: bool = True) -> None:
        self.algorithm, self.task_id, self.seed, self.budget = algorithm, task_id, seed, budget
        self.config = asdict(config) if is_dataclass(config) else dict(config or {})
        self.archive = ParetoArchive(m, allow_negative=allow_negative)
        self.points: list[EvaluatedPoint] = []
        self.queries: list[dict[str, Any]] = []
        self.extra: dict[str, Any] = {}
        self.train_env_steps = 0
        self.eval_env_steps = 0
        self._t0 = time.perf_counter()

    def record(self, objectives: np.ndarray, weights: np.ndarray, iteration: int,
               eval_env_steps: int, offer: bool = True,
               tags: list[dict] | None = None,
               measures: dict[str, np.ndarray] | None = None) -> None:
        """Record an evaluation of K slots, (K, m) objectives and weights, after training;
        ``offer`` the points to the EP too (PBMORL's EP ignores its seeding phase).
        ``measures`` (name → (K,), the evaluator's) are kept with each point and EP member."""
        self.eval_env_steps += int(eval_env_steps)
        per_slot: list[dict[str, float] | None] = [None] * len(objectives)
        if measures:
            per_slot = [{name: float(v[k]) for name, v in measures.items()}
                        for k in range(len(objectives))]
        for k, (f, w) in enumerate(zip(objectives, weights, strict=True)):
            self.points.append(EvaluatedPoint(tuple(map(float, f)), tuple(map(float, w)),
                                              self.train_env_steps, iteration, k, per_slot[k]))
        if offer:
            if measures:
                base = tags if tags is not None else [{} for _ in range(len(objectives))]
                tags = [{**t, "measures": ms} for t, ms in zip(base, per_slot, strict=True)]
            self.archive.offer(objectives, weights, tags)

    def stopped(self, err: BaseException) -> RunStoppedError:
        """The error to raise for an early stop, carrying the partial result."""
        if isinstance(err, MOPPODivergedError):
            return RunStoppedError(str(err), self.result("diverged", str(err)))
        msg = str(err) or type(err).__name__
        return RunStoppedError(f"stopped: {msg}", self.result("interrupted", msg))

    def result(self, status: str = "ok", message: str = "") -> RunResult:
        extra = dict(self.extra)
        if any("measures" in t for t in self.archive.tags):  # the EP's, in EP order
            extra["ep_measures"] = [t.get("measures") for t in self.archive.tags]
        return RunResult(
            algorithm=self.algorithm, task_id=self.task_id, seed=self.seed, budget=self.budget,
            config=self.config, ep_objectives=self.archive.objectives.copy(),
            ep_weights=self.archive.weights.copy(), points=list(self.points),
            queries=list(self.queries), train_env_steps=self.train_env_steps,
            eval_env_steps=self.eval_env_steps, wall_time_s=time.perf_counter() - self._t0,
            status=status, message=message, extra=extra,
        )
