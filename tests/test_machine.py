"""A record says which machine made it (reproduce.grid.machine), and that never changes its
identity."""

from __future__ import annotations

import numpy as np

from envs.batched import default_threads
from pbmorl.core.interface import RunResult
from reproduce.grid.budgets import get_budget
from reproduce.grid.experiments import EXPERIMENTS
from reproduce.grid.machine import cpu_fields, machine_info
from reproduce.grid.runner import RunSpec, execute
from reproduce.grid.store import RecordStore

# two processors of a /proc/cpuinfo (abridged); the second differs, to show only the first counts
CPUINFO = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 25
model\t\t: 17
model name\t: AMD EPYC 9R14
stepping\t: 1
flags\t\t: fpu sse4_2 avx2 fma avx avx512f avx512bw bogus

processor\t: 1
vendor_id\t: GenuineIntel
cpu family\t: 6
model\t\t: 143
model name\t: Intel Xeon
flags\t\t: fpu amx_tile
"""


def test_cpu_fields_reads_the_first_processor_and_its_simd_flags_in_order():
    assert cpu_fields(CPUINFO) == {
        "vendor_id": "AuthenticAMD", "cpu family": "25", "model": "17",
        "model name": "AMD EPYC 9R14", "simd": ["sse4_2", "avx", "avx2", "fma", "avx512f",
                                                 "avx512bw"]}
    assert cpu_fields("") == {"simd": []}


def test_a_run_records_its_machine_and_a_record_from_another_machine_still_loads(tmp_path):
    spec = RunSpec("MOMPO", "MO-Swimmer-v2", "f1", 0, "test", 512,
                   {"moppo": {"num_envs": 2, "num_steps": 64, "num_minibatches": 4,
                              "update_epochs": 1, "torch_threads": 1}})
    result = execute(spec)
    here = dict(result.extra["machine"])
    assert here.pop("threads") == {"physics": default_threads(), "update": 1}
    assert here == machine_info() and here["simd"] is not None and "torch" in here
    # a record made elsewhere: the same run, another CPU; the cache loads it as finished
    other = EXPERIMENTS["table6"].specs(get_budget("smoke"), [0], only=["MO-Swimmer-v2"])[0]
    F = np.array([[1.0, 2.0]])
    r = RunResult(other.algorithm, other.task_id, 0, other.run_budget, {}, F, np.full_like(F, .5))
    r.extra.update({"run_spec": other.to_dict(), "run_spec_hash": other.spec_hash,
                    "machine": {**here, "model name": "Intel Xeon", "simd": ["avx2"]}})
    store = RecordStore(tmp_path)
    store.save(other, r)
    loaded = store.load(other)
    assert loaded is not None and loaded.extra["machine"]["model name"] == "Intel Xeon"
