"""The runner: record identity and validation, resume after a kill, locks, interruptions, and the
same records from the in-process, pool and Ray executors (real algorithms at tiny budgets)."""

from __future__ import annotations

import dataclasses
import glob
import json
import os
import signal
import subprocess
import sys
import threading
import time
import warnings

import pytest

from baselines.mompo import MOMPO
from pbmorl.core.interface import AlgorithmBase, RunStoppedError
from reproduce.grid import registry, runner
from reproduce.grid.runner import GridError, RecordStore, RunSpec, execute, run_grid

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SWIM = {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 1,
        "torch_threads": 1}
MMSD = {"num_minibatches": 4, "update_epochs": 1, "torch_threads": 1}
GRID = [
    RunSpec("MOMPO", "MO-Swimmer-v2", "f1", 0, "test", 512, {"moppo": SWIM}),
    RunSpec("MOMPO", "MO-Swimmer-v2", "f2", 1, "test", 512, {"moppo": SWIM}),
    RunSpec("RA", "MO-Swimmer-v2", "none", 0, "test", 6 * 128 * 2, {"moppo": SWIM}),
    RunSpec("MOIA", "MMSD-v1", "f1", 0, "test", 12 * 20 * 5,
            {"n_active": 4, "n_clones": 20, "n_archive": 20}),
    RunSpec("MOMPO", "MMSD-v1", "f3", 0, "test", 1024, {"moppo": MMSD}),
]


def same(a, b) -> bool:
    """Records equal apart from the wall time and the threads the run had (a pool worker has
    one CPU's physics threads, a run in this process every CPU's)."""
    da, db = json.loads(a.to_json()), json.loads(b.to_json())  # copies: the results stay whole
    da.pop("wall_time_s"), db.pop("wall_time_s")
    for d in (da, db):
        d.get("extra", {}).get("machine", {}).pop("threads", None)
    return json.dumps(da) == json.dumps(db)


def leftovers(root) -> list[str]:
    return [p for p in glob.glob(os.path.join(root, "**", ".*"), recursive=True)
            + glob.glob(os.path.join(root, "**", "*.lock*"), recursive=True)]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted grid, in process."""
    root = tmp_path_factory.mktemp("reference")
    return root, run_grid(GRID, root, workers=1, progress=False)


# ---------------------------------------------------------------------------- identity, registry
def test_spec_identity_and_record_path():
    a = RunSpec("MOMPO", "MO-Swimmer-v2", "f1", 0, "smoke", 512, {"b": (1, 2), "a": {"y": 1}})
    b = RunSpec("MOMPO", "MO-Swimmer-v2", "f1", 0, "smoke", 512, {"a": {"y": 1}, "b": [1, 2]})
    assert a == b and hash(a) == hash(b) and a.config_hash == b.config_hash
    assert a.config == {"a": {"y": 1}, "b": [1, 2]} and len(a.config_hash) == 12
    assert RunSpec.from_dict(json.loads(json.dumps(a.to_dict()))) == a
    assert a.record_path("results/runs") == (
        f"results/runs/smoke/MOMPO/MO-Swimmer-v2/f1_s0_{a.config_hash}.json")
    c = dataclasses.replace(a, config={"a": {"y": 2}})
    assert c.config_hash != a.config_hash and c.spec_hash != a.spec_hash
    assert dataclasses.replace(a, env_steps=1024).config_hash == a.config_hash
    assert dataclasses.replace(a, env_steps=1024).spec_hash != a.spec_hash
    for bad in ({"task_id": "../x"}, {"seed": -1}, {"env_steps": 0}, {"budget": ""}):
        with pytest.raises(ValueError):
            dataclasses.replace(a, **bad)
    with pytest.raises(TypeError, match="JSON"):
        dataclasses.replace(a, config={"x": object()})


def test_registry():
    for name, cls in registry.ALGORITHMS.items():
        assert cls.name == name and issubclass(cls, AlgorithmBase)
    assert [n for n, c in registry.ALGORITHMS.items() if c.a_posteriori] == [
        "RA", "PGMORL", "MOIA", "PD-MORL", "Scalarized-PPO"]
    assert [n for n, c in registry.ALGORITHMS.items() if c.queries] == ["PBMORL", "MORAL"]
    assert registry.parallel_policies("META-MORL", "MMSD-v1", {"meta_tasks": 4}) == 4
    assert [registry.parallel_policies(n, "MMSD-v1") for n in ("PBMORL", "MOIA", "MOMPO")] == [
        21, 21, 1]
    assert registry.tasks_for("MOIA") == ["MMSD-v1", "MMSD-ref-v1"]
    assert registry.tasks_for("RA") == list(registry.envs.MUJOCO_TASK_IDS)
    # PGMORL also runs on the Go2 (Fig. 2C); scalarised PPO only there
    assert registry.tasks_for("PGMORL") == [*registry.envs.MUJOCO_TASK_IDS,
                                            *registry.envs.GO2_TASK_IDS]
    assert registry.tasks_for("Scalarized-PPO") == list(registry.envs.GO2_TASK_IDS)
    assert len(registry.tasks_for("PBMORL")) == len(registry.envs.TASKS)
    dm = registry.decision_maker("f2", 2)
    assert dm.utility.__name__ == "prefers_f2" and registry.decision_maker("none", 3) is None
    for bad, m in (("f3", 2), ("f0", 3), ("F1", 3), ("1", 3)):
        with pytest.raises(ValueError):
            registry.decision_maker(bad, m)
    with pytest.raises(ValueError, match="does not apply"):
        registry.check_run("MOIA", "MO-Swimmer-v2", "f1")
    with pytest.raises(ValueError, match="needs a decision maker"):
        registry.check_run("PBMORL", "MMSD-v1", "none")
    with pytest.raises(KeyError, match="unknown algorithm"):
        registry.check_run("NOPE", "MMSD-v1", "f1")


def test_thread_setting_is_fixed():
    spec = RunSpec("MOMPO", "MO-Swimmer-v2", "f1", 0, "test", 512, {"moppo": {"num_envs": 2}})
    assert runner.effective_config(spec)["moppo"] == {"num_envs": 2, "torch_threads": 1}
    assert runner.effective_config(GRID[0])["moppo"]["torch_threads"] == 1
    assert "moppo" not in runner.effective_config(GRID[3])  # MOIA has no MOPPO


# ---------------------------------------------------------------------------- cache and validation
def test_rerun_is_identical_and_skips_finished(reference, tmp_path, monkeypatch):
    _, ref = reference
    again = run_grid(GRID + GRID[:2], tmp_path, workers=1, progress=False)
    assert len(again) == len(GRID) + 2 and again[-2] is again[0]
    assert all(same(a, b) for a, b in zip(again, ref, strict=False))
    assert {r.status for r in ref} == {"ok"}
    assert ref[0].extra["run_spec"] == GRID[0].to_dict()

    def boom(spec, threads=1, **kw):
        raise AssertionError("a finished run was rerun")

    monkeypatch.setattr(runner, "execute", boom)
    cached = run_grid(GRID, tmp_path, workers=1, progress=False)
    assert all(same(a, b) for a, b in zip(cached, ref, strict=True))
    assert leftovers(tmp_path) == []


def test_truncated_or_mismatched_record_is_rerun(reference, tmp_path):
    root, ref = reference
    spec, other = GRID[0], GRID[1]
    for s in (spec, other):
        os.makedirs(os.path.dirname(s.record_path(tmp_path)), exist_ok=True)
    text = open(spec.record_path(root)).read()
    with open(spec.record_path(tmp_path), "w") as fh:  # truncated
        fh.write(text[: len(text) // 2])
    with open(other.record_path(tmp_path), "w") as fh:  # a valid record of another spec
        fh.write(text)
    with pytest.warns(RuntimeWarning, match="invalid run record") as caught:
        got = run_grid([spec, other], tmp_path, workers=1, progress=False)
    named = " ".join(str(w.message) for w in caught)
    assert spec.record_path(tmp_path) in named and other.record_path(tmp_path) in named
    assert same(got[0], ref[0]) and same(got[1], ref[1])
    store = RecordStore(tmp_path)
    assert same(store.load(spec), ref[0]) and same(store.load(other), ref[1])
    # the budget's env steps changed: the same file, a stale record
    stale = dataclasses.replace(spec, env_steps=256)
    assert stale.record_path(tmp_path) == spec.record_path(tmp_path)
    with pytest.warns(RuntimeWarning, match="budget"):
        assert store.load(stale) is None


def test_kill_midway_then_resume_gives_the_uninterrupted_records(reference, tmp_path):
    root, ref = reference
    code = ("import sys; from tests.test_runner import GRID; from reproduce.grid.runner import "
            "run_grid\nif __name__ == '__main__': run_grid(GRID, sys.argv[1], workers=1, "
            "progress=False)")
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], cwd=ROOT)
    first = GRID[0].record_path(tmp_path)
    try:
        deadline = time.monotonic() + 120
        while not os.path.exists(first) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert os.path.exists(first), "the grid wrote no record"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    missing = [s for s in GRID if not os.path.exists(s.record_path(tmp_path))]
    assert missing, "the grid finished before the kill"
    # a dead writer's temporary file, as a kill during a write leaves it
    tmp = os.path.join(os.path.dirname(missing[0].record_path(tmp_path)),
                       "." + os.path.basename(missing[0].record_path(tmp_path)) + ".tmp-h-1")
    open(tmp, "w").write("{")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # breaking the dead process's lock
        resumed = run_grid(GRID, tmp_path, workers=1, progress=False)
    assert all(same(a, b) for a, b in zip(resumed, ref, strict=True))
    assert leftovers(tmp_path) == []
    store, ref_store = RecordStore(tmp_path), RecordStore(root)
    assert all(same(store.load(s), ref_store.load(s)) for s in GRID)


def test_two_drivers_never_run_the_same_spec(reference, tmp_path):
    root, ref = reference
    code = ("import sys; from tests.test_runner import GRID; from reproduce.grid import runner\n"
            "real = runner.execute\n"
            "def logged(spec, threads=1, **kw):\n"
            "    open(sys.argv[2], 'a').write(spec.spec_hash + '\\n')\n"
            "    return real(spec, threads, **kw)\n"
            "runner.execute = logged\n"
            "runner.run_grid(GRID, sys.argv[1], workers=1, progress=False, poll_s=0.1)")
    logs = [str(tmp_path / f"ran{i}.txt") for i in range(2)]
    procs = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path / "runs"), log],
                              cwd=ROOT) for log in logs]
    assert [p.wait(timeout=300) for p in procs] == [0, 0]
    ran = [open(log).read().split() if os.path.exists(log) else [] for log in logs]
    assert sorted(ran[0] + ran[1]) == sorted(s.spec_hash for s in GRID)  # each exactly once
    store = RecordStore(tmp_path / "runs")
    assert all(same(store.load(s), r) for s, r in zip(GRID, ref, strict=True))
    assert leftovers(tmp_path / "runs") == []


# ---------------------------------------------------------------------------- stops
class _Stopping(MOMPO):
    status = "interrupted"

    def run(self, *args, **kwargs):
        r = super().run(*args, **kwargs)
        raise RunStoppedError("stop", dataclasses.replace(r, status=self.status))


def test_interrupt_stops_cleanly_and_diverged_is_final(reference, tmp_path, monkeypatch):
    _, ref = reference
    monkeypatch.setitem(registry.ALGORITHMS, "MOMPO", _Stopping)
    with pytest.raises(KeyboardInterrupt):
        run_grid(GRID[2:4] + GRID[:1], tmp_path, workers=1, progress=False)
    assert os.path.exists(GRID[2].record_path(tmp_path))
    assert os.path.exists(GRID[3].record_path(tmp_path))
    assert not os.path.exists(GRID[0].record_path(tmp_path))
    assert leftovers(tmp_path) == []
    monkeypatch.setattr(_Stopping, "status", "diverged")
    got = run_grid(GRID[:1], tmp_path, workers=1, progress=False)[0]
    assert got.status == "diverged"
    monkeypatch.setitem(registry.ALGORITHMS, "MOMPO", MOMPO)
    assert RecordStore(tmp_path).load(GRID[0]).status == "diverged"  # stored, final
    assert run_grid(GRID[:1], tmp_path, workers=1, progress=False)[0].status == "diverged"


def test_failures_are_collected(tmp_path):
    bad = RunSpec("MOMPO", "MO-Swimmer-v2", "f1", 0, "test", 512, {"moppo": {"nope": 1}})
    with pytest.raises(GridError, match="1 run"):
        run_grid([bad, GRID[3]], tmp_path, workers=1, progress=False)
    assert os.path.exists(GRID[3].record_path(tmp_path)) and leftovers(tmp_path) == []


# ---------------------------------------------------------------------------- locks
def _write_lock(spec, root, pid) -> str:
    path = spec.record_path(root) + ".lock"
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as fh:
        json.dump({"host": RecordStore(root).host, "pid": pid, "time": time.time()}, fh)
    return path


def test_live_lock_is_respected_stale_lock_is_broken(reference, tmp_path):
    _, ref = reference
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock = _write_lock(GRID[0], tmp_path, sleeper.pid)
        got = run_grid(GRID[:2], tmp_path, workers=1, progress=False, locked="skip")
        assert got[0] is None and same(got[1], ref[1]) and os.path.exists(lock)
        assert not os.path.exists(GRID[0].record_path(tmp_path))
        # "wait": the grid waits while the holder lives, then runs the spec itself
        threading.Timer(1.0, sleeper.kill).start()
        t0 = time.monotonic()
        with pytest.warns(RuntimeWarning, match="stale lock"):
            got = run_grid(GRID[:2], tmp_path, workers=1, progress=False, poll_s=0.1)
        assert time.monotonic() - t0 > 0.9 and same(got[0], ref[0])
        assert leftovers(tmp_path) == []
    finally:
        sleeper.kill()
        sleeper.wait()
    # a lock of a dead pid, beside a finished record, is cleared
    _write_lock(GRID[0], tmp_path, sleeper.pid)
    with pytest.warns(RuntimeWarning, match="stale lock"):
        run_grid(GRID[:1], tmp_path, workers=1, progress=False)
    assert leftovers(tmp_path) == []


def test_lock_is_exclusive(tmp_path):
    a, b = RecordStore(tmp_path), RecordStore(tmp_path)
    assert a.lock(GRID[0]) and not b.lock(GRID[0]) and b.held(GRID[0])
    holder = a.holder(GRID[0].record_path(tmp_path) + ".lock")
    assert holder["pid"] == os.getpid() and holder["host"] == a.host
    a.unlock(GRID[0])
    assert b.lock(GRID[0])
    b.unlock(GRID[0])


# ---------------------------------------------------------------------------- executors
def test_pool_equals_in_process(reference, tmp_path):
    _, ref = reference
    got = run_grid(GRID, tmp_path, workers=2, progress=False)
    assert all(same(a, b) for a, b in zip(got, ref, strict=True))
    assert leftovers(tmp_path) == []


def test_execute_leaves_thread_settings_alone():
    import torch
    before = torch.get_num_threads()
    execute(GRID[3])
    assert torch.get_num_threads() == before


def test_ray_equals_local(reference, tmp_path):
    ray = pytest.importorskip("ray")
    _, ref = reference
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        got = run_grid(GRID, tmp_path, executor="ray", progress=False)
    finally:
        ray.shutdown()
    assert all(same(a, b) for a, b in zip(got, ref, strict=True))
    assert leftovers(tmp_path) == []


def test_unknown_executor(tmp_path):
    with pytest.raises(ValueError, match="executor"):
        run_grid(GRID[:1], tmp_path, executor="dask", progress=False)


def test_runs_start_longest_first(tmp_path, monkeypatch):
    started = []
    real = runner.execute

    def logged(spec, threads=1, **kw):
        started.append(spec)
        return real(spec, threads, **kw)

    monkeypatch.setattr(runner, "execute", logged)
    results = run_grid(GRID, tmp_path, workers=1, progress=False)
    expected = sorted(GRID, key=lambda s: -s.total_env_steps)  # stable: ties in grid order
    assert started == expected and started != GRID
    assert [r.extra["run_spec"] for r in results] == [s.to_dict() for s in GRID]  # grid order


def test_cpu_shares_split_the_cpus_without_overlap():
    from reproduce.grid.pool import cpu_share

    assert [cpu_share([0, 1], 2, i) for i in range(2)] == [[0], [1]]
    assert [cpu_share([3, 1, 2, 0, 4], 2, i) for i in range(2)] == [[0, 1, 2], [3, 4]]
    assert cpu_share([0, 1], 3, 2) == [0, 1]  # more workers than CPUs: no pinning
    assert cpu_share([0, 1, 2, 3], 2, 3) == [2, 3]  # a replacement worker wraps round


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity") or len(os.sched_getaffinity(0)) < 2,
                    reason="needs Linux and 2 CPUs")
def test_pool_workers_keep_to_their_share():
    from reproduce.grid.pool import LocalPool

    cpus = sorted(os.sched_getaffinity(0))
    pool = LocalPool(2, runner.execute)
    try:
        seen = [pool.pool.submit(os.sched_getaffinity, 0).result(timeout=120) for _ in range(4)]
    finally:
        pool.close(False)
    half = len(cpus) // 2
    assert all(len(s) in (half, len(cpus) - half) and s <= set(cpus) for s in seen)


def test_a_run_not_admitted_is_left_for_a_later_part(tmp_path):
    """``admit`` False: the run does not start, its result is None and it is counted as
    deferred; the admitted one runs and is stored."""
    from reproduce.grid.runner import RecordStore, RunSpec, run_grid
    tiny = {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 2,
            "torch_threads": 1}
    a, b = (RunSpec("MOMPO", "MO-Swimmer-v2", "f1", seed, "smoke", 64 * 2 * 2, {"moppo": tiny})
            for seed in (0, 1))
    counts: dict[str, int] = {}
    results = run_grid([a, b], tmp_path, workers=1, progress=False, counts=counts,
                       admit=lambda s: s.seed == 0)
    assert results[0] is not None and results[1] is None
    assert counts == {"loaded": 0, "trained": 1, "deferred": 1}
    store = RecordStore(tmp_path)
    assert store.load(a) is not None and not os.path.exists(store.path(b))
    assert not os.path.exists(store.path(b) + ".lock")
