"""Bookkeeping shared by the population-based algorithms: every evaluated policy is recorded and
offered to the EP, env steps are counted, and a :class:`RunResult` is built at the end (or when a
run stops early, with everything evaluated so far).

**EP policies.** Given a way to snapshot a slot (:func:`slot_snapshots` of the trainer), the
recorder keeps the policy of every point the EP admits, taken right after the evaluation that
produced the point; it lives in the member's tag, so it leaves the EP with the member (dominated
later, PBMORL's pruning) and memory stays bounded by the EP's size. Only admitted points are
snapshotted. A kept policy is the slot's :meth:`~pbmorl.core.moppo.MOPPO.snapshot` without the Adam
moments (``adam/*``: two thirds of it, not needed to run or evaluate the policy; ``adam_steps``
stays in ``meta``), plus ``source`` (JSON: the simulator options and the evaluation protocol's
seed and episode count) and, for a conditioned policy, ``eval/condition``. :func:`restore_policy`
loads one into a trainer's slot (with a fresh optimiser state). :meth:`RunRecorder.result` hands
them over as :attr:`RunResult.policies`, which the record store writes beside the record.

What each algorithm keeps: every EP member's MOPPO policy for PBMORL (and its variants), RA,
PGMORL(-lite), MOMPO, MORAL, META-MORL (the meta-phase policies, then the fine-tuned one) and
MORL-Adaptation (its one conditioned network, with the DM's weight as ``eval/condition``);
Scalarized PPO its one output policy (trained on a scalar reward: ``source`` records the
simulator options, and the evaluation's, the task's objectives). Nothing for MOIA (open-loop
action schedules, no policy network) and PD-MORL (TD3 actor-critics, not MOPPO slots): their
records get no policies file.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from dataclasses import MISSING, asdict, fields, is_dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pbmorl.core.archive import ParetoArchive
from pbmorl.core.decision import DecisionMakerStopped
from pbmorl.core.interface import Budget, EvaluatedPoint, RunResult, RunStoppedError
from pbmorl.core.moppo.results import MOPPODivergedError

if TYPE_CHECKING:
    from pbmorl.core.moppo import MOPPO

__all__ = ["RunRecorder", "WHEN_SET", "recorded_config", "STOPS", "SlotSnapshot",
           "slot_snapshots", "restore_policy", "POLICY_TAG"]

# what ends a run early: a non-finite loss or policy, the DM closing the session, Ctrl-C
STOPS = (MOPPODivergedError, DecisionMakerStopped, KeyboardInterrupt)

SlotSnapshot = Callable[[int], dict[str, np.ndarray]]  # slot k → its policy's arrays
POLICY_TAG = "policy_state"  # the EP tag holding a member's policy arrays
_OPTIMIZER = "adam/"  # snapshot keys not kept (the optimiser moments)


def slot_snapshots(trainer: MOPPO, env_options: Mapping[str, Any] | None = None,
                   eval_env_options: Mapping[str, Any] | None = None) -> SlotSnapshot:
    """How the recorder snapshots slot k of ``trainer`` (see the module docstring).

    Args:
        trainer: the MOPPO whose slots the recorded points were evaluated from.
        env_options: the simulator options the trainer was built with (needed to rebuild it:
            they may change the reward's size).
        eval_env_options: the evaluation simulator's options (default: ``env_options`` less
            ``nthread``, as :class:`~pbmorl.core.moppo.MOPPO` builds its evaluator).
    """
    options = dict(env_options or {})
    evaluation = ({k: v for k, v in options.items() if k != "nthread"}
                  if eval_env_options is None else dict(eval_env_options))
    source = np.array(json.dumps({
        "env_options": options, "eval_env_options": evaluation,
        "eval_seed": int(trainer.evaluator.seed),
        "eval_episodes": int(trainer.evaluator.episodes)}))

    def snapshot(k: int) -> dict[str, np.ndarray]:
        arrays = {key: v for key, v in trainer.snapshot(k).items()
                  if not key.startswith(_OPTIMIZER)}
        if trainer.condition_dim:  # what the evaluation fed the network beside the obs
            arrays["eval/condition"] = np.array(trainer.eval_conditions[k, 0], dtype=np.float64)
        arrays["source"] = source
        return arrays

    return snapshot


def restore_policy(trainer: MOPPO, k: int, arrays: Mapping[str, Any]) -> dict[str, Any]:
    """Load a kept EP policy (or a whole :meth:`~pbmorl.core.moppo.MOPPO.snapshot`) into slot k of
    ``trainer``, with its evaluation condition where it has one; returns the snapshot's metadata.
    Without stored optimiser moments the slot gets a fresh Adam state (zero moments, 0 steps)."""
    full = {key: arrays[key] for key in arrays}
    if not any(key.startswith(_OPTIMIZER) for key in full):
        meta = json.loads(str(full["meta"]))
        meta["adam_steps"] = 0.0
        full["meta"] = np.array(json.dumps(meta))
        for i, (m1, m2) in enumerate(zip(trainer.optimizer.exp_avg, trainer.optimizer.exp_avg_sq,
                                         strict=True)):
            full[f"adam/m/{i}"] = np.zeros(tuple(m1.shape[1:]))
            full[f"adam/v/{i}"] = np.zeros(tuple(m2.shape[1:]))
    meta = trainer.restore(k, full)
    if "eval/condition" in full:
        trainer.eval_conditions[k, 0] = np.asarray(full["eval/condition"])
    return meta


WHEN_SET = {"recorded": "when set"}  # field metadata: see :func:`recorded_config`


def recorded_config(config: Any) -> dict[str, Any]:
    """A config as its record stores it: every field (``asdict``), less those whose metadata is
    :data:`WHEN_SET` while they hold their default. A setting added after records were made
    (PBMORL's ``evaluation``) then leaves those records, and every run that does not use it,
    as they were; a record that lacks it reads back with the default."""
    if not is_dataclass(config):
        return dict(config or {})
    out = asdict(config)
    for f in fields(config):
        if f.metadata.get("recorded") == WHEN_SET["recorded"] and f.default is not MISSING \
                and out.get(f.name) == f.default:
            del out[f.name]
    return out


class RunRecorder:
    """Collects the evaluated points, the EP and the step counts of one run.

    The EP keeps points with a negative component by default (method.md lists PGMORL's dropping of
    them among the reference code's defects); PGMORL-lite opts out, as PGMORL's own EP does.
    """

    def __init__(self, algorithm: str, task_id: str, seed: int, budget: Budget, config: Any,
                 m: int, allow_negative: bool = True) -> None:
        self.algorithm, self.task_id, self.seed, self.budget = algorithm, task_id, seed, budget
        self.config = recorded_config(config)
        self.archive = ParetoArchive(m, allow_negative=allow_negative)
        self.points: list[EvaluatedPoint] = []
        self.queries: list[dict[str, Any]] = []
        self.extra: dict[str, Any] = {}
        self.train_env_steps = 0
        self.eval_env_steps = 0
        self._t0 = time.perf_counter()

    def __getstate__(self) -> dict[str, Any]:  # a checkpoint: the clock becomes time spent
        state = dict(self.__dict__)
        state["_t0"] = time.perf_counter() - self._t0
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._t0 = time.perf_counter() - state["_t0"]  # wall time goes on from what was spent

    def record(self, objectives: np.ndarray, weights: np.ndarray, iteration: int,
               eval_env_steps: int, offer: bool = True,
               tags: list[dict] | None = None,
               measures: dict[str, np.ndarray] | None = None,
               snapshot: SlotSnapshot | None = None) -> None:
        """Record an evaluation of K slots, (K, m) objectives and weights, after training;
        ``offer`` the points to the EP too (PBMORL's EP ignores its seeding phase).
        ``measures`` (name → (K,), the evaluator's) are kept with each point and EP member.
        ``snapshot`` (:func:`slot_snapshots`): keep the policy of each admitted point (row k
        is slot k, in the state it was evaluated in)."""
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
            self.offer(objectives, weights, tags, snapshot)

    def offer(self, objectives: np.ndarray, weights: np.ndarray, tags: list[dict] | None = None,
              snapshot: SlotSnapshot | None = None) -> np.ndarray:
        """Offer points (k, m) to the EP; with ``snapshot``, keep the policy of each admitted one
        (row j is slot j). Returns which were admitted."""
        F = np.atleast_2d(np.asarray(objectives, dtype=np.float64))
        # own dicts: an admitted member's tag will carry its policy
        tags = [dict(t) for t in tags] if tags is not None else [{} for _ in range(len(F))]
        admitted = self.archive.offer(F, weights, tags)
        if snapshot is not None:
            for j in np.flatnonzero(admitted):
                tags[j][POLICY_TAG] = snapshot(int(j))  # the same dict as the EP's tag
        return admitted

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
            status=status, message=message, extra=extra, policies=self.policies(),
        )

    def policies(self) -> list[dict[str, np.ndarray] | None] | None:
        """The kept policy of each EP member, in EP order (None where none was kept); None if
        no member has one."""
        kept = [t.get(POLICY_TAG) for t in self.archive.tags]
        return kept if any(p is not None for p in kept) else None
