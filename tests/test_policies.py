"""EP policies beside run records (issue 19, item 8): the recorder keeps the policy of every EP
member, the record store writes them to ``<record>.policies.npz`` (no pickle), and a member
restored into a fresh MOPPO evaluates to exactly its recorded objective vector."""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np
import pytest

from pbmorl.core.interface import Budget, RunResult
from pbmorl.core.moppo import MOPPO, MOPPOConfig
from pbmorl.core.recording import POLICY_TAG, RunRecorder, restore_policy
from reproduce.grid.runner import execute
from reproduce.grid.store import (
    POLICIES_FORMAT,
    RecordStore,
    RunSpec,
    load_policies,
    policies_path,
    write_policies,
)

TINY = {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 1,
        "torch_threads": 1}
TASK = "MO-Swimmer-v2"
RUNS = {  # algorithm → (preference, extra config): 2-3 iterations of 64 steps per policy
    "RA": ("none", {}),
    "MORL-Adaptation": ("f1", {}),  # one conditioned policy (its eval condition is stored)
    "PBMORL": ("f1", {"iterations_per_round": 1, "n_queries": 2, "seeding_share": 0.02}),
}


def _spec(algorithm: str) -> RunSpec:
    preference, extra = RUNS[algorithm]
    return RunSpec(algorithm, TASK, preference, 0, "tiny", 3 * 64, {"moppo": TINY, **extra})


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[RunSpec, RunResult]]:
    return {name: (_spec(name), execute(_spec(name))) for name in RUNS}


@pytest.fixture
def ra(runs):
    return runs["RA"]


def test_the_store_writes_one_policy_per_ep_member(ra, tmp_path):
    spec, result = ra
    store = RecordStore(tmp_path)
    store.save(spec, result)
    record_path, path = store.path(spec), store.policies_path(spec)
    assert path == record_path[:-len(".json")] + ".policies.npz" == policies_path(record_path)
    n = len(result.ep_objectives)
    assert n >= 2 and len(result.policies) == n
    with open(record_path) as fh:
        record = json.load(fh)
    with np.load(path, allow_pickle=False) as data:
        assert str(data["format"]) == POLICIES_FORMAT
        assert str(data["record_checksum"]) == record["checksum"]
        assert data["members"].tolist() == list(range(n))
        members = {key.split("/")[0] for key in data.files if "/" in key}
        assert members == {f"ep{i}" for i in range(n)}
        for i in range(n):
            np.testing.assert_array_equal(data[f"ep{i}/objectives"], result.ep_objectives[i])
            meta = json.loads(str(data[f"ep{i}/meta"]))
            assert meta["task_id"] == TASK and meta["format"] == "pbmorl-policy-v1"
            np.testing.assert_array_equal(meta["weight"], result.ep_weights[i])
            for key in ("policy/a_w1", "policy/log_std", "obs_rms/mean", "obs_rms/var",
                        "ret_rms/var", "source"):
                assert f"ep{i}/{key}" in data.files
        assert not [k for k in data.files if "/adam/" in k]  # optimiser moments are not kept
    # the atomic write leaves nothing else beside the record
    assert sorted(os.listdir(os.path.dirname(record_path))) == sorted(
        [os.path.basename(record_path), os.path.basename(path)])
    loaded = load_policies(path, members=[1])
    assert loaded.available == tuple(range(n)) and list(loaded.members) == [1]
    assert loaded.record_checksum == record["checksum"]


@pytest.mark.parametrize("algorithm", list(RUNS))
def test_a_restored_member_evaluates_to_its_recorded_vector(runs, algorithm, tmp_path):
    spec, result = runs[algorithm]
    store = RecordStore(tmp_path)
    store.save(spec, result)
    stored = store.load_policies(spec)
    assert stored is not None and stored.available == tuple(range(len(result.ep_objectives)))
    cfg = MOPPOConfig(**TINY)
    for i, arrays in stored.members.items():
        meta = json.loads(str(arrays["meta"]))
        trainer = MOPPO(TASK, np.asarray(meta["weight"]), cfg, seed=spec.seed,
                        condition_dim=meta["condition_dim"])
        fresh, _ = trainer.evaluate()
        restore_policy(trainer, 0, arrays)
        F, _ = trainer.evaluate()  # the trainer's own evaluator: the evaluation protocol
        assert F[0].tolist() == result.ep_objectives[i].tolist(), (algorithm, i)
        assert F[0].tolist() != fresh[0].tolist()  # the stored parameters made the difference
    if algorithm == "MORL-Adaptation":  # conditioned on the DM's weight in evaluation
        assert all("eval/condition" in a for a in stored.members.values())


def test_record_json_is_unchanged_by_the_feature(ra, tmp_path):
    spec, result = ra
    bare = dataclasses.replace(result, policies=None)
    assert result.policies is not None and bare.to_json() == result.to_json()
    assert bare.to_dict() == result.to_dict() and POLICY_TAG not in result.to_json()
    with_p, without = RecordStore(tmp_path / "a"), RecordStore(tmp_path / "b")
    with_p.save(spec, result)
    without.save(spec, bare)
    with open(with_p.path(spec), "rb") as fa, open(without.path(spec), "rb") as fb:
        assert fa.read() == fb.read()
    assert os.path.exists(with_p.policies_path(spec))
    assert not os.path.exists(without.policies_path(spec))
    # a record round-trips through JSON as before; the loaded one has no policies in memory
    again = RunResult.from_json(result.to_json())
    assert again.to_json() == result.to_json() and again.policies is None


def test_a_record_without_its_policies_file_still_loads(ra, tmp_path):
    spec, result = ra
    store = RecordStore(tmp_path)
    store.save(spec, result)
    os.unlink(store.policies_path(spec))
    loaded = store.load(spec)
    assert loaded is not None and loaded.to_json() == result.to_json()
    assert loaded.policies is None and store.load_policies(spec) is None


def test_a_result_without_policies_removes_a_stale_file(ra, tmp_path):
    spec, result = ra
    store = RecordStore(tmp_path)
    store.save(spec, result)
    assert os.path.exists(store.policies_path(spec))
    store.save(spec, dataclasses.replace(result, policies=None))
    assert not os.path.exists(store.policies_path(spec)) and store.load(spec) is not None


def test_a_failed_policies_write_leaves_neither_file_nor_temp(ra, tmp_path, monkeypatch):
    spec, result = ra
    store = RecordStore(tmp_path)

    def broken(*_a, **_k):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken)
    with pytest.raises(OSError, match="disk full"):
        store.save(spec, result)
    folder = os.path.dirname(store.path(spec))
    assert os.listdir(folder) == []  # no policies file, no temp, and no record either


def test_only_members_with_a_policy_are_written(ra, tmp_path):
    spec, result = ra
    n = len(result.ep_objectives)
    partial = dataclasses.replace(result, policies=[None] * (n - 1) + [result.policies[-1]])
    path = tmp_path / "x.policies.npz"
    assert write_policies(path, partial, "c" * 64)
    loaded = load_policies(path)
    assert loaded.available == (n - 1,) and list(loaded.members) == [n - 1]
    assert not write_policies(tmp_path / "y.npz", dataclasses.replace(result, policies=None), "")
    assert not os.path.exists(tmp_path / "y.npz")
    with pytest.raises(ValueError, match="policies for"):
        write_policies(path, dataclasses.replace(result, policies=result.policies[:1]), "")
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    with pytest.raises(ValueError, match="not a pbmorl-policies-v1 file"):
        load_policies(tmp_path / "other.npz")


def test_the_recorder_snapshots_admitted_points_only_and_drops_leavers():
    calls: list[int] = []

    def snapshot(k: int) -> dict[str, np.ndarray]:
        calls.append(k)
        return {"k": np.array(float(len(calls)))}

    W = np.array([[0.5, 0.5], [0.5, 0.5]])
    rec = RunRecorder("X", TASK, 0, Budget(1), {}, 2)
    assert rec.result().policies is None  # nothing kept: no policies at all
    rec.record(np.array([[1.0, 1.0], [0.5, 0.5]]), W, 0, 0, snapshot=snapshot)
    assert calls == [0]  # the dominated slot 1 was not admitted: not snapshotted
    rec.record(np.array([[5.0, 5.0], [0.0, 0.0]]), W, 1, 0, offer=False, snapshot=snapshot)
    assert calls == [0]  # not offered: nothing taken
    rec.record(np.array([[2.0, 0.0], [0.0, 3.0]]), W, 2, 0, snapshot=snapshot)
    assert calls == [0, 0, 1]
    out = rec.result()
    assert len(out.ep_objectives) == 3 and [float(p["k"]) for p in out.policies] == [1, 2, 3]
    rec.record(np.array([[1.5, 1.5], [0.0, 0.0]]), W, 3, 0, snapshot=snapshot)
    out = rec.result()  # (1.5, 1.5) dominates (1, 1): its policy left the EP with it
    assert out.ep_objectives.tolist() == [[2.0, 0.0], [0.0, 3.0], [1.5, 1.5]]
    assert [float(p["k"]) for p in out.policies] == [2, 3, 4]
    rec.archive.retain(np.array([1]))  # PBMORL's pruning: the policies follow the members
    assert [float(p["k"]) for p in rec.result().policies] == [3]
    rec.offer(np.array([[4.0, 0.0]]), W[:1])  # offered without a snapshot: a member without one
    assert [None if p is None else float(p["k"]) for p in rec.result().policies] == [3, None]
