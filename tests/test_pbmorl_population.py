"""Issue 18's mechanisms: equal training per policy under the paper's protocol, rounds of 10
MOPPO iterations, translation restoring stored policies (with their normalisers) into the slots,
and the authors' EP pruning."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.mompo import MOMPO
from pbmorl.algorithm import PBMORL
from pbmorl.core.archive import ParetoArchive, prune_by_utility
from pbmorl.core.decision import SimulatedDM, prefers_objective
from pbmorl.core.interface import Budget
from pbmorl.core.moppo import MOPPO, MOPPOConfig
from pbmorl.core.weights import das_dennis
from pbmorl.stored import StoredPopulation
from pbmorl.translate import Task
from reproduce.grid.budgets import folder_name, get_budget, protocol_budget
from reproduce.grid.experiments import EXPERIMENTS

TINY = {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 1,
        "torch_threads": 1}
BATCH = 64  # TINY's env steps per slot and iteration
TASK = "MO-Swimmer-v2"


def _pbmorl(budget: Budget, **cfg):
    return PBMORL().run(TASK, budget, seed=0, decision_maker=SimulatedDM(prefers_objective(0)),
                        config={"moppo": TINY, "n_queries": 2, "seeding_share": 0.02, **cfg},
                        progress=False)


def test_paper_protocol_gives_every_policy_b_equal_compute_the_same_total():
    B = BATCH * 22  # 22 iterations of one policy
    paper = protocol_budget(B, "paper")
    pb = _pbmorl(paper)
    mo = MOMPO().run(TASK, paper, 0, SimulatedDM(prefers_objective(0)), {"moppo": TINY},
                     progress=False)
    K = len(das_dennis(2, 5))
    per_policy = {p.slot: 0 for p in pb.points}
    assert len(per_policy) == K
    # PBMORL's every slot and MOMPO's one policy train B env steps, within one iteration
    assert abs(pb.train_env_steps / K - B) < BATCH and abs(mo.train_env_steps - B) < BATCH
    equal = protocol_budget(K * B, "equal-compute")
    pb_eq = _pbmorl(equal)
    mo_eq = MOMPO().run(TASK, equal, 0, SimulatedDM(prefers_objective(0)), {"moppo": TINY},
                        progress=False)
    # the same total for both, within one iteration of all slots
    assert abs(pb_eq.train_env_steps - K * B) < K * BATCH
    assert abs(mo_eq.train_env_steps - K * B) < BATCH


def test_a_round_is_ten_moppo_iterations():
    r = _pbmorl(Budget(BATCH * 21, per_task=True))  # 1 seeding iteration + 2 rounds of 10
    assert r.extra["seeding_iterations"] == 1 and r.extra["rounds"] == 2
    assert r.extra["query_schedule"] == [1, 1]
    # the two queries are asked ten iterations apart, at the start of each round
    steps = [q["env_steps"] for q in r.queries]
    assert steps == [6 * BATCH * 1, 6 * BATCH * 11]
    assert max(p.iteration for p in r.points) == 20


def test_translation_restores_a_stored_policy_with_its_normalisers():
    w = das_dennis(2, 5)
    trainer = MOPPO(TASK, w, MOPPOConfig(**TINY), seed=0, total_iterations=10)
    pop = StoredPopulation(2)
    lineage = np.arange(6)
    step = trainer.step()
    F = np.abs(step.objectives) + 1.0  # positive, so the buffers keep them
    pop.offer(trainer, F, lineage)
    stored = pop.candidates(trainer, F, lineage)
    assert len(stored) >= 1
    src = stored[0]
    for _ in range(2):  # every slot moves on from what was stored
        trainer.step()
    assert not np.array_equal(trainer.obs_norm.rms.mean[0], src.snapshot["obs_rms/mean"])
    new_w = np.array([0.3, 0.7])
    tasks = [Task(0, new_w, "exploit")] + [Task(0, w[k], "explore") for k in range(1, 6)]
    next_id = pop.apply(trainer, tasks, stored, lineage, 6)
    for slot in range(6):
        snap = trainer.snapshot(slot)
        for key in ("obs_rms/mean", "obs_rms/var", "ret_rms/mean", "ret_rms/var", "adam/m/0",
                    "adam/v/0", "policy/" + next(k[7:] for k in snap if k.startswith("policy/"))):
            np.testing.assert_array_equal(snap[key], src.snapshot[key])
    np.testing.assert_array_equal(trainer.weights[0], new_w)
    # the exploit task keeps the stored policy's id; the five explorations are new policies
    assert lineage[0] == src.policy and lineage[1:].tolist() == [6, 7, 8, 9, 10]
    assert next_id == 11


def test_population_is_bounded_by_the_buffers():
    pop = StoredPopulation(2, size=2, n_directions=100)
    trainer = MOPPO(TASK, das_dennis(2, 5), MOPPOConfig(**TINY), seed=0, total_iterations=1)
    rng = np.random.default_rng(0)
    for _ in range(50):
        pop.offer(trainer, rng.uniform(0.1, 10.0, size=(6, 2)), np.arange(6))
    assert len(pop) <= 200
    # within a bucket, the points farthest from the origin stay
    for entries in pop.buffers.buckets.values():
        norms = [np.linalg.norm(F) for F, _ in entries]
        assert norms == sorted(norms, reverse=True) and len(entries) <= 2


def test_ep_pruning_keeps_the_top_85_percent_by_mean():
    mean = np.array([0.5, 2.0, 1.0, 3.0, 0.1, 0.2, 0.3, 0.4, 0.6, 0.7])
    keep = prune_by_utility(mean, 0.85)
    # ceil(0.85·10) = 9 kept: every member but the lowest mean (0.1 at index 4)
    assert len(keep) == math.ceil(8.5) and 4 not in keep.tolist()
    assert keep.tolist()[:3] == [3, 1, 2]
    # the authors' loop stops at the first negative mean...
    neg = np.array([1.0, -0.5, 0.5, -2.0])
    assert prune_by_utility(neg, 0.85).tolist() == [0, 2]
    # ... but the best member always stays (the authors' loop can empty the EP)
    assert prune_by_utility(np.array([-3.0, -1.0]), 0.85).tolist() == [1]
    archive = ParetoArchive(2, allow_negative=True)
    archive.offer(np.array([[1.0, 4.0], [2.0, 3.0], [3.0, 2.0], [4.0, 1.0]]),
                  np.full((4, 2), 0.5), [{"policy": i} for i in range(4)])
    archive.retain(np.array([3, 0]))
    assert [t["policy"] for t in archive.tags] == [0, 3] and len(archive) == 2


def test_ep_is_pruned_every_ten_rounds_in_a_run():
    B = BATCH * 41  # 1 seeding iteration + 4 rounds of 10; prune after every 2nd round
    r = _pbmorl(Budget(B, per_task=True), n_queries=4, ep_prune_every=2)
    pruned = r.extra["ep_pruned"]
    assert [p["round"] for p in pruned] == [1, 3]
    for p in pruned:
        assert p["after"] <= math.ceil(0.85 * p["before"] - 1e-9) and p["after"] >= 1
    off = _pbmorl(Budget(B, per_task=True), n_queries=4, ep_prune_every=2, ep_prune=False)
    assert off.extra["ep_pruned"] == []


def test_specs_carry_the_protocol_into_records_and_folders():
    small = get_budget("small")
    assert small.seeds == 5
    paper_specs = EXPERIMENTS["table6"].specs(small, [0], only=["MO-Swimmer-v2"])
    eq = EXPERIMENTS["table6"].specs(small.with_protocol("equal-compute"), [0],
                                     only=["MO-Swimmer-v2"])
    pb = next(s for s in paper_specs if s.algorithm == "PBMORL")
    pb_eq = next(s for s in eq if s.algorithm == "PBMORL")
    assert pb.run_budget == Budget(500_000, per_task=True)
    assert pb_eq.run_budget == Budget(500_000, per_task=False)
    assert pb.total_env_steps == 6 * 500_000 and pb_eq.total_env_steps == 500_000
    mo = next(s for s in paper_specs if s.algorithm == "MOMPO")
    assert mo.total_env_steps == 500_000
    assert "/small/" in pb.record_path() and "/small-equal-compute/" in pb_eq.record_path()
    assert pb.spec_hash != pb_eq.spec_hash
    assert folder_name("small", "equal-compute") == "small-equal-compute"
    with pytest.raises(ValueError, match="unknown protocol"):
        protocol_budget(10, "total")
