"""META-MORL (Chen, Ghadirzadeh, Björkman & Jensfelt, IROS 2019) on the shared MOPPO core, as
baselines.md §5 specifies it, with Reptile (Nichol, Achiam & Schulman 2018) as the first-order
meta-learner.

- Meta-training (``meta_share`` = 80% of the budget): each meta-step samples K preferences
  w ~ Dirichlet(1) as tasks; every slot starts from the meta-parameters θ (with fresh Adam state),
  runs ``inner_iterations`` MOPPO iterations on w·r, and θ moves toward the adapted parameters:
  θ ← θ + ε_t·(mean_k θ_k − θ), ε_t decaying linearly from ``outer_step`` to 0. The observation
  and return statistics are averaged over the slots in the same way.
- Fine-tuning (the remaining 20%): one policy starts from θ and trains on the decision maker's
  a-priori weights (floored at 0.05 and renormalised, baselines.md §0), its steps counted.
- Every evaluation (after every iteration, in both phases) goes to the EP, the output set.

Simplified: Reptile rather than second-order MAML; the normalisers' statistics are averaged
rather than meta-learned; the inner learner is MOPPO with its own hyperparameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

import envs
from pbmorl.decision import a_priori_weights
from pbmorl.interface import Budget, RunResult
from pbmorl.moppo import MOPPO, MOPPOConfig, WithMOPPO
from pbmorl.recording import STOPS, RunRecorder
from pbmorl.weights import das_dennis

__all__ = ["METAMORL", "METAMORLConfig"]


@dataclass(frozen=True)
class METAMORLConfig(WithMOPPO):
    """Attributes: budget share of meta-training; tasks per meta-step (None: the Das–Dennis count,
    6 or 21); inner iterations per task; Reptile's initial outer step; weight floor; MOPPO;
    simulator options."""

    meta_share: float = 0.8
    meta_tasks: int | None = None
    inner_iterations: int = 1
    outer_step: float = 1.0
    weight_floor: float = 0.05
    moppo: MOPPOConfig = field(default_factory=MOPPOConfig)
    env_options: dict[str, Any] = field(default_factory=dict)


def _meta_state(trainer: MOPPO) -> dict[str, np.ndarray]:
    """The slots' mean parameters and normaliser statistics."""
    out = {"flat": trainer.policy.flat.detach().double().numpy().mean(axis=0)}
    for name, rms in (("obs", trainer.obs_norm.rms), ("ret", trainer.ret_norm.rms)):
        out[f"{name}_mean"], out[f"{name}_var"] = rms.mean.mean(axis=0), rms.var.mean(axis=0)
        out[f"{name}_count"] = np.array(rms.count.mean())
    return out


def _broadcast(trainer: MOPPO, state: dict[str, np.ndarray]) -> None:
    """Every slot takes the meta-state, fresh Adam state and new episodes."""
    with torch.no_grad():
        trainer.policy.flat[:] = torch.as_tensor(state["flat"], dtype=trainer.dtype)
    for k in range(trainer.K):
        trainer.optimizer.reset_slot(k)
        for name, rms in (("obs", trainer.obs_norm.rms), ("ret", trainer.ret_norm.rms)):
            rms.mean[k], rms.var[k] = state[f"{name}_mean"], state[f"{name}_var"]
            rms.count[k] = state[f"{name}_count"]
        trainer.collector.reset_slot(k)


class METAMORL:
    """META-MORL with Reptile; see the module docstring."""

    name = "META-MORL"
    config_class = METAMORLConfig

    def run(self, task_id: str, budget: Budget, seed: int, decision_maker: Any = None,
            config: METAMORLConfig | dict | None = None, progress: bool = True) -> RunResult:
        cfg = METAMORLConfig.coerce(config)
        if not 0.0 < cfg.meta_share < 1.0:
            raise ValueError(f"meta_share must be in (0, 1), got {cfg.meta_share}")
        spec = envs.task_spec(task_id)
        m = spec.n_obj
        w_dm = a_priori_weights(decision_maker, m, cfg.weight_floor)
        K = cfg.meta_tasks or len(das_dennis(m, 5))
        moppo_cfg = cfg.moppo.resolve(task_id)
        total = budget.total(1)
        per_meta_step = K * cfg.inner_iterations * moppo_cfg.batch_size
        meta_steps = int(cfg.meta_share * total) // per_meta_step
        fine_iters = (total - meta_steps * per_meta_step) // moppo_cfg.batch_size
        if meta_steps < 1 or fine_iters < 1:
            raise ValueError(f"META-MORL on {task_id}: budget {total} gives {meta_steps} "
                             f"meta-steps of {per_meta_step} steps and {fine_iters} fine-tuning "
                             "iterations; both must be >= 1")
        rng = np.random.default_rng(np.random.SeedSequence([seed, 17]))
        meta = MOPPO(task_id, rng.dirichlet(np.ones(m), size=K), moppo_cfg, seed=seed,
                     total_iterations=meta_steps * cfg.inner_iterations,
                     env_options=cfg.env_options)
        rec = RunRecorder(self.name, task_id, seed, budget, cfg, m)
        rec.extra.update({"meta_steps": meta_steps, "fine_tuning_iterations": fine_iters,
                          "weights": w_dm.tolist()})
        state = _meta_state(meta)
        it = 0
        bar = tqdm(total=meta_steps * cfg.inner_iterations + fine_iters, disable=not progress,
                   unit="it", desc=f"META-MORL {task_id} seed {seed}")
        try:
            for t in range(meta_steps):
                _broadcast(meta, state)
                for k, w in enumerate(rng.dirichlet(np.ones(m), size=K)):
                    meta.set_weight(k, w)
                for _ in range(cfg.inner_iterations):
                    step = meta.step()
                    rec.train_env_steps += step.train_env_steps
                    rec.record(step.objectives, step.weights, it, step.eval_env_steps,
                           measures=step.measures)
                    it += 1
                    bar.update(1)
                adapted = _meta_state(meta)
                eps = cfg.outer_step * (1.0 - t / meta_steps)
                state = {key: state[key] + eps * (adapted[key] - state[key]) for key in state}
            _broadcast(meta, state)
            fine = MOPPO(task_id, w_dm[None], moppo_cfg, seed=seed + 1,
                         total_iterations=fine_iters, env_options=cfg.env_options)
            fine.restore(0, meta.snapshot(0))
            fine.set_weight(0, w_dm)
            before, eval_steps = fine.evaluate()
            rec.eval_env_steps += eval_steps
            rec.extra["meta_policy_objectives"] = before[0].tolist()
            for _ in range(fine_iters):
                step = fine.step()
                rec.train_env_steps += step.train_env_steps
                rec.record(step.objectives, step.weights, it, step.eval_env_steps,
                           measures=step.measures)
                it += 1
                bar.update(1)
            rec.extra["adapted_policy_objectives"] = step.objectives[0].tolist()
        except STOPS as err:  # a clean stop keeps everything recorded so far
            raise rec.stopped(err) from err
        finally:
            bar.close()
        return rec.result()
