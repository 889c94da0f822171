"""MOMPO-lite: multi-objective MPO (Abdolmaleki et al., ICML 2020) in its on-policy MO-V-MPO form
on the shared actor-critic, as baselines.md §6 specifies it.

Per iteration, for each objective k, from the vector critic's per-objective advantages A_k
(GAE, de-normalised by the return scale):
- the temperature η_k solves the dual of "KL(q_k ‖ π_old) ≤ ε_k":
  η_k = argmin_η  η·ε_k + η·log mean exp(A_k/η) over the top half of the batch by A_k;
- the improved distribution's weights q_k = softmax(A_k/η_k) over that top half;
- the policy is fitted by weighted maximum likelihood, −Σ_k Σ_i q_k,i log π(a_i|s_i), inside a
  KL trust region KL(π_old ‖ π) ≤ ε_kl held by a Lagrange multiplier (dual ascent); the critic by
  the squared error on all objectives.
The decision maker's preference arrives a priori as the per-objective bounds
ε_k = 0.1·m·w_k, with w its weights floored at 0.05 (baselines.md §0, §6). The scalarised w·A is
never used. One policy; every evaluation goes to the EP.

Simplified ("lite"): on-policy with GAE advantages instead of acme's off-policy replay with
Q-functions; one KL bound on the sampled actions (a k3 estimate) instead of decoupled mean and
std bounds; the temperature is solved exactly per iteration (bounded scalar minimisation) rather
than by gradient steps on the dual.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from scipy.optimize import minimize_scalar
from scipy.special import logsumexp
from tqdm import tqdm

import envs
from pbmorl.core.decision import a_priori_weights
from pbmorl.core.interface import AlgorithmBase, Budget, RunResult
from pbmorl.core.moppo import MOPPO, MOPPOConfig, WithMOPPO
from pbmorl.core.moppo.optim import clip_grad_norm_per_slot
from pbmorl.core.moppo.update import NonFiniteLossError, UpdateStats
from pbmorl.core.recording import STOPS, RunRecorder, slot_snapshots

__all__ = ["MOMPO", "MOMPOConfig", "temperature", "improved_weights"]


def _dual(log_eta: float, a: np.ndarray, eps: float) -> float:
    eta = np.exp(log_eta)
    return eta * eps + eta * (logsumexp(a / eta) - np.log(len(a)))


def temperature(a: np.ndarray, eps: float) -> float:
    """η minimising η·ε + η·log mean exp(a/η) (a: the top-half advantages of one objective).

    The problem is convex in η > 0; it is solved on log η within [1e-6, 1e6] times the spread
    of a (the dual is scale-invariant: scaling a scales η)."""
    scale = float(np.std(a)) or 1.0
    res = minimize_scalar(_dual, bounds=(np.log(1e-6), np.log(1e6)), args=(a / scale, eps),
                          method="bounded", options={"xatol": 1e-10})
    return float(np.exp(res.x)) * scale


def improved_weights(a: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(indices of the top half of a, their weights q = softmax(a/η), η) for one objective."""
    top = np.argsort(-a, kind="stable")[: max(1, len(a) // 2)]
    eta = temperature(a[top], eps)
    z = a[top] / eta
    q = np.exp(z - logsumexp(z))
    return top, q, eta


@dataclass(frozen=True)
class MOMPOConfig(WithMOPPO):
    """Attributes: ε_k scale (ε_k = eps_scale·m·w_k); KL trust region ε_kl and its multiplier's
    step size; weight floor; MOPPO (the actor-critic and rollout settings); simulator options."""

    eps_scale: float = 0.1
    kl_bound: float = 0.01
    kl_multiplier_lr: float = 10.0
    weight_floor: float = 0.05
    moppo: MOPPOConfig = field(default_factory=MOPPOConfig)
    env_options: dict[str, Any] = field(default_factory=dict)


class _MOMPORule:
    """The update rule plugged into the MOPPO trainer (see ``MOPPO.update_rule``)."""

    def __init__(self, eps: np.ndarray, cfg: MOMPOConfig) -> None:
        self.eps, self.cfg = eps, cfg
        self.kl_multiplier = 1.0
        self.history: list[dict[str, Any]] = []

    def __call__(self, trainer: MOPPO, buf, adv: np.ndarray, ret: np.ndarray, per_slot):
        cfg = trainer.cfg
        K, m = trainer.K, trainer.spec.n_obj
        A = per_slot(adv).double().numpy() * trainer.ret_norm.std[:, None, :]  # de-normalised
        N = A.shape[1]
        sample_w = np.zeros((K, N))
        etas = np.zeros((K, m))
        for k in range(K):
            for j in range(m):
                top, q, etas[k, j] = improved_weights(A[k, :, j], float(self.eps[j]))
                sample_w[k, top] += q
        obs, act = per_slot(buf.obs), per_slot(buf.actions)
        old_lp, returns = per_slot(buf.log_probs), per_slot(ret)
        weight = torch.as_tensor(sample_w * N / m, dtype=trainer.dtype)  # mean-normalised
        mb = N // cfg.num_minibatches
        params = list(trainer.policy.parameters())
        sums = np.zeros((3, K))
        steps = 0
        lr = trainer.learning_rate()
        for _ in range(cfg.update_epochs):
            perm = torch.argsort(torch.rand(K, N, generator=trainer.generator), dim=1)
            kl_epoch = np.zeros(K)
            for start in range(0, N, mb):
                idx = perm[:, start:start + mb]

                def take(x: torch.Tensor, idx=idx) -> torch.Tensor:
                    if x.dim() == 2:
                        return torch.gather(x, 1, idx)
                    return torch.gather(x, 1, idx[..., None].expand(-1, -1, x.shape[-1]))

                lp = trainer.policy.log_prob(trainer.policy.mean(take(obs)), take(act))
                log_ratio = lp - take(old_lp)
                kl = ((log_ratio.exp() - 1) - log_ratio).mean(dim=1)  # k3 estimate of KL(old‖new)
                mle = -(take(weight) * lp).mean(dim=1)
                v_loss = 0.5 * ((trainer.policy.value(take(obs)) - take(returns)) ** 2).mean(
                    dim=(1, 2))
                loss = mle + self.kl_multiplier * kl + cfg.vf_coef * v_loss
                if not bool(torch.isfinite(loss).all()):
                    raise NonFiniteLossError(torch.nonzero(~torch.isfinite(loss)).flatten()
                                             .tolist())
                trainer.optimizer.zero_grad()
                loss.sum().backward()
                clip_grad_norm_per_slot(params, cfg.max_grad_norm)
                trainer.optimizer.step(lr)
                with torch.no_grad():
                    sums += np.stack([mle.double().numpy(), v_loss.double().numpy(),
                                      kl.double().numpy()])
                    kl_epoch += kl.double().numpy()
                steps += 1
            mean_kl = float(kl_epoch.mean() / (N // mb))
            # dual ascent on the trust region's multiplier
            self.kl_multiplier = max(0.0, self.kl_multiplier
                                     + self.cfg.kl_multiplier_lr * (mean_kl - self.cfg.kl_bound))
        self.history.append({"eta": etas.tolist(), "kl_multiplier": self.kl_multiplier})
        zeros = np.zeros(K)
        return UpdateStats(sums[0] / steps, sums[1] / steps, zeros, sums[2] / steps, zeros)


class MOMPO(AlgorithmBase):
    """MOMPO-lite; see the module docstring."""

    name = "MOMPO"
    config_class = MOMPOConfig
    task_kinds = frozenset({"mujoco", "mmsd"})

    def run(self, task_id: str, budget: Budget, seed: int, decision_maker: Any = None,
            config: MOMPOConfig | dict | None = None, progress: bool = True) -> RunResult:
        cfg = MOMPOConfig.coerce(config)
        spec = envs.task_spec(task_id)
        m = spec.n_obj
        w = a_priori_weights(decision_maker, m, cfg.weight_floor)
        eps = cfg.eps_scale * m * w
        moppo_cfg = cfg.moppo.resolve(task_id)
        total = budget.total(1)
        iterations = total // moppo_cfg.batch_size
        if iterations < 1:
            raise ValueError(f"MOMPO on {task_id}: budget {total} is smaller than one rollout "
                             f"({moppo_cfg.batch_size} steps)")
        trainer = MOPPO(task_id, w[None], moppo_cfg, seed=seed, total_iterations=iterations,
                        env_options=cfg.env_options)
        rule = _MOMPORule(eps, cfg)
        trainer.update_rule = rule
        rec = RunRecorder(self.name, task_id, seed, budget, cfg, m)
        keep = slot_snapshots(trainer, cfg.env_options)  # the EP's policies
        rec.extra.update({"epsilon": eps.tolist(), "weights": w.tolist()})
        try:
            for it in tqdm(range(iterations), desc=f"MOMPO {task_id} seed {seed}",
                           disable=not progress, unit="it"):
                step = trainer.step()
                rec.train_env_steps += step.train_env_steps
                rec.record(step.objectives, step.weights, it, step.eval_env_steps,
                           measures=step.measures, snapshot=keep)
        except STOPS as err:  # a clean stop keeps everything recorded so far
            raise rec.stopped(err) from err
        rec.extra["updates"] = rule.history
        return rec.result()
