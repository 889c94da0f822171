"""Scalarised PPO on the Go2 (paper §4.1, Table 1): one policy trained by PPO on a fixed scalar
reward, the weighted eq. 5 ("basic") or eq. 7 ("complex", App. B.1), for a weight pair (C_v, C_e).

Training runs the suite's PPO (:class:`pbmorl.core.moppo.MOPPO` with one slot and a one-objective
reward, so the update is plain PPO on that scalar) on the Go2 simulator's ``reward="basic"`` or
``"complex"`` option (:mod:`envs.go2_batched`). Every ``eval_every`` iterations, and after the
last, the policy is evaluated on the task's own objectives (eq. 5) with their measures under the
evaluation protocol PBMORL's policies get; the last evaluation is the run's output and its policy
is kept in ``extra["chosen"]`` (Table 1, Fig. 2).

Hyperparameters: the paper's are unknown (go2.md §5 suggests rsl_rl's defaults). The network is
the one PBMORL trains at the same budget, so that the comparison is of rewards and not of
networks: at ``smoke``/``small``/``paper`` the suite's two 64-unit tanh layers with a linearly
annealed rate; at ``go2-walk`` the budget's legged-robot settings (rsl_rl's rollout shape, ELU
layers, initialisation and KL-targeted rate; :mod:`reproduce.grid.budgets`). Either way it takes
rsl_rl's PPO settings where our PPO has them: 5 epochs × 4 minibatches, learning rate 1e-3,
γ 0.99, λ 0.95, clip 0.2, entropy 0.01, value coefficient 1.0 (on our ½-scaled value loss, half
of rsl_rl's weight), gradient clip 1.0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

import envs
from pbmorl.core.checkpoint import Checkpoint
from pbmorl.core.interface import AlgorithmBase, Budget, RunResult
from pbmorl.core.moppo import MOPPO, MOPPOConfig, WithMOPPO
from pbmorl.core.recording import RunRecorder, slot_snapshots
from pbmorl.core.run import RunState, checkpointed_units, iterations_for, resume_or_start
from pbmorl.core.snapshots import encode_policy

__all__ = ["ScalarizedPPO", "ScalarizedPPOConfig", "RSL_RL_PPO"]

# rsl_rl's PPO defaults where MOPPO has the setting (module docstring)
RSL_RL_PPO: dict[str, Any] = {"update_epochs": 5, "num_minibatches": 4, "learning_rate": 1e-3,
                              "gamma": 0.99, "gae_lambda": 0.95, "clip_coef": 0.2,
                              "ent_coef": 0.01, "vf_coef": 1.0, "max_grad_norm": 1.0}
_EVAL_SEED_OFFSET = 10_000  # evaluation copies are seeded apart from the training copies


@dataclass(frozen=True)
class ScalarizedPPOConfig(WithMOPPO):
    """Attributes:
        reward: ``"basic"`` (C_v·r_v + C_e·r_e) or ``"complex"`` (eq. 7).
        weights: (C_v, C_e), one of Table 1's pairs by default (0.5, 0.5).
        eval_every: iterations between evaluations (the last iteration is always evaluated).
        moppo: PPO settings (default: :data:`RSL_RL_PPO` over MOPPO's defaults).
    """

    reward: Literal["basic", "complex"] = "basic"
    weights: tuple[float, float] = (0.5, 0.5)
    eval_every: int = 10
    moppo: MOPPOConfig = field(default_factory=lambda: MOPPOConfig(**RSL_RL_PPO))

    def validate(self) -> None:
        if self.reward not in ("basic", "complex"):
            raise ValueError(f"reward must be 'basic' or 'complex', got {self.reward!r}")
        w = np.asarray(self.weights, dtype=float)
        if w.shape != (2,) or not np.isfinite(w).all() or (w < 0).any():
            raise ValueError(f"weights must be two non-negative numbers, got {self.weights!r}")
        if isinstance(self.eval_every, bool) or not isinstance(self.eval_every, int) or (
                self.eval_every < 1):
            raise ValueError(f"eval_every must be a positive int, got {self.eval_every!r}")


class ScalarizedPPO(AlgorithmBase):
    """One PPO policy on a scalarised Go2 reward; see the module docstring."""

    name = "Scalarized-PPO"
    config_class = ScalarizedPPOConfig
    task_kinds = frozenset({"go2"})
    a_posteriori = True
    checkpoints = True

    def run(self, task_id: str, budget: Budget, seed: int, decision_maker: Any = None,
            config: ScalarizedPPOConfig | dict | None = None, progress: bool = True,
            checkpoint: Checkpoint | None = None) -> RunResult:
        """One run; with ``checkpoint`` the state is saved after iterations and a run that
        finds one resumes from it (:mod:`pbmorl.core.checkpoint`)."""
        cfg = ScalarizedPPOConfig.coerce(config)
        if isinstance(cfg.weights, list):  # from a JSON record
            cfg = ScalarizedPPOConfig(cfg.reward, tuple(cfg.weights), cfg.eval_every, cfg.moppo)
        cfg.validate()
        spec = envs.task_spec(task_id)
        if not self.applies_to(spec.kind) or spec.n_obj != 2:
            raise ValueError(f"Scalarized PPO is the Go2 baseline of Table 1: it runs on Go2-v0, "
                             f"not {task_id!r}")
        moppo_cfg = cfg.moppo.resolve(task_id)
        iterations = iterations_for(self.name, task_id, budget.total(1), moppo_cfg.batch_size)
        options = {"reward": cfg.reward, "reward_weights": list(cfg.weights)}
        weight = np.asarray(cfg.weights, dtype=float)[None]

        def start() -> RunState:
            # evaluated on the task's objectives (eq. 5) and measures, not on the training reward
            trainer = MOPPO(task_id, np.ones((1, 1)), moppo_cfg, seed=seed,
                            total_iterations=iterations, env_options=options,
                            eval_env_options={}, eval_seed=int(seed) + _EVAL_SEED_OFFSET)
            return RunState(RunRecorder(self.name, task_id, seed, budget, cfg, spec.n_obj),
                            trainer, {"F": None})

        st = resume_or_start(checkpoint, start)
        trainer, rec = st.trainer, st.rec
        with checkpointed_units(st, iterations, checkpoint, f"PPO {cfg.reward} "
                                f"{tuple(cfg.weights)} {task_id} seed {seed}", progress) as units:
            for it in units:
                trainer.train_iteration()
                rec.train_env_steps += trainer.steps_per_iteration
                st.bar.update()
                if (it + 1) % cfg.eval_every and it + 1 < iterations:
                    continue
                st.parts["F"], eval_steps = trainer.evaluate()
                measures = trainer.last_measures
                rec.record(st.parts["F"], weight, it, eval_steps, offer=False, measures=measures)
                st.bar.set_postfix(speed=f"{measures['speed'][0]:.2f}",
                                   torque=f"{measures['torque'][0]:.1f}")
        F = st.parts["F"]
        assert F is not None
        # the output is the final policy (a scalarised method returns one policy)
        final = rec.points[-1].measures
        rec.offer(F, weight, [{"measures": final}],
                  snapshot=slot_snapshots(trainer, options, eval_env_options={}))
        rec.extra["chosen"] = {"objectives": F[0].tolist(), "measures": final,
                               "policy": encode_policy(trainer.snapshot(0))}
        return rec.result()
