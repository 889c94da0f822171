"""A toy peer (for ``tests/test_toy_peer.py``): all that adding an algorithm to the suite takes is
a file like this one and one ``reproduce.grid.registry.register(ToyPeer)`` line.

It trains one MOPPO policy on a fixed weight for the whole budget, on the run skeleton of
:mod:`pbmorl.core.run`, and offers every evaluation to the EP.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

import envs
from pbmorl.core.interface import AlgorithmBase, Budget, RunResult
from pbmorl.core.moppo import MOPPO, MOPPOConfig, WithMOPPO
from pbmorl.core.recording import RunRecorder
from pbmorl.core.run import iterations_for, progress_bar, stops_keep_partial, train_recorded

__all__ = ["ToyConfig", "ToyPeer", "toy_weight"]


@dataclass(frozen=True)
class ToyConfig(WithMOPPO):
    """Attributes:
        weight: the fixed weight (m,) it trains on; None: equal weights.
        moppo: MOPPO hyperparameters. env_options: options of the task's simulator.
    """

    weight: list[float] | None = None
    moppo: MOPPOConfig = field(default_factory=MOPPOConfig)
    env_options: dict[str, Any] = field(default_factory=dict)


def toy_weight(cfg: ToyConfig, m: int) -> np.ndarray:
    """The weight (m,) a toy run trains on."""
    return np.full(m, 1.0 / m) if cfg.weight is None else np.asarray(cfg.weight, dtype=float)


class ToyPeer(AlgorithmBase):
    """One MOPPO policy on ``config.weight``; MMSD only; a-posteriori (no decision maker)."""

    name = "Toy"
    config_class = ToyConfig
    task_kinds = frozenset({"mmsd"})
    a_posteriori = True

    def run(self, task_id: str, budget: Budget, seed: int, decision_maker: Any = None,
            config: ToyConfig | dict | None = None, progress: bool = True) -> RunResult:
        cfg = ToyConfig.coerce(config)
        m = envs.task_spec(task_id).n_obj
        moppo_cfg = cfg.moppo.resolve(task_id)
        iterations = iterations_for(self.name, task_id, budget.total(1), moppo_cfg.batch_size)
        trainer = MOPPO(task_id, toy_weight(cfg, m)[None], moppo_cfg, seed=seed,
                        total_iterations=iterations, env_options=cfg.env_options)
        rec = RunRecorder(self.name, task_id, seed, budget, cfg, m)
        with stops_keep_partial(rec, progress_bar(iterations, "Toy", progress)):
            train_recorded(trainer, rec, iterations)
        return rec.result()
