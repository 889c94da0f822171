"""PGMORL-lite: prediction-guided MORL (Xu, Tian, Ma, Rus, Sueda & Matusik, ICML 2020) on the
shared MOPPO core, as baselines.md §2 and tasks.md §7 specify it.

- Warm-up: the Das–Dennis grid (H = 5: 6 weights for m = 2, 21 for m = 3, the suite's
  equal-count rule instead of PGMORL's 6 / 15), fresh policies, trained for the warm-up share of
  the budget (PGMORL's warm-up iterations over its total iterations, per task).
- Then generations: for every policy of the performance buffers, candidate weights (2-D: 7
  directions evenly spread within ±45° of its weight, outside the first quadrant dropped; 3-D:
  its weight and up to 6 random simplex weights within 45°); the prediction model gives each
  candidate's objective change; K tasks are chosen greedily to maximise HV(P ∪ {pred}) −
  α·S(P ∪ {pred}) over a virtual front P updated after each pick; each trains for one
  generation (a share of the budget), and every evaluation goes to the EP.
- Prediction model, per objective j: Δf_j = A·tanh(a(w_j − b)/2) + c (the paper's
  A(e^{a(x−b)} − 1)/(e^{a(x−b)} + 1) + c), fitted by robust least squares (soft-L1, f_scale 20,
  bounds A ∈ [0, clip(range, 1, 500)], a ∈ [0.1, 20], b ∈ [−5, 5], c ∈ [−500, 500]) on the
  optimisation-graph records (weight, objectives before, after) near the policy: Gaussian
  weights σ = 0.03 in the normalised objective space, radius 0.1 doubled until more than 3
  distinct weights fall inside. With fewer than 4 records the model predicts their weighted
  mean change.
- Performance buffers: 2-D, 100 angular buckets over [0, π/2]; 3-D, 210 Das–Dennis directions;
  2 points farthest from the origin per bucket; points with a component ≤ 0 are ignored.
- No decision maker (a-posteriori method); the output set is the EP, which, like PGMORL's,
  drops points with a negative component (its hypervolume's reference point is the origin).

Simplified ("lite"): K stays the warm-up grid's size every generation; the 3-D candidates are
random simplex weights within 45° rather than PGMORL's grid at Δw/2; no sparsity-aware buffer
replacement beyond the per-bucket top 2.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from scipy.optimize import least_squares

import envs
from pbmorl.core.buffers import PerformanceBuffers
from pbmorl.core.checkpoint import Checkpoint
from pbmorl.core.interface import AlgorithmBase, Budget, RunResult
from pbmorl.core.metrics import hypervolume, sparsity
from pbmorl.core.moppo import MOPPO, MOPPOConfig, WithMOPPO
from pbmorl.core.recording import WHEN_SET, RunRecorder, slot_snapshots
from pbmorl.core.run import (
    Resumable,
    checkpointed_units,
    iterations_for,
    resume_or_start,
    train_recorded,
    train_unrecorded,
)
from pbmorl.core.weights import das_dennis

__all__ = ["PGMORL", "PGMORLConfig", "hyperbolic", "fit_hyperbolic", "PredictionModel",
           "PerformanceBuffers", "candidate_weights", "greedy_select"]


def hyperbolic(x: np.ndarray, A: float, a: float, b: float, c: float) -> np.ndarray:
    """A·(e^{a(x−b)} − 1)/(e^{a(x−b)} + 1) + c, written stably as A·tanh(a(x − b)/2) + c."""
    return A * np.tanh(0.5 * a * (np.asarray(x) - b)) + c


def fit_hyperbolic(x: np.ndarray, y: np.ndarray, sample_weight: np.ndarray) -> np.ndarray:
    """(A, a, b, c) by weighted soft-L1 least squares within PGMORL's bounds."""
    span = float(np.clip(np.ptp(y), 1.0, 500.0))
    lo, hi = np.array([0.0, 0.1, -5.0, -500.0]), np.array([span, 20.0, 5.0, 500.0])
    x0 = np.clip([span / 2, 1.0, float(np.mean(x)), float(np.mean(y))], lo + 1e-9, hi - 1e-9)
    sw = np.sqrt(sample_weight)

    def residual(p: np.ndarray) -> np.ndarray:
        return sw * (hyperbolic(x, *p) - y)

    return least_squares(residual, x0, bounds=(lo, hi), loss="soft_l1", f_scale=20.0).x


class PredictionModel:
    """Predicts a policy's objective change when trained on a weight, from the opt graph."""

    def __init__(self, m: int, sigma: float = 0.03, radius: float = 0.1) -> None:
        self.m, self.sigma, self.radius = m, sigma, radius
        self.weights: list[np.ndarray] = []
        self.before: list[np.ndarray] = []
        self.after: list[np.ndarray] = []

    def add(self, weight: np.ndarray, before: np.ndarray, after: np.ndarray) -> None:
        self.weights.append(np.asarray(weight, float))
        self.before.append(np.asarray(before, float))
        self.after.append(np.asarray(after, float))

    def predict(self, F: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        """Predicted objectives F + Δ for each candidate weight (c, m) of a policy at F (m,)."""
        if not self.weights:
            return np.tile(F, (len(candidates), 1))
        W, B = np.array(self.weights), np.array(self.before)
        D = np.array(self.after) - B
        scale = np.ptp(np.vstack([B, F[None]]), axis=0)
        dist = np.linalg.norm((B - F) / np.where(scale > 0, scale, 1.0), axis=1)
        radius = self.radius
        while True:
            near = dist < radius
            if len(np.unique(W[near], axis=0)) > 3 or near.all():
                break
            radius *= 2
        w = np.exp(-0.5 * (dist[near] / self.sigma) ** 2) + 1e-12
        out = np.empty((len(candidates), self.m))
        for j in range(self.m):
            if near.sum() < 4:
                out[:, j] = np.average(D[near, j], weights=w)
            else:
                out[:, j] = hyperbolic(candidates[:, j], *fit_hyperbolic(W[near, j], D[near, j],
                                                                         w))
        return F + out


def candidate_weights(w: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Candidate weights near w (m,): 2-D, n directions within ±45°; 3-D, w and up to n − 1
    random simplex weights within 45° of it. Rows sum to 1."""
    if len(w) == 2:
        theta = np.arctan2(w[1], w[0])
        angles = np.linspace(theta - np.pi / 4, theta + np.pi / 4, n)
        angles = angles[(angles >= -1e-12) & (angles <= np.pi / 2 + 1e-12)]
        c = np.stack([np.cos(angles), np.sin(angles)], axis=1).clip(min=0.0)
    else:
        draws = rng.dirichlet(np.ones(len(w)), size=200)
        cos = draws @ w / (np.linalg.norm(draws, axis=1) * np.linalg.norm(w))
        c = np.vstack([w, draws[cos >= np.cos(np.pi / 4)][:n - 1]])
    c = c / c.sum(axis=1, keepdims=True)
    return np.unique(np.round(c, 12), axis=0)


def greedy_select(pred: np.ndarray, front: np.ndarray, k: int, alpha: float) -> list[int]:
    """Indices of k predictions chosen one at a time to maximise HV − α·sparsity of the virtual
    front ``front`` ∪ {chosen} (tasks.md §7)."""
    chosen: list[int] = []
    P = np.asarray(front, float).reshape(-1, pred.shape[1])
    for _ in range(min(k, len(pred))):
        best, best_score = -1, -np.inf
        for i in range(len(pred)):
            if i in chosen:
                continue
            Q = np.vstack([P, pred[i]])
            score = hypervolume(Q) - alpha * sparsity(Q)
            if score > best_score:
                best, best_score = i, score
        chosen.append(best)
        P = np.vstack([P, pred[best]])
    return chosen


@dataclass(frozen=True)
class PGMORLConfig(WithMOPPO):
    """Attributes: warm-up grid H; warm-up and generation shares of the budget (None: PGMORL's per
    task); candidates per policy; sparsity weight α (None: PGMORL's); ``evaluation``:
    ``"iteration"`` (PGMORL's: every iteration's policies are evaluated and offered to the EP)
    or ``"generation"`` (only the last iteration of the warm-up and of each generation, the
    points the prediction model and the buffers read; the suite's setting for the Go2 at
    ``go2-8m``, issue 33, where evaluation took about 0.3 of a run's wall time); MOPPO;
    simulator options."""

    weight_divisions: int = 5
    warmup_share: float | None = None
    generation_share: float | None = None
    n_candidates: int = 7
    alpha: float | None = None
    evaluation: Literal["iteration", "generation"] = field(default="iteration",
                                                           metadata=WHEN_SET)
    moppo: MOPPOConfig = field(default_factory=MOPPOConfig)
    env_options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.evaluation not in ("iteration", "generation"):
            raise ValueError("evaluation must be 'iteration' or 'generation', got "
                             f"{self.evaluation!r}")


@dataclass(eq=False)
class _Evolution(Resumable):
    """The state of one PGMORL run: the trainer, its record, the prediction model and buffers,
    the objectives before and after the current tasks' training, and the loop position (warm-up
    iterations, then generations; a checkpoint resumes from it)."""

    cfg: PGMORLConfig
    trainer: MOPPO
    rec: RunRecorder
    alpha: float
    rng: np.random.Generator
    model: PredictionModel
    buffers: PerformanceBuffers
    before: np.ndarray | None = None  # (K, m)
    after: np.ndarray | None = None
    it: int = 0
    position: int = 0
    bar: Any = None  # the progress bar and the recorder's slot snapshots: remade, not pickled
    keep: Any = None

    def train(self, n: int, evaluate: bool = True) -> np.ndarray | None:
        """``n`` recorded MOPPO iterations of every task (under ``evaluation="generation"``
        only the last evaluated); the objectives after the last, (K, m). ``evaluate=False``
        (one warm-up iteration inside the warm-up, ``"generation"``): train only, None."""
        every = self.cfg.evaluation == "iteration"
        if not evaluate and not every:
            train_unrecorded(self.trainer, self.rec, self.bar)
            self.it += 1
            return None
        step = train_recorded(self.trainer, self.rec, n, first=self.it, bar=self.bar,
                              snapshot=self.keep, evaluate_all=every)
        self.it += n
        return step.objectives

    def learn(self, before: np.ndarray, after: np.ndarray) -> None:
        """Add a generation's (weight, before, after) records and its policies to the buffers."""
        trainer = self.trainer
        for k in range(trainer.K):
            self.model.add(trainer.weights[k], before[k], after[k])
            self.buffers.insert(after[k],
                                lambda k=k: (trainer.snapshot(k), trainer.weights[k].copy()))

    def select(self, after: np.ndarray) -> np.ndarray:
        """The next K tasks, restored into the slots; their starting objectives, (K, m)
        (``after`` when the buffers hold nothing positive yet: every task is kept)."""
        entries = self.buffers.entries()
        if not entries:
            self.rec.extra["selected"].append(None)
            return after
        K = self.trainer.K
        cands, preds, sources = [], [], []
        for e, (F, (_snap, w)) in enumerate(entries):
            c = candidate_weights(w, self.cfg.n_candidates, self.rng)
            cands.append(c)
            preds.append(self.model.predict(F, c))
            sources += [(e, i) for i in range(len(c))]
        pick = greedy_select(np.vstack(preds), self.rec.archive.objectives, K, self.alpha)
        picks = [sources[i] for i in pick]
        while len(picks) < K:  # fewer candidates than tasks: repeat the best
            picks.append(picks[len(picks) % max(1, len(pick))])
        self.rec.extra["selected"].append([[e, i] for e, i in picks])
        starts = np.zeros((K, after.shape[1]))
        for k, (e, i) in enumerate(picks):
            F, (snap, _) = entries[e]
            self.trainer.restore(k, snap)
            self.trainer.set_weight(k, cands[e][i])
            starts[k] = F
        return starts


class PGMORL(AlgorithmBase):
    """PGMORL-lite; see the module docstring."""

    name = "PGMORL"
    config_class = PGMORLConfig
    task_kinds = frozenset({"mujoco", "go2"})
    a_posteriori = True
    parallel = True
    checkpoints = True

    @classmethod
    def evaluated_share(cls, task_id: str, budget: Budget,
                        config: dict[str, Any] | None = None) -> float:
        """1, or under ``evaluation="generation"`` the start, the warm-up's end and each
        generation's end over the run's iterations."""
        cfg = PGMORLConfig.coerce(config)
        if cfg.evaluation == "iteration":
            return 1.0
        K = cls.parallel_policies(envs.task_spec(task_id).n_obj, config)
        warm, gen, generations = cls()._schedule(task_id, budget, K,
                                                 cfg.moppo.resolve(task_id).batch_size, cfg)
        return (generations + 2) / (warm + gen * generations)

    def run(self, task_id: str, budget: Budget, seed: int, decision_maker: Any = None,
            config: PGMORLConfig | dict | None = None, progress: bool = True,
            checkpoint: Checkpoint | None = None) -> RunResult:
        """One run; with ``checkpoint`` the state is saved after each warm-up iteration and
        each generation, and a run that finds one resumes from it
        (:mod:`pbmorl.core.checkpoint`)."""
        cfg = PGMORLConfig.coerce(config)
        m = envs.task_spec(task_id).n_obj
        weights = das_dennis(m, cfg.weight_divisions)
        moppo_cfg = cfg.moppo.resolve(task_id)
        warm, gen, generations = self._schedule(task_id, budget, len(weights),
                                                moppo_cfg.batch_size, cfg)
        iterations = warm + generations * gen

        def start() -> _Evolution:
            trainer = MOPPO(task_id, weights, moppo_cfg, seed=seed, total_iterations=iterations,
                            env_options=cfg.env_options)
            rec = RunRecorder(self.name, task_id, seed, budget, cfg, m, allow_negative=False)
            alpha = cfg.alpha if cfg.alpha is not None else envs.task_spec(task_id).pgmorl_alpha
            return _Evolution(cfg, trainer, rec, alpha,
                              np.random.default_rng(np.random.SeedSequence([seed, 13])),
                              PredictionModel(m), PerformanceBuffers(m))

        ev = resume_or_start(checkpoint, start)
        ev.keep = slot_snapshots(ev.trainer, cfg.env_options)
        with checkpointed_units(ev, warm + generations, checkpoint,
                                f"{self.name} {task_id} seed {seed}", progress,
                                bar_total=iterations, bar_done=ev.it) as units:
            for unit in units:
                if unit < warm:  # a warm-up iteration, the first after evaluating the start
                    if unit == 0:
                        ev.before, eval_steps = ev.trainer.evaluate()
                        ev.rec.eval_env_steps += eval_steps
                    after = ev.train(1, evaluate=unit == warm - 1)
                    ev.after = ev.after if after is None else after
                    if unit == warm - 1:
                        ev.rec.extra["selected"] = []
                    continue
                ev.learn(ev.before, ev.after)
                ev.before = ev.select(ev.after)
                ev.after = ev.train(gen)
            ev.learn(ev.before, ev.after)
        return ev.rec.result()

    def _schedule(self, task_id: str, budget: Budget, K: int, batch_size: int,
                  cfg: PGMORLConfig) -> tuple[int, int, int]:
        """Warm-up iterations, iterations per generation and generations the budget pays for
        (PGMORL's shares of its total iterations, the task's ``pgmorl_iterations``)."""
        iterations = iterations_for(self.name, task_id, budget.total(K), K * batch_size,
                                    f"one rollout of all {K} tasks")
        w_it, g_it, t_it = envs.task_spec(task_id).pgmorl_iterations
        warm = max(1, round((cfg.warmup_share or w_it / t_it) * iterations))
        gen = max(1, round((cfg.generation_share or g_it / t_it) * iterations))
        generations = (iterations - warm) // gen
        if generations < 1:
            raise ValueError(f"PGMORL on {task_id}: budget {budget.total(K)} env steps "
                             f"({iterations} iterations) leaves no generation after {warm} "
                             "warm-up iterations")
        return warm, gen, generations
