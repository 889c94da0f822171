"""RA, the radial algorithm (Parisi et al., IJCNN 2014), as PGMORL runs it (baselines.md §1).

One MOPPO learner per weight of a fixed, evenly spread Das–Dennis grid (H = 5: 6 weights for
m = 2, 21 for m = 3, as PBMORL seeds), each on its own weight for the whole budget with an equal
share of it, no weight adaptation and no sharing between learners. Every evaluated policy (after
every iteration of every learner) is offered to the external Pareto archive, whose final
contents are the output set Π; like PBMORL's (method.md), and unlike PGMORL's, the archive keeps
points with a negative component, so the two are scored on the same footing. It uses no
decision maker (a-posteriori method).

Simplified relative to Parisi et al.: the policy-gradient learner is PGMORL's MOPPO rather than
episodic REINFORCE with normalised per-objective gradients, as in PGMORL's own RA baseline.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import envs
from pbmorl.core.checkpoint import Checkpoint
from pbmorl.core.interface import AlgorithmBase, Budget, RunResult
from pbmorl.core.moppo import MOPPO, MOPPOConfig, WithMOPPO
from pbmorl.core.recording import RunRecorder
from pbmorl.core.run import RunState, iterations_for, resume_or_start, train_resumable
from pbmorl.core.weights import das_dennis

__all__ = ["RA", "RAConfig"]


@dataclass(frozen=True)
class RAConfig(WithMOPPO):
    """Attributes:
        weight_divisions: H of the Das–Dennis grid.
        moppo: MOPPO hyperparameters (task defaults fill the unset ones).
        env_options: options of the task's simulator (e.g. MMSD preset fields).
    """

    weight_divisions: int = 5
    moppo: MOPPOConfig = field(default_factory=MOPPOConfig)
    env_options: dict[str, Any] = field(default_factory=dict)


class RA(AlgorithmBase):
    """The radial algorithm; see the module docstring."""

    name = "RA"
    config_class = RAConfig
    task_kinds = frozenset({"mujoco"})
    a_posteriori = True
    parallel = True
    checkpoints = True

    def run(self, task_id: str, budget: Budget, seed: int, decision_maker: Any = None,
            config: RAConfig | dict | None = None, progress: bool = True,
            checkpoint: Checkpoint | None = None) -> RunResult:
        """One run; with ``checkpoint`` the state is saved after iterations and a run that
        finds one resumes from it (:mod:`pbmorl.core.checkpoint`)."""
        cfg = RAConfig.coerce(config)
        spec = envs.task_spec(task_id)
        weights = das_dennis(spec.n_obj, cfg.weight_divisions)
        K = len(weights)
        moppo_cfg = cfg.moppo.resolve(task_id)
        iterations = iterations_for(self.name, task_id, budget.total(K), K * moppo_cfg.batch_size,
                                    f"one rollout of all {K} learners")
        st = resume_or_start(checkpoint, lambda: RunState(
            RunRecorder(self.name, task_id, seed, budget, cfg, spec.n_obj),
            MOPPO(task_id, weights, moppo_cfg, seed=seed, total_iterations=iterations,
                  env_options=cfg.env_options)))
        train_resumable(st, iterations, checkpoint, f"{self.name} {task_id} seed {seed}",
                        progress, cfg.env_options)
        return st.rec.result()
