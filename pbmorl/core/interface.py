"""The interface every algorithm of the suite implements, and the record a run returns.

A run takes a task id, a budget (training env steps of all policies together, method.md
"Budget"), a seed, an optional decision maker and a config dataclass, and returns a
:class:`RunResult`. Results round-trip through JSON exactly (floats are written with ``repr``
precision), so stored records reproduce tables bit for bit.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

__all__ = ["Budget", "EvaluatedPoint", "RunResult", "Algorithm", "AlgorithmBase", "RunStoppedError"]

RESULT_FORMAT = "pbmorl-run-v1"


@dataclass(frozen=True)
class Budget:
    """Training budget of a run.

    Attributes:
        env_steps: training env steps of all policies together (the suite's reading); with
            ``per_task`` the reference code's reading: env steps per task.
        per_task: count the budget per task instead of in total.
    """

    env_steps: int
    per_task: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.env_steps, bool) or not isinstance(self.env_steps, int | np.integer):
            raise TypeError(f"Budget.env_steps must be an int, got {self.env_steps!r}")
        if self.env_steps < 1:
            raise ValueError(f"Budget.env_steps must be >= 1, got {self.env_steps}")

    def total(self, num_tasks: int) -> int:
        """Total training env steps for ``num_tasks`` tasks."""
        return self.env_steps * num_tasks if self.per_task else self.env_steps


@dataclass(frozen=True)
class EvaluatedPoint:
    """One evaluated policy: its objective vector after ``env_steps`` training steps of the run.

    Attributes:
        objectives: F(π), (m,). weight: the weight it trained on, (m,).
        env_steps: training env steps of the run when it was evaluated.
        iteration: the run's iteration. slot: the population slot.
        measures: the task's evaluation measures of this policy (the Go2's ``speed`` in m/s,
            ``torque`` in N·m, ``survived``; :mod:`pbmorl.core.moppo.evaluate`), None elsewhere.
    """

    objectives: tuple[float, ...]
    weight: tuple[float, ...]
    env_steps: int
    iteration: int
    slot: int
    measures: dict[str, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        if self.measures is None:  # records of tasks without measures keep their old form
            del d["measures"]
        return d


@dataclass
class RunResult:
    """What a run returns and what the runner stores.

    Attributes:
        algorithm, task_id, seed: identify the run. budget: its budget.
        config: the algorithm's config as a plain dict.
        ep_objectives, ep_weights: the output set Π (the final EP), (n, m) each.
        points: every evaluated policy, in order.
        queries: the decision-maker queries (empty for a-posteriori methods).
        train_env_steps, eval_env_steps: steps used, counted separately.
        wall_time_s: seconds of the whole run.
        status: ``"ok"``, ``"diverged"`` (a non-finite loss stopped it) or ``"interrupted"``.
        message: why a run stopped early.
        extra: algorithm-specific data (e.g. the GP's predictions per round).
        policies: in memory only, never serialised (``to_dict``/``to_json`` leave it out, so
            records stay byte-identical): per EP member, in ``ep_objectives`` order, the arrays
            of its policy (a MOPPO slot snapshot, :func:`pbmorl.core.recording.slot_snapshots`) or
            None where none was kept; None when the run kept none.
            :meth:`reproduce.grid.store.RecordStore.save` writes them beside the record
            (``<record>.policies.npz``); a loaded record has None.
    """

    algorithm: str
    task_id: str
    seed: int
    budget: Budget
    config: dict[str, Any]
    ep_objectives: np.ndarray
    ep_weights: np.ndarray
    points: list[EvaluatedPoint] = field(default_factory=list)
    queries: list[dict[str, Any]] = field(default_factory=list)
    train_env_steps: int = 0
    eval_env_steps: int = 0
    wall_time_s: float = 0.0
    status: str = "ok"
    message: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    policies: list[dict[str, np.ndarray] | None] | None = field(default=None, repr=False,
                                                                 compare=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": RESULT_FORMAT,
            "algorithm": self.algorithm, "task_id": self.task_id, "seed": self.seed,
            "budget": asdict(self.budget), "config": self.config,
            "ep_objectives": np.asarray(self.ep_objectives, dtype=float).tolist(),
            "ep_weights": np.asarray(self.ep_weights, dtype=float).tolist(),
            "points": [p.to_dict() for p in self.points], "queries": self.queries,
            "train_env_steps": self.train_env_steps, "eval_env_steps": self.eval_env_steps,
            "wall_time_s": self.wall_time_s, "status": self.status, "message": self.message,
            "extra": self.extra,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RunResult:
        if d.get("format") != RESULT_FORMAT:
            raise ValueError(f"not a {RESULT_FORMAT} record (format={d.get('format')!r})")
        m = len(d["points"][0]["objectives"]) if d["points"] else None

        def arr(x: list) -> np.ndarray:
            a = np.asarray(x, dtype=np.float64)
            return a.reshape(0, m or 0) if a.size == 0 else a

        return cls(
            algorithm=d["algorithm"], task_id=d["task_id"], seed=int(d["seed"]),
            budget=Budget(**d["budget"]), config=d["config"],
            ep_objectives=arr(d["ep_objectives"]), ep_weights=arr(d["ep_weights"]),
            points=[EvaluatedPoint(tuple(p["objectives"]), tuple(p["weight"]),
                                   int(p["env_steps"]), int(p["iteration"]), int(p["slot"]),
                                   p.get("measures"))
                    for p in d["points"]],
            queries=list(d["queries"]), train_env_steps=int(d["train_env_steps"]),
            eval_env_steps=int(d["eval_env_steps"]), wall_time_s=float(d["wall_time_s"]),
            status=d["status"], message=d["message"], extra=dict(d["extra"]),
        )

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    @classmethod
    def from_json(cls, text: str) -> RunResult:
        return cls.from_dict(json.loads(text))

    def save(self, path: str | os.PathLike) -> None:
        """Write atomically: a temporary file in the same folder, then a rename."""
        from pbmorl.core.atomic import atomic_write
        text = self.to_json()
        atomic_write(path, lambda fh: fh.write(text))

    @classmethod
    def load(cls, path: str | os.PathLike) -> RunResult:
        with open(path) as fh:
            return cls.from_json(fh.read())


class RunStoppedError(RuntimeError):
    """A run stopped early (non-finite loss, interruption); ``result`` holds everything so far."""

    def __init__(self, message: str, result: RunResult) -> None:
        super().__init__(message)
        self.result = result


@runtime_checkable
class Algorithm(Protocol):
    """An algorithm of the suite. ``config_class`` is its config dataclass."""

    name: str
    config_class: type

    def run(self, task_id: str, budget: Budget, seed: int, decision_maker: Any = None,
            config: Any = None, progress: bool = True) -> RunResult:
        """Run once; raises :class:`RunStoppedError` (with the partial result) on early stop."""
        ...


class AlgorithmBase:
    """What every algorithm class of the suite declares about itself, checked when it is defined.

    Class attributes:
        name: the name the paper's tables print (``"PBMORL"``, ``"META-MORL"``).
        config_class: its config dataclass (a ``moppo`` field makes it a MOPPO learner).
        task_kinds: the task kinds (``envs.task_spec(t).kind``) it runs on in the paper's
            experiments; None: every kind.
        a_posteriori: its output set does not depend on the decision maker (it runs once per
            task and seed, and the set is scored for every preference).
        queries: it asks the decision maker ``n_queries`` questions (a query budget).
        parallel: it trains K policies in parallel, K the Das–Dennis count of its
            ``weight_divisions`` (H = 5: 6 for m = 2, 21 for m = 3); under the paper's protocol
            each is charged the per-policy budget.
        checkpoints: its ``run`` takes ``checkpoint=`` (a :class:`~pbmorl.core.checkpoint.
            Checkpoint`): it saves its state at the end of units of work and resumes from a
            saved one, giving the record an uninterrupted run gives.
    """

    name: ClassVar[str]
    config_class: ClassVar[type]
    task_kinds: ClassVar[frozenset[str] | None] = None
    a_posteriori: ClassVar[bool] = False
    queries: ClassVar[bool] = False
    parallel: ClassVar[bool] = False
    checkpoints: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        name = cls.__dict__.get("name", getattr(cls, "name", None))
        if not isinstance(name, str) or not name:
            raise TypeError(f"{cls.__qualname__} must declare a non-empty str ``name``")
        if not is_dataclass(getattr(cls, "config_class", None)):
            raise TypeError(f"{cls.__qualname__}.config_class must be a dataclass")
        kinds = cls.task_kinds
        if kinds is not None and not (isinstance(kinds, frozenset) and kinds
                                      and all(isinstance(k, str) for k in kinds)):
            raise TypeError(f"{cls.__qualname__}.task_kinds must be None or a non-empty "
                            f"frozenset of str, got {kinds!r}")
        for flag in ("a_posteriori", "queries", "parallel", "checkpoints"):
            if not isinstance(getattr(cls, flag), bool):
                raise TypeError(f"{cls.__qualname__}.{flag} must be a bool")
        if not callable(getattr(cls, "run", None)):
            raise TypeError(f"{cls.__qualname__} must define run()")

    @classmethod
    def uses_moppo(cls) -> bool:
        """Whether its config has a ``moppo`` part (it learns with MOPPO)."""
        return "moppo" in {f.name for f in fields(cls.config_class)}

    @classmethod
    def applies_to(cls, kind: str) -> bool:
        """Whether it runs on tasks of ``kind`` in the paper's experiments."""
        return cls.task_kinds is None or kind in cls.task_kinds

    @classmethod
    def parallel_policies(cls, n_obj: int, config: dict[str, Any] | None = None) -> int:
        """K, the policies it trains in parallel on a task with ``n_obj`` objectives under
        ``config`` (plain overrides): the Das–Dennis count for a parallel method, else 1."""
        if not cls.parallel:
            return 1
        from pbmorl.core.weights import das_dennis
        return len(das_dennis(n_obj, int((config or {}).get("weight_divisions", 5))))

    @classmethod
    def evaluated_share(cls, task_id: str, budget: Budget,
                        config: dict[str, Any] | None = None) -> float:
        """The share of its MOPPO iterations after which a run evaluates its policies, in
        (0, 1]: 1 (every iteration) unless its config evaluates less often (PBMORL's
        ``evaluation="round"``, PGMORL's ``"generation"``). ``--plan`` scales its estimate of a
        run's evaluation steps by it."""
        return 1.0
