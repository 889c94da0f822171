"""The chosen policy a record keeps in itself (extra["chosen"]["policy"], the Go2's tables):
read back as the EP member it names, and copied into a table's policy file where the run's
policies file is gone."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np

from pbmorl.core.snapshots import ACTING_KEYS, encode_policy
from reproduce.grid.policy_files import chosen_policy
from reproduce.report.cell_policies import write_policy_file

F = [[3.0, 1.0], [2.0, 2.0], [1.0, 3.0]]


def _acting(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    arrays = {k: rng.normal(size=(3, 2)) for k in ACTING_KEYS if k != "meta"}
    arrays["meta"] = np.array(json.dumps({"weight": [0.5, 0.5]}))
    return arrays


def _result(chosen_F, policy: dict | None) -> SimpleNamespace:
    chosen = {"objectives": chosen_F, "policy": encode_policy(policy) if policy else None}
    return SimpleNamespace(ep_objectives=F, extra={"chosen": chosen}, config={"c": 1})


def test_the_chosen_policy_is_the_ep_member_with_its_vector():
    acting = _acting(0)
    i, arrays = chosen_policy(_result([2.0, 2.0], acting))
    assert i == 1
    assert all(np.array_equal(arrays[k], v) for k, v in acting.items() if k != "meta")


def test_no_chosen_policy_when_the_vector_is_no_member_or_none_is_kept():
    assert chosen_policy(_result([2.0, 2.5], _acting(0))) is None
    assert chosen_policy(_result([2.0, 2.0], None)) is None
    assert chosen_policy(SimpleNamespace(ep_objectives=F, extra={})) is None


def test_a_table_policy_file_is_copied_from_the_record_without_a_policies_file(tmp_path):
    acting = _acting(1)
    path = tmp_path / "cell.npz"
    cell = {"table": "table1", "task": "Go2-v0", "preference": "high", "column": "PBMORL s0",
            "algorithm": "PBMORL", "seed": 0, "eps_star": None, "budget": "b", "protocol": "p"}
    record = str(tmp_path / "absent.json")
    assert write_policy_file(record, _result([1.0, 3.0], acting), str(path), cell, None) is None
    with np.load(path, allow_pickle=False) as data:
        assert np.array_equal(data["objectives"], F[2])
        assert json.loads(str(data["cell"]))["ep_index"] == 2
        assert data["policy/a_w1"].dtype == np.float32
        assert np.array_equal(data["policy/a_w1"], acting["policy/a_w1"].astype(np.float32))
    # a preference asks for the ε*-setting member, which only a policies file has
    why = write_policy_file(record, _result([1.0, 3.0], acting), str(path), cell, "f1")
    assert why.startswith("no policies file beside") and not path.exists()
