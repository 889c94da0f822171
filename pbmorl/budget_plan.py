"""How a PBMORL run spends its budget, worked out before it trains: MOPPO iterations, the
seeding share, rounds of ``iterations_per_round`` iterations and the queries of each round
(paper Alg. 1; method.md "Rounds and queries")."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import envs
from pbmorl.config import PBMORLConfig
from pbmorl.core.interface import Budget
from pbmorl.core.moppo import MOPPOConfig
from pbmorl.core.run import iterations_for
from pbmorl.core.weights import das_dennis

__all__ = ["RunPlan", "query_schedule", "check_budget"]


def query_schedule(n_queries: int, rounds: int) -> np.ndarray:
    """Queries per round, (rounds,): q spread evenly; round r gets ⌊(r+1)q/R⌋ − ⌊rq/R⌋."""
    if rounds < 1:
        raise ValueError("no rounds after seeding: the budget is too small")
    edges = (np.arange(rounds + 1) * n_queries) // rounds
    return np.diff(edges)


@dataclass(frozen=True, eq=False)
class RunPlan:
    """How a run spends its budget: K slots (the seeding ``weights``, (K, m)) × ``iterations``
    MOPPO iterations, the first ``seeding`` of them seeding, then rounds of ``round_iters``
    iterations; round r asks ``schedule[r]`` queries."""

    weights: np.ndarray
    moppo: MOPPOConfig
    iterations: int
    seeding: int
    round_iters: list[int]
    schedule: np.ndarray

    @classmethod
    def of(cls, task_id: str, budget: Budget, cfg: PBMORLConfig) -> RunPlan:
        """Budget to iterations, refusing one with no round. Rounds are
        ``iterations_per_round`` long; the last also takes the iterations left over, so every
        policy trains the budget's whole number of iterations, like a one-network method's."""
        spec = envs.task_spec(task_id)
        weights = das_dennis(spec.n_obj, cfg.weight_divisions)
        K = len(weights)
        moppo_cfg = cfg.moppo.resolve(task_id)
        per_iteration, total = K * moppo_cfg.batch_size, budget.total(K)
        iterations = iterations_for("PBMORL", task_id, total, per_iteration,
                                    f"one rollout of all {K} tasks")
        share = cfg.seeding_share if cfg.seeding_share is not None else spec.seeding_share
        seeding = max(1, int(np.ceil(share * total / per_iteration - 1e-9)))
        rounds = (iterations - seeding) // cfg.iterations_per_round
        if rounds < 1:
            raise ValueError(
                f"PBMORL on {task_id}: budget {total} env steps ({iterations} iterations of "
                f"{per_iteration} steps) leaves no round of {cfg.iterations_per_round} "
                f"iteration(s) after {seeding} seeding iteration(s)")
        schedule = query_schedule(cfg.n_queries, rounds)
        if schedule.max(initial=0) > K:
            raise ValueError(
                f"PBMORL: {cfg.n_queries} queries over {rounds} rounds would need "
                f"{schedule.max()} queries in one round, more than the {K} policies of a round; "
                "lower n_queries or raise the budget")
        round_iters = [cfg.iterations_per_round] * rounds
        round_iters[-1] += iterations - seeding - rounds * cfg.iterations_per_round
        return cls(weights, moppo_cfg, iterations, seeding, round_iters, schedule)


def check_budget(task_id: str, budget: Budget, config: PBMORLConfig | dict | None = None
                 ) -> dict[str, Any]:
    """How a run would spend ``budget`` on ``task_id``, worked out without training: MOPPO
    iterations in all, seeding iterations, rounds and the queries of each round.

    Raises:
        ValueError: the config is invalid, or the budget leaves no round after seeding or
            more queries in a round than the round has policies (as :meth:`PBMORL.run` would).
    """
    cfg = PBMORLConfig.coerce(config)
    cfg.validate()
    plan = RunPlan.of(task_id, budget, cfg)
    return {"iterations": plan.iterations, "seeding": plan.seeding,
            "rounds": len(plan.round_iters), "query_schedule": plan.schedule.tolist()}
