"""PD-MORL-lite: preference-driven MORL (Basaklar, Gumussoy & Ogras, ICLR 2023), as baselines.md
§7 specifies it: one universal preference-conditioned MO-TD3 with HER-style preference
relabelling, an angle term toward interpolated key-solution directions and partitioned
preference sampling.

- Networks: a deterministic actor π(s, w) → tanh scaled to the task's ctrlrange, and twin vector
  critics Q1, Q2(s, a, w) → R^m, each with a Polyak (τ) target copy; delayed actor updates
  (``policy_freq``) and target policy smoothing (clipped Gaussian noise, in units of half the
  action range).
- Critic: smooth-L1(Q_i, y) for i = 1, 2, with y = r + γ(1 − terminated)·Q′(s′, ã′, w) and Q′, per
  sample, the target critic with the smaller wᵀQ; plus ``critic_angle_weight`` (1, unweighted:
  our reading of the paper's critic loss, unverified against the code) times the mean angle
  g(w̃, Q_i) = acos(clamp(cos(w̃, Q_i), 0, 0.9999)) in degrees. Time-limit truncation
  bootstraps: the mask is ``terminated`` and the stored next observation is ``final_obs``.
- Actor: −wᵀQ1(s, π(s, w), w) + 10·g(w̃, Q1).
- w̃: an RBF interpolator (scipy ``RBFInterpolator``, thin-plate spline with a linear term, on
  the first m − 1 simplex coordinates) from w to the unit directions of key solutions' objective
  vectors (negative components clipped at 0; w's own direction where nothing positive is left).
- Key-preference pre-run (``prerun_share`` of the budget, counted): every env copy trains on its
  partition's centre (the Das–Dennis grid, H = 5) with no angle term; the grid evaluation at its
  end gives the key solutions. The interpolator is refitted after every later grid evaluation.
- Partitioned preference sampling: copy i owns Voronoi cell i mod P of the P grid centres on the
  simplex and draws its w uniformly within that cell at every episode start. Each sampled
  transition keeps its w or, with probability ``relabel_fraction``, is relabelled with a fresh
  w ~ Dirichlet(1) (the reward vector does not depend on w).
- Evaluation (DM: none, ignored): the suite's Evaluator on the grid weights, deterministic
  actions, every ``eval_every`` steps and at the end; every evaluation goes to the EP (the output).
- Observations: running mean/std (clipped to ±10) updated from the training copies; the buffer
  stores raw observations, normalised with the current statistics when sampled; frozen at
  evaluation. Actions: MuJoCo's ctrlrange per task (±1 for most; Hopper ±2, ±2, ±4; Humanoid ±0.4,
  which its env does not clip), exploration noise clipped to it.

Simplified ("lite"): a smaller net (hidden 128, PD-MORL 400) and fewer gradient updates per env
step (``update_ratio`` 0.25: 5e5 Swimmer steps took 936 s on 2 shared cores); policy delay 2
rather than Walker2d's 10 (fewer updates in all); the key solutions come from a short pre-run of
the shared network rather than separately trained single-preference agents; continuous w rather
than a 0.001 grid; the partitions are env copies of one process rather than 10 child processes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from scipy.interpolate import RBFInterpolator

import envs
from baselines.pdmorl_agent import Agent, angle_deg, twin_target
from pbmorl.core.checkpoint import Checkpoint
from pbmorl.core.interface import AlgorithmBase, Budget, RunResult
from pbmorl.core.moppo import MOPPOConfig
from pbmorl.core.moppo.config import config_from_dict
from pbmorl.core.moppo.evaluate import Evaluator
from pbmorl.core.moppo.normalize import ObsNormalizer
from pbmorl.core.moppo.results import MOPPODivergedError
from pbmorl.core.moppo.rollout import NonFiniteActionError
from pbmorl.core.recording import RunRecorder
from pbmorl.core.run import (
    Resumable,
    iterations_for,
    resume_or_start,
    resumed_bar,
    save_point,
    stops_keep_partial,
)
from pbmorl.core.weights import das_dennis

__all__ = ["PDMORL", "PDMORLConfig", "PreferenceInterpolator", "angle_deg", "twin_target",
           "sample_in_cell"]

_EVAL_SEED_OFFSET = 1_000_003  # as MOPPO's: evaluation copies apart from training's


@dataclass(frozen=True)
class PDMORLConfig:
    """Attributes: network width; minibatch; discount; Adam step size; Polyak τ; actor delay;
    target smoothing noise and its clip, exploration noise (fractions of half the action range);
    env copies (None: one per partition); gradient updates per env step; uniformly random
    actions for the first ``learning_starts`` env steps; buffer capacity; pre-run budget share;
    evaluation period (env steps); relabelled share of each minibatch; angle weights in the
    actor and critic losses; evaluation episodes (None: the task's MOPPO default, 6 for
    Humanoid, else 1); torch intra-op threads (1: the minibatch matrices are small, and on the
    shared 2-core machine 2 threads measured up to 5× slower per update); simulator options
    (``nthread``)."""

    hidden: int = 128
    batch_size: int = 256
    gamma: float = 0.995
    lr: float = 3e-4
    tau: float = 0.005
    policy_freq: int = 2
    policy_noise: float = 0.2
    noise_clip: float = 0.5
    expl_noise: float = 0.1
    num_envs: int | None = None
    update_ratio: float = 0.25
    learning_starts: int = 10_000
    buffer_size: int = 1_000_000
    prerun_share: float = 0.1
    eval_every: int = 25_000
    relabel_fraction: float = 0.5
    actor_angle_weight: float = 10.0
    critic_angle_weight: float = 1.0
    eval_episodes: int | None = None
    torch_threads: int = 1
    env_options: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def coerce(cls, config: Any) -> PDMORLConfig:
        """``config`` itself if it is one, else built from a dict (None: defaults)."""
        cfg = config if isinstance(config, cls) else config_from_dict(cls, config)
        for name in ("hidden", "batch_size", "policy_freq", "buffer_size", "eval_every",
                     "torch_threads", "num_envs", "eval_episodes"):
            v = getattr(cfg, name)
            if not (v is None and name in ("num_envs", "eval_episodes")) and (
                    isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ValueError(f"PDMORLConfig.{name} must be a positive int, got {v!r}")
        checks = {"gamma": 0 <= cfg.gamma < 1, "tau": 0 < cfg.tau <= 1, "lr": cfg.lr > 0,
                  "update_ratio": cfg.update_ratio > 0, "prerun_share": 0 < cfg.prerun_share < 1,
                  "relabel_fraction": 0 <= cfg.relabel_fraction <= 1,
                  "learning_starts": cfg.learning_starts >= 0}
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"PDMORLConfig.{name} out of range: {getattr(cfg, name)!r}")
        return cfg


def _unit(v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Rows of max(v, 0) scaled to unit norm; w's direction where that is ~0. (n, m)."""
    v = np.maximum(v, 0.0)
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    fallback = w / np.linalg.norm(w, axis=-1, keepdims=True)
    return np.where(norm > 1e-9, v / np.maximum(norm, 1e-12), fallback)


class PreferenceInterpolator:
    """w (n, m) on the simplex → w̃ (n, m), unit directions interpolating the key solutions.

    Args:
        key_w: (k, m) key preferences. key_f: (k, m) their objective vectors (any scale).
    """

    def __init__(self, key_w: np.ndarray, key_f: np.ndarray) -> None:
        key_w = np.asarray(key_w, dtype=np.float64)
        self.m = key_w.shape[1]
        self.key_dirs = _unit(np.asarray(key_f, dtype=np.float64), key_w)
        self.rbf = RBFInterpolator(key_w[:, : self.m - 1], self.key_dirs)

    def __call__(self, w: np.ndarray) -> np.ndarray:
        w = np.asarray(w, dtype=np.float64)
        return _unit(self.rbf(w[:, : self.m - 1]), w)


def sample_in_cell(centres: np.ndarray, cell: int, rng: np.random.Generator) -> np.ndarray:
    """A w (m,) uniform on the simplex within the Voronoi cell of ``centres[cell]`` (P, m)."""
    m = centres.shape[1]
    while True:
        cand = rng.dirichlet(np.ones(m), size=256)
        near = np.argmin(((cand[:, None] - centres[None]) ** 2).sum(-1), axis=1)
        hits = cand[near == cell]
        if len(hits):
            return hits[0]


class _GridPolicy:
    """The Evaluator's view of π(·, w_k), k < K: ``mean_np`` (K, E, d) → (K, E, act)."""

    def __init__(self, agent: Agent, weights: np.ndarray) -> None:
        self.agent, self.weights = agent, weights

    def mean_np(self, z: np.ndarray) -> np.ndarray:
        K, E, d = z.shape
        w = np.repeat(self.weights, E, axis=0)
        return self.agent.act(z.reshape(K * E, d), w).reshape(K, E, -1)


class ReplayBuffer:
    """Preallocated transitions: raw obs and next obs (N, d), actions (N, act), objective rewards
    (N, m), terminated (N,) and the w each was collected under (N, m); float32."""

    def __init__(self, capacity: int, d: int, act: int, m: int) -> None:
        self.cap, self.n, self.pos = capacity, 0, 0
        f32 = np.float32
        self.s, self.s2 = np.zeros((capacity, d), f32), np.zeros((capacity, d), f32)
        self.a, self.r = np.zeros((capacity, act), f32), np.zeros((capacity, m), f32)
        self.term, self.w = np.zeros(capacity, f32), np.zeros((capacity, m), f32)

    def add(self, s, a, r, s2, term, w) -> None:
        """Add a batch of B transitions (arrays with leading dimension B)."""
        idx = (self.pos + np.arange(len(s))) % self.cap
        self.s[idx], self.a[idx], self.r[idx], self.s2[idx] = s, a, r, s2
        self.term[idx], self.w[idx] = term, w
        self.pos = int((self.pos + len(s)) % self.cap)
        self.n = min(self.n + len(s), self.cap)


@dataclass(eq=False)
class _Training(Resumable):
    """The state of one PD-MORL run, shared by its steps (collect, learn, evaluate); a
    checkpoint saves it after each evaluation (the end of an update block), with the batched
    step it goes on from."""

    cfg: PDMORLConfig
    task_id: str
    sim: Any
    evaluator: Evaluator
    agent: Agent
    policy: _GridPolicy
    obs_norm: ObsNormalizer
    buf: ReplayBuffer
    rng: np.random.Generator
    grid: np.ndarray  # (P, m) the partition centres, also the evaluation weights
    cells: np.ndarray  # (B,) each copy's partition
    w_env: np.ndarray  # (B, m) each copy's current w
    rec: RunRecorder
    low: np.ndarray  # (act,) the action bounds, float64
    high: np.ndarray
    obs: np.ndarray
    next_eval: int  # train env steps of the next periodic evaluation
    interp: PreferenceInterpolator | None = None
    evals: list[int] = field(default_factory=list)  # train env steps at each evaluation
    credit: float = 0.0  # gradient updates owed
    next_step: int = 0  # the batched step a resumed run goes on from

    def collect(self, t: int, n_pre: int) -> None:
        """Batched step t of every copy (random actions before ``learning_starts``), stored;
        after the pre-run a copy whose episode ended draws a new w within its partition."""
        cfg, rec, low, high = self.cfg, self.rec, self.low, self.high
        B = len(self.w_env)
        z = self.obs_norm.normalize(self.obs[None], update=True)[0]
        if rec.train_env_steps < cfg.learning_starts:
            a = self.rng.uniform(low, high, size=(B, len(low)))
        else:
            a = self.agent.act(z, self.w_env).astype(np.float64)
            a += self.rng.normal(size=a.shape) * cfg.expl_noise * (high - low) / 2
            a = np.clip(a, low, high)
        st = self.sim.step(a)
        self.buf.add(self.obs, a, st.objectives, st.final_obs, st.terminated, self.w_env)
        rec.train_env_steps += B
        if t >= n_pre:
            for i in st.episodes.index:  # a new episode: a new w within the partition
                self.w_env[i] = sample_in_cell(self.grid, int(self.cells[i]), self.rng)
        self.obs = st.obs

    def learn(self) -> None:
        """The gradient updates owed (``update_ratio`` per env step from ``learning_starts``
        on), made once a minibatch is stored."""
        cfg = self.cfg
        if self.rec.train_env_steps >= cfg.learning_starts:
            self.credit += len(self.w_env) * cfg.update_ratio
        if self.buf.n >= cfg.batch_size:
            while self.credit >= 1.0:
                self.credit -= 1.0
                PDMORL._update(self.agent, self.buf, self.obs_norm, self.interp, self.rng, cfg,
                               self.task_id, len(self.evals))

    def evaluate(self) -> np.ndarray:
        """Evaluate the grid weights, record them (offered to the EP) and refit w̃; (P, m)."""
        try:
            f, steps = self.evaluator.evaluate(self.policy, self.obs_norm)
        except NonFiniteActionError as err:
            raise MOPPODivergedError(self.task_id, [0], len(self.evals), "actions") from err
        self.rec.record(f, self.grid, len(self.evals), steps)
        self.evals.append(self.rec.train_env_steps)
        self.interp = PreferenceInterpolator(self.grid, f)
        return f


class PDMORL(AlgorithmBase):
    """PD-MORL-lite; see the module docstring."""

    name = "PD-MORL"
    config_class = PDMORLConfig
    task_kinds = frozenset({"mujoco"})
    a_posteriori = True
    checkpoints = True

    def run(self, task_id: str, budget: Budget, seed: int, decision_maker: Any = None,
            config: PDMORLConfig | dict | None = None, progress: bool = True,
            checkpoint: Checkpoint | None = None) -> RunResult:
        """One run; with ``checkpoint`` the state (agent, optimisers, replay buffer, normaliser,
        simulators, RNG streams, interpolator) is saved after each evaluation and a run that
        finds one resumes from it (:mod:`pbmorl.core.checkpoint`)."""
        cfg = PDMORLConfig.coerce(config)
        spec = envs.task_spec(task_id)
        if not self.applies_to(spec.kind):
            raise ValueError(f"PD-MORL runs on the MuJoCo tasks only ({envs.MUJOCO_TASK_IDS}), "
                             f"not {task_id}")
        B = cfg.num_envs or len(das_dennis(spec.n_obj, 5))
        total = budget.total(1)
        n_steps = iterations_for(self.name, task_id, total, B, f"one batched step of {B} copies")
        n_pre = max(1, round(cfg.prerun_share * total / B))
        if n_steps < n_pre + 1:
            raise ValueError(f"PD-MORL on {task_id}: budget {total} gives {n_steps} batched steps "
                             f"of {B} copies; the key-preference pre-run takes {n_pre} and at "
                             "least one more is needed")
        torch.set_num_threads(cfg.torch_threads)
        tr = resume_or_start(checkpoint,
                             lambda: self._setup(task_id, budget, seed, cfg, B, n_steps, n_pre))
        bar = resumed_bar(n_steps * B, f"{self.name} {task_id} seed {seed}", progress,
                          tr.next_step * B, "step")
        with stops_keep_partial(tr.rec, bar):
            for t in range(tr.next_step, n_steps):
                tr.collect(t, n_pre)
                bar.update(B)
                tr.learn()
                if t == n_pre - 1:  # the key solutions; the interpolator from here on
                    tr.rec.extra["key_objectives"] = tr.evaluate().tolist()
                    for i in range(B):
                        tr.w_env[i] = sample_in_cell(tr.grid, int(tr.cells[i]), tr.rng)
                elif tr.rec.train_env_steps >= tr.next_eval or t == n_steps - 1:
                    tr.evaluate()
                    tr.next_eval += cfg.eval_every
                else:
                    continue
                save_point(tr, t + 1, checkpoint, "next_step")  # an update block ends
        tr.rec.extra.update({"updates": tr.agent.updates, "evaluated_at": tr.evals})
        return tr.rec.result()

    def _setup(self, task_id: str, budget: Budget, seed: int, cfg: PDMORLConfig, B: int,
               n_steps: int, n_pre: int) -> _Training:
        """The simulator (B copies), evaluator, agent, buffer and record of a run of
        ``n_steps`` batched steps, the first ``n_pre`` the pre-run."""
        spec = envs.task_spec(task_id)
        m, d = spec.n_obj, spec.obs_dim
        grid = das_dennis(m, 5)
        sim = envs.make_batched(task_id, B, seed=seed, **cfg.env_options)
        low, high = sim.action_low.astype(np.float64), sim.action_high.astype(np.float64)
        eval_opts = {k: v for k, v in cfg.env_options.items() if k != "nthread"}
        episodes = cfg.eval_episodes or MOPPOConfig().resolve(task_id).eval_episodes
        evaluator = Evaluator(task_id, len(grid), episodes, seed + _EVAL_SEED_OFFSET, eval_opts)
        agent = Agent(d, m, low, high, cfg, seed)
        buf = ReplayBuffer(min(cfg.buffer_size, n_steps * B), d, len(low), m)
        rng = np.random.default_rng(np.random.SeedSequence([seed, 23]))
        cells = np.arange(B) % len(grid)
        w_env = grid[cells].copy()  # the pre-run trains each copy on its partition's centre
        rec = RunRecorder(self.name, task_id, seed, budget, cfg, m)
        rec.extra.update({"prerun_env_steps": n_pre * B, "num_envs": B,
                          "action_low": low.tolist(), "action_high": high.tolist()})
        return _Training(cfg, task_id, sim, evaluator, agent, _GridPolicy(agent, grid),
                         ObsNormalizer(1, d), buf, rng, grid, cells, w_env, rec, low, high,
                         sim.reset(), n_pre * B + cfg.eval_every)

    @staticmethod
    def _update(agent: Agent, buf: ReplayBuffer, obs_norm: ObsNormalizer,
                interp: PreferenceInterpolator | None, rng: np.random.Generator,
                cfg: PDMORLConfig, task_id: str, iteration: int) -> None:
        """Sample a minibatch, relabel part of its preferences, and update the agent."""
        idx = rng.integers(0, buf.n, size=cfg.batch_size)
        w = buf.w[idx].copy()
        relabel = rng.random(cfg.batch_size) < cfg.relabel_fraction
        w[relabel] = rng.dirichlet(np.ones(w.shape[1]), size=int(relabel.sum()))
        s = obs_norm.normalize(buf.s[idx][None], update=False)[0]
        s2 = obs_norm.normalize(buf.s2[idx][None], update=False)[0]

        def t(x: np.ndarray) -> torch.Tensor:
            return torch.as_tensor(x, dtype=torch.float32)

        w_tilde = None if interp is None else t(interp(w))
        try:
            agent.update(t(s), t(buf.a[idx]), t(buf.r[idx]), t(s2), t(buf.term[idx]), t(w),
                         w_tilde)
        except FloatingPointError as err:
            raise MOPPODivergedError(task_id, [0], iteration, f"PD-MORL {err}") from err
