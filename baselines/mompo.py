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

import envs
from pbmorl.core.checkpoint import Checkpoint
from pbmorl.core.decision import a_priori_weights
from pbmorl.core.interface import AlgorithmBase, Budget, RunResult
from pbmorl.core.moppo import MOPPO, MOPPOConfig, Rollout, UpdateStats, WithMOPPO
from pbmorl.core.recording import RunRecorder
from pbmorl.core.run import RunState, iterations_for, resume_or_start, train_resumable

__all__ = ["MOMPO", "MOMPOConfig", "MOMPOTrainer", "temperature", "improved_weights"]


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


class MOMPOTrainer(MOPPO):
    """The MOPPO template with MOMPO-lite's policy improvement as its :meth:`update` (the module
    docstring); one slot per preference.

    Args:
        eps: (m,) the per-objective KL bounds ε_k. cfg: MOMPO's settings (the trust region).
        *args, **kwargs: :class:`~pbmorl.core.moppo.MOPPO`'s.

    Attributes:
        kl_multiplier: the trust region's Lagrange multiplier (dual ascent, one per run).
        history: per update, the temperatures η (K, m) and the multiplier after it.
    """

    def __init__(self, eps: np.ndarray, cfg: MOMPOConfig, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.eps, self.mompo = np.asarray(eps, dtype=np.float64), cfg
        self.kl_multiplier = 1.0
        self.history: list[dict[str, Any]] = []

    def _sample_weights(self, rollout: Rollout) -> tuple[np.ndarray, np.ndarray]:
        """((K, N) Σ_k q_k over the slot's batch, (K, m) η) from the de-normalised advantages."""
        A = self.to_slots(rollout.advantages).double().numpy() * self.reward_scale[:, None, :]
        K, N, m = A.shape[0], A.shape[1], self.spec.n_obj
        sample_w = np.zeros((K, N))
        etas = np.zeros((K, m))
        for k in range(K):
            for j in range(m):
                top, q, etas[k, j] = improved_weights(A[k, :, j], float(self.eps[j]))
                sample_w[k, top] += q
        return sample_w, etas

    def update(self, rollout: Rollout) -> UpdateStats:
        """Weighted maximum likelihood in the KL trust region, and the critic's squared error."""
        cfg, m = self.cfg, self.spec.n_obj
        sample_w, etas = self._sample_weights(rollout)
        K, N = sample_w.shape
        weight = torch.as_tensor(sample_w * N / m, dtype=self.dtype)  # mean-normalised
        batch = self.transitions(rollout, weight)
        sums = np.zeros((3, K))
        steps = 0
        lr = self.learning_rate()
        for _ in range(cfg.update_epochs):
            kl_epoch = np.zeros(K)
            n_minibatches = 0
            for mb in self.minibatches(batch):
                lp = self.log_prob(mb.obs, mb.actions)
                log_ratio = lp - mb.old_log_probs
                kl = ((log_ratio.exp() - 1) - log_ratio).mean(dim=1)  # k3 estimate of KL(old‖new)
                mle = -(mb.advantages * lp).mean(dim=1)
                v_loss = 0.5 * ((self.value(mb.obs) - mb.returns) ** 2).mean(dim=(1, 2))
                self.gradient_step(mle + self.kl_multiplier * kl + cfg.vf_coef * v_loss, lr)
                with torch.no_grad():
                    sums += np.stack([mle.double().numpy(), v_loss.double().numpy(),
                                      kl.double().numpy()])
                    kl_epoch += kl.double().numpy()
                steps += 1
                n_minibatches += 1
            mean_kl = float(kl_epoch.mean() / n_minibatches)
            # dual ascent on the trust region's multiplier
            self.kl_multiplier = max(0.0, self.kl_multiplier + self.mompo.kl_multiplier_lr
                                     * (mean_kl - self.mompo.kl_bound))
        self.history.append({"eta": etas.tolist(), "kl_multiplier": self.kl_multiplier})
        zeros = np.zeros(K)
        return UpdateStats(sums[0] / steps, sums[1] / steps, zeros, sums[2] / steps, zeros)


class MOMPO(AlgorithmBase):
    """MOMPO-lite; see the module docstring."""

    name = "MOMPO"
    config_class = MOMPOConfig
    task_kinds = frozenset({"mujoco", "mmsd"})
    checkpoints = True

    def run(self, task_id: str, budget: Budget, seed: int, decision_maker: Any = None,
            config: MOMPOConfig | dict | None = None, progress: bool = True,
            checkpoint: Checkpoint | None = None) -> RunResult:
        """One run; with ``checkpoint`` the state is saved after iterations and a run that
        finds one resumes from it (:mod:`pbmorl.core.checkpoint`)."""
        cfg = MOMPOConfig.coerce(config)
        m = envs.task_spec(task_id).n_obj
        w = a_priori_weights(decision_maker, m, cfg.weight_floor)
        eps = cfg.eps_scale * m * w
        moppo_cfg = cfg.moppo.resolve(task_id)
        iterations = iterations_for(self.name, task_id, budget.total(1), moppo_cfg.batch_size)

        def start() -> RunState:
            rec = RunRecorder(self.name, task_id, seed, budget, cfg, m)
            rec.extra.update({"epsilon": eps.tolist(), "weights": w.tolist()})
            return RunState(rec, MOMPOTrainer(eps, cfg, task_id, w[None], moppo_cfg, seed=seed,
                                              total_iterations=iterations,
                                              env_options=cfg.env_options))

        st = resume_or_start(checkpoint, start)
        train_resumable(st, iterations, checkpoint, f"MOMPO {task_id} seed {seed}", progress,
                        cfg.env_options)
        st.rec.extra["updates"] = st.trainer.history
        return st.rec.result()
