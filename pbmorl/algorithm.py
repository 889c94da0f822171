"""PBMORL (paper Alg. 1): seeding, then rounds of preference elicitation and policy optimisation.

1. **Seeding** (§3.1): Das–Dennis weights (H = 5), one fresh policy each, trained by MOPPO for
   the seeding share of the budget (Table 4: 5% for MuJoCo, 1% for MMSD).
2. **Rounds** of ``iterations_per_round`` MOPPO iterations (st_r; the authors' ``update_iter`` =
   10): the q queries are spread evenly over the rounds after seeding (several per round when
   there are fewer rounds than queries). A query picks two distinct candidates (the round's
   policies plus the EP, deduplicated by objective vector) by the acquisition of eq. 2 (a seeded
   random pair for the first query, and always under ``consultation="random"``), asks the
   decision maker, and refits the preference model. Preference translation (§3.2.3,
   :mod:`pbmorl.translate`) then ranks the **population** Π_c of stored policies
   (:mod:`pbmorl.stored`: PGMORL's performance buffers over every evaluated policy, as the
   authors' code reads the paper's "candidate policies") and restores the next K tasks into the
   slots: κ1 = floor(0.8·K) exploitation tasks continuing from stored policies (parameters,
   normalisers, optimiser state) and K − κ1 exploration tasks. As in Alg. 1, translation follows
   elicitation, so it runs only in rounds with a query; the other rounds keep training the
   current tasks. ñ_π of eq. 2 counts queries per policy id (a slot's policy keeps its id while
   it trains; an exploration task is a new policy). The GP's inputs are normalised by the bounds
   of every objective vector evaluated so far (method.md).
3. **EP pruning** (the authors' code, ``morl/pbmorl.py``; the paper is silent; method.md "Rounds
   and queries"): after every ``ep_prune_every`` rounds (10: the authors prune when their round
   counter, which they call ``iteration``, is a multiple of 10) the EP keeps its best
   ``ep_prune_keep`` (85%) by the model's mean, stopping at a negative mean (the best member is
   always kept). ``ep_prune=False`` turns it off.
4. **Output**: the EP, the non-dominated set of every policy evaluated from the end of seeding on
   (the policies seeding ends with included), negative components kept.
5. **When policies are evaluated** (``evaluation``): after every MOPPO iteration (``"iteration"``,
   the default and every MuJoCo and MMSD table's setting: the authors' code evaluates each
   iteration's policies in its MOPPO workers, as PGMORL's does, and offers all of them to the EP
   and the population), or only after the last iteration of seeding and of each round
   (``"round"``, the suite's setting for the Go2 at ``go2-8m``, issue 33). Every
   decision of the method reads the policies as a round ends: the queries pick from the round's
   last evaluation and the EP, translation ranks the stored population, and the EP is what the
   run returns. ``"round"`` drops the evaluations inside a round, so the EP and the performance
   buffers hold round-end policies only, and saves their cost: on the Go2 one evaluation of the
   6 policies (5 test runs of 20 s) took 0.29 of a run's wall time (3.9 s against 9.4 s of
   training per iteration on one Zen 3 core, 2026-12-24). The test episodes are the task's
   (5 on the Go2) either way, so the EP in the record and Table 1 are scored as before.

The settings are :class:`pbmorl.config.PBMORLConfig`; how a budget becomes seeding, rounds and
queries is :mod:`pbmorl.budget_plan` (both re-exported here).

Budget: ``budget.total(K)`` training env steps, K × B under the paper's protocol (every
parallel policy is charged B, ``Budget(B, per_task=True)``), B under ``equal-compute``.

Variants are configuration: ``preference_model`` ("gp", "ranksvm" for RSMORL, "linear" for
WLMORL), ``consultation`` ("random" for RQ3), ``seeding_scalarization="tch"`` for PBMORL-TCH, and
every hyperparameter the paper varies (κ1/κ2, α, β, η, queries, seeding share).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from pbmorl.budget_plan import RunPlan, check_budget, query_schedule
from pbmorl.config import PBMORLConfig
from pbmorl.consult import PreferenceData, random_pair, select_pair
from pbmorl.core.archive import prune_by_utility
from pbmorl.core.checkpoint import Checkpoint
from pbmorl.core.decision import QueryContext, ask, final_choice, wants_context
from pbmorl.core.interface import AlgorithmBase, Budget, RunResult
from pbmorl.core.moppo import MOPPO
from pbmorl.core.recording import RunRecorder, slot_snapshots
from pbmorl.core.run import (
    Resumable,
    checkpoint_for,
    record_step,
    resumable_range,
    resume_or_start,
    resumed_bar,
    stops_keep_partial,
    train_unrecorded,
)
from pbmorl.preference.gp import EvidenceSelectedGP, PreferenceGP
from pbmorl.stored import StoredPopulation
from pbmorl.translate import translate

__all__ = ["PBMORL", "PBMORLConfig", "query_schedule", "check_budget"]


def _make_model(cfg: PBMORLConfig, seed: int):
    if cfg.preference_model == "gp":
        if cfg.gp_hyperparameters == "evidence":
            return EvidenceSelectedGP(tie_margin=cfg.gp_tie_margin)
        return PreferenceGP(cfg.gp_lengthscale, cfg.gp_outputscale, cfg.gp_tie_margin)
    if cfg.preference_model == "ranksvm":
        from pbmorl.preference.ranksvm import RankSVM
        return RankSVM()
    from pbmorl.preference.linear import LinearWeightPosterior
    return LinearWeightPosterior(seed=seed)


@dataclass(eq=False)
class _Run(Resumable):
    """The state of one PBMORL run, shared by its phases (seed, elicit, translate, train)."""

    cfg: PBMORLConfig
    plan: RunPlan
    task_id: str
    trainer: MOPPO
    rec: RunRecorder
    rng: np.random.Generator
    model: Any
    population: StoredPopulation
    bar: Any
    decision_maker: Any
    data: PreferenceData = field(default_factory=PreferenceData)
    fitted: bool = False
    it: int = 0
    F_now: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    lineage: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    next_id: int = 0
    seen_lo: np.ndarray = field(default_factory=lambda: np.zeros(0))
    seen_hi: np.ndarray = field(default_factory=lambda: np.zeros(0))
    with_context: bool = False
    snapshots: dict[tuple[float, ...], dict] = field(default_factory=dict)
    measured: dict[tuple[float, ...], dict] = field(default_factory=dict)
    keep_policy: Any = None  # the recorder's slot snapshots (EP policies)
    next_round: int = 0  # the loop position a checkpoint resumes from
    transient = ("bar", "keep_policy")  # not pickled: remade by ready()

    def ready(self, progress: bool) -> _Run:
        """Fresh or loaded from a checkpoint: a progress bar from where the run is, and the
        recorder's snapshot function over the trainer."""
        self.bar = resumed_bar(self.plan.iterations,
                               f"PBMORL {self.task_id} seed {self.rec.seed}", progress, self.it)
        self.keep_policy = slot_snapshots(self.trainer, self.cfg.env_options)
        return self


class PBMORL(AlgorithmBase):
    """The method; see the module docstring."""

    name = "PBMORL"
    config_class = PBMORLConfig
    queries = True
    parallel = True
    checkpoints = True

    @classmethod
    def evaluated_share(cls, task_id: str, budget: Budget,
                        config: dict[str, Any] | None = None) -> float:
        """1, or under ``evaluation="round"`` the end of seeding and each round's end over
        the run's iterations."""
        cfg = PBMORLConfig.coerce(config)
        if cfg.evaluation == "iteration":
            return 1.0
        plan = check_budget(task_id, budget, cfg)
        return (plan["rounds"] + 1) / plan["iterations"]

    def run(self, task_id: str, budget: Budget, seed: int, decision_maker: Any = None,
            config: PBMORLConfig | dict | None = None, progress: bool = True,
            checkpoint: Checkpoint | None = None) -> RunResult:
        """One run; with ``checkpoint`` the state is saved after seeding and after rounds
        (:mod:`pbmorl.core.checkpoint`) and a run that finds one resumes from it, with the
        checkpoint's copy of the (simulated) decision maker. A DM that is not ``checkpointable``
        (the browser page) turns checkpoints off: its session replays instead. A DM's final
        choice (the Go2 profiles' ``choice``) goes into ``extra["chosen"]``."""
        cfg = PBMORLConfig.coerce(config)
        cfg.validate()
        if decision_maker is None:
            raise ValueError("PBMORL needs a decision maker "
                             "(e.g. pbmorl.core.decision.SimulatedDM)")
        checkpoint = checkpoint_for(checkpoint, decision_maker)
        st = resume_or_start(checkpoint, lambda: self._setup(
            task_id, budget, seed, decision_maker, cfg, progress)).ready(progress)
        with stops_keep_partial(st.rec, st.bar):
            if st.it < st.plan.seeding:
                self._seed(st)
                if checkpoint is not None:
                    checkpoint.maybe_save(st)
            for r in resumable_range(st, len(st.plan.round_iters), checkpoint, "next_round"):
                self._round(st, r, st.plan.round_iters[r])
            if st.with_context:  # the end: the EP as it stands, no pair
                st.decision_maker.receive_context(self._context(st, None))
                choice = final_choice(st.decision_maker)  # this run's DM (a checkpoint's copy)
                if choice is not None:
                    st.rec.extra["chosen"] = choice
        return st.rec.result()

    def _setup(self, task_id: str, budget: Budget, seed: int, decision_maker: Any,
               cfg: PBMORLConfig, progress: bool) -> _Run:
        """The plan, the trainer (seeding with ``seeding_scalarization``), the record and the
        run state."""
        plan = RunPlan.of(task_id, budget, cfg)
        K, m = plan.weights.shape
        trainer = MOPPO(task_id, plan.weights,
                        replace(plan.moppo, scalarization=cfg.seeding_scalarization), seed=seed,
                        total_iterations=plan.iterations, env_options=cfg.env_options)
        # the EP keeps points with a negative component (method.md: PGMORL's dropping of them is
        # a defect of the reference code not to reproduce)
        rec = RunRecorder(self.name, task_id, seed, budget, cfg, m)
        rec.extra.update({"seeding_iterations": plan.seeding, "rounds": len(plan.round_iters),
                          "last_round_iterations": plan.round_iters[-1],
                          "query_schedule": plan.schedule.tolist(), "predictions": [],
                          "ep_pruned": []})
        return _Run(cfg, plan, task_id, trainer, rec,
                    np.random.default_rng(np.random.SeedSequence([seed, 7])),
                    _make_model(cfg, seed),
                    StoredPopulation(m, cfg.buffer_size, cfg.buffer_directions), None,
                    decision_maker, F_now=np.zeros((K, m)), lineage=np.arange(K), next_id=K,
                    seen_lo=np.full(m, np.inf), seen_hi=np.full(m, -np.inf),
                    with_context=wants_context(decision_maker))

    def _seed(self, st: _Run) -> None:
        """§3.1: the seeding iterations; the policies seeding ends with are the first
        candidates (the EP starts there). Weighted sums from then on."""
        every = st.cfg.evaluation == "iteration"
        for s_it in range(st.plan.seeding):
            last = s_it == st.plan.seeding - 1
            self._train(st, offer=last, evaluate=every or last)
        st.trainer.scalarization = "ws"

    def _round(self, st: _Run, r: int, n_iters: int) -> None:
        """Round r: elicit, translate (Alg. 1: only when the DM was queried), train ``n_iters``
        iterations, and prune the EP every ``ep_prune_every`` rounds."""
        if self._elicit(st, r, int(st.plan.schedule[r])):
            self._translate(st, r)
        every = st.cfg.evaluation == "iteration"
        for i in range(n_iters):
            self._train(st, offer=True, evaluate=every or i == n_iters - 1)
        if st.cfg.ep_prune and (r + 1) % st.cfg.ep_prune_every == 0:
            self._prune(st, r)

    @staticmethod
    def _train(st: _Run, offer: bool, evaluate: bool = True) -> None:
        """One MOPPO iteration of every slot; where it is ``evaluate``d, record the evaluation,
        offer it to the EP (``offer``) and to the population, keep what queries may show."""
        trainer, rec = st.trainer, st.rec
        if not evaluate:  # ``evaluation="round"`` inside a round: training only
            train_unrecorded(trainer, rec, st.bar)
            st.it += 1
            return
        step = trainer.step()
        record_step(rec, step, st.it, offer=offer, snapshot=st.keep_policy,
                    tags=[{"policy": int(p)} for p in st.lineage])
        st.F_now = step.objectives
        st.population.offer(trainer, st.F_now, st.lineage)
        if step.measures or st.with_context:
            live = {tuple(float(x) for x in F) for F in rec.archive.objectives}
            keys = [tuple(float(x) for x in st.F_now[k]) for k in range(trainer.K)]
        if step.measures:  # the measures of every vector a query may show (Go2)
            st.measured = {k: v for k, v in st.measured.items() if k in live}
            for k, key in enumerate(keys):
                st.measured[key] = {name: float(v[k]) for name, v in step.measures.items()}
        if st.with_context:  # keep the snapshot of every policy a query or the EP may show
            st.snapshots = {k: v for k, v in st.snapshots.items() if k in live}
            for k, key in enumerate(keys):
                st.snapshots[key] = trainer.snapshot(k)
        st.seen_lo = np.minimum(st.seen_lo, st.F_now.min(axis=0))
        st.seen_hi = np.maximum(st.seen_hi, st.F_now.max(axis=0))
        st.it += 1
        st.bar.update(1)
        st.bar.set_postfix(env_steps=rec.train_env_steps, queries=len(rec.queries),
                           ep=len(rec.archive), population=len(st.population))

    def _elicit(self, st: _Run, r: int, n_queries: int) -> int:
        """Round r's queries on the round's policies plus the EP; returns how many were asked."""
        cfg, rec = st.cfg, st.rec
        cand_F = np.concatenate([st.F_now, rec.archive.objectives])
        cand_id = np.concatenate([st.lineage, [t["policy"] for t in rec.archive.tags]])
        _, first = np.unique(cand_F, axis=0, return_index=True)
        keep = np.sort(first)  # deduplicated by vector, the round's policies first
        cand_F, cand_id = cand_F[keep], cand_id[keep].astype(int)
        asked = 0
        for _ in range(n_queries):
            if len(cand_F) < 2:
                break
            if cfg.consultation == "random" or not st.fitted:
                i, j = random_pair(len(cand_F), st.rng)
            else:
                mean, var = st.model.predict(cand_F)
                i, j = select_pair(mean, var, st.data.counts(cand_id), len(rec.queries),
                                   cfg.alpha)
            if st.with_context:
                st.decision_maker.receive_context(self._context(st, (cand_F[i], cand_F[j])))
            answer = ask(st.decision_maker, cand_F[i], cand_F[j])
            st.data.add(cand_F[i], cand_F[j], int(answer), cand_id[i], cand_id[j])
            rec.queries.append({"round": r, "env_steps": rec.train_env_steps,
                                "pair": [cand_F[i].tolist(), cand_F[j].tolist()],
                                "policies": [int(cand_id[i]), int(cand_id[j])],
                                "answer": int(answer)})
            st.model.fit(np.array(st.data.X), np.array(st.data.comparisons),
                         bounds=(st.seen_lo, st.seen_hi))
            st.fitted = True
            asked += 1
        return asked

    @staticmethod
    def _translate(st: _Run, r: int) -> None:
        """§3.2.3 over the population Π_c: the next K tasks, restored into the slots."""
        cfg, trainer = st.cfg, st.trainer
        cands = st.population.candidates(trainer, st.F_now, st.lineage)
        F_c = np.array([c.objectives for c in cands])
        mean, var = st.model.predict(F_c)
        tasks = translate(mean, var, np.array([c.weight for c in cands]), cfg.beta, cfg.kappa1,
                          cfg.eta, cfg.dense_divisions, st.rng, n_tasks=trainer.K)
        st.rec.extra["predictions"].append({
            "round": r, "env_steps": st.rec.train_env_steps, "objectives": F_c.tolist(),
            "mean": np.asarray(mean).tolist(), "var": np.asarray(var).tolist(),
            "policies": [c.policy for c in cands],
            "tasks": [{"source": t.source, "kind": t.kind, "weight": t.weight.tolist()}
                      for t in tasks]})
        st.next_id = st.population.apply(trainer, tasks, cands, st.lineage, st.next_id)

    @staticmethod
    def _prune(st: _Run, r: int) -> None:
        """The authors' EP pruning by the model's mean (module docstring)."""
        archive = st.rec.archive
        if not st.fitted or len(archive) == 0:
            return
        mean, _ = st.model.predict(archive.objectives)
        keep = prune_by_utility(np.asarray(mean, dtype=float), st.cfg.ep_prune_keep)
        st.rec.extra["ep_pruned"].append({"round": r, "before": len(archive),
                                          "after": len(keep)})
        archive.retain(keep)

    @staticmethod
    def _context(st: _Run, pair: tuple[np.ndarray, np.ndarray] | None) -> QueryContext:
        """The context of a query on ``pair`` (None: the run's end): the EP with the model's
        predictions (read-only: the model is copied before it predicts), and the snapshots and
        measures of the vectors shown."""
        rec, snapshots, measured = st.rec, st.snapshots, st.measured
        ep = rec.archive.objectives.copy()
        mean = var = None
        if st.fitted and len(ep):
            mean, var = copy.deepcopy(st.model).predict(ep)
            mean, var = np.asarray(mean, dtype=float), np.asarray(var, dtype=float)
        keys = [tuple(float(x) for x in F) for F in (pair if pair is not None else ())]
        keys += [tuple(float(x) for x in F) for F in ep]
        return QueryContext(
            task_id=st.task_id, pair=None if pair is None else (pair[0].copy(), pair[1].copy()),
            query_index=len(rec.queries), n_queries=st.cfg.n_queries,
            env_steps=rec.train_env_steps, ep=ep, ep_mean=mean, ep_var=var,
            snapshots={k: snapshots[k] for k in keys if k in snapshots},
            measures={k: dict(measured[k]) for k in keys if measured and k in measured},
            obs_clip=float(st.trainer.cfg.obs_clip), norm_eps=float(st.trainer.cfg.norm_eps))
