"""In-run checkpoints: a run of any of the suite's algorithms killed after its k-th checkpoint
resumes from it (doing only the units of work left) to the record an uninterrupted run gives
(wall times aside)."""

from __future__ import annotations

import json
import math
from functools import cache

import pytest

from pbmorl.core.checkpoint import Checkpoint
from pbmorl.core.decision import SimulatedDM, prefers_objective
from pbmorl.core.interface import Budget
from reproduce.grid import registry

# per case: the task, a tiny budget of at least four units of work (so a kill after the 3rd save
# leaves some to resume) and a tiny config

TINY = {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 1,
        "torch_threads": 1}


class _Killed(BaseException):
    """Stands for SIGKILL: nothing after it runs, no partial record is written."""


class _DiesAfter(Checkpoint):
    def __init__(self, path, identity, kill_after: int) -> None:
        super().__init__(path, identity, every_s=0.0)
        self.kill_after = kill_after

    def save(self, state) -> None:
        super().save(state)
        if self.saves == self.kill_after:
            raise _Killed


def _strip(record: dict) -> dict:
    def walk(x):
        if isinstance(x, dict):
            return {k: walk(v) for k, v in x.items() if k != "wall_time_s"}
        if isinstance(x, list):
            return [walk(v) for v in x]
        return "nan" if isinstance(x, float) and math.isnan(x) else x
    return walk(record)


CASES = {
    "PBMORL": ("MO-Swimmer-v2", Budget(64 * 2 * 12, per_task=True),
               {"moppo": TINY, "n_queries": 4, "iterations_per_round": 2,
                "ep_prune_every": 2}),
    "RA": ("MO-Swimmer-v2", Budget(128 * 4, per_task=True), {"moppo": TINY}),  # 4 iterations
    # 2 warm-up iterations and 4 generations of 1
    "PGMORL": ("MO-Swimmer-v2", Budget(128 * 6, per_task=True),
               {"moppo": TINY, "warmup_share": 0.34, "generation_share": 0.17}),
    "MOMPO": ("MO-Swimmer-v2", Budget(128 * 4), {"moppo": TINY}),
    # queries after iterations 2, 3 and 4 of 6
    "MORAL": ("MO-Swimmer-v2", Budget(128 * 6),
              {"moppo": TINY, "n_queries": 3, "n_samples": 200, "warmup": 100}),
    # 2 meta-steps of 2 tasks, then 4 fine-tuning iterations
    "META-MORL": ("MO-Swimmer-v2", Budget(128 * 8),
                  {"moppo": TINY, "meta_tasks": 2, "meta_share": 0.5}),
    "MORL-Adaptation": ("MO-Swimmer-v2", Budget(128 * 4), {"moppo": TINY}),
    "Scalarized-PPO": ("Go2-v0", Budget(128 * 4),
                       {"eval_every": 2, "moppo": {"num_envs": 2, "num_steps": 64,
                                                   "num_minibatches": 4, "update_epochs": 1,
                                                   "eval_episodes": 1, "torch_threads": 1}}),
    "MOIA": ("MMSD-v1", Budget(12 * 20 * 5),  # 4 generations
             {"n_archive": 20, "n_active": 5, "n_clones": 20}),
    # 40 batched steps of 6 copies, 20 of them the pre-run; 5 evaluations
    "PD-MORL": ("MO-Swimmer-v2", Budget(240),
                {"batch_size": 32, "hidden": 32, "learning_starts": 0, "prerun_share": 0.5,
                 "eval_every": 30, "torch_threads": 1}),
}

# the units of work (saves with every_s = 0) of each case: PBMORL seeding and 5 rounds, PD-MORL
# its evaluations, the others as noted above
UNITS = {"PBMORL": 6, "RA": 4, "PGMORL": 6, "MOMPO": 4, "MORAL": 6, "META-MORL": 6,
         "MORL-Adaptation": 4, "Scalarized-PPO": 4, "MOIA": 4, "PD-MORL": 5}


def _run(algorithm: str, checkpoint: Checkpoint | None = None):
    task, budget, config = CASES[algorithm]
    dm = SimulatedDM(prefers_objective(0)) if not registry.algorithm_class(
        algorithm).a_posteriori else None
    return registry.algorithm_class(algorithm)().run(task, budget, 3, dm, config, progress=False,
                                                     checkpoint=checkpoint)


@cache
def _whole(algorithm: str) -> dict:
    """The uninterrupted run's record (wall times stripped), once per algorithm."""
    return _strip(json.loads(_run(algorithm).to_json()))


def test_every_algorithm_of_the_suite_checkpoints_and_is_tested_here():
    suite = {name: cls for name, cls in registry.ALGORITHMS.items()
             if cls.__module__.split(".")[0] in ("pbmorl", "baselines")}  # not a test's toy peer
    assert len(suite) == 10 and all(cls.checkpoints for cls in suite.values())
    assert set(CASES) == set(suite)


@pytest.mark.parametrize("algorithm", sorted(CASES))
@pytest.mark.parametrize("kill_after", [1, 3])
def test_a_killed_run_resumes_to_the_uninterrupted_record(tmp_path, algorithm, kill_after):
    whole = _whole(algorithm)
    path, identity = tmp_path / "run.ckpt", {"algorithm": algorithm, "seed": 3}
    with pytest.raises(_Killed):
        _run(algorithm, _DiesAfter(path, identity, kill_after))
    assert path.exists()
    resumed = Checkpoint(path, identity, every_s=0.0)
    assert resumed.load() is not None
    again = _strip(json.loads(_run(algorithm, resumed).to_json()))
    assert again == whole
    assert resumed.saves == UNITS[algorithm] - kill_after  # it went on, not from the start


def test_a_checkpoint_of_another_run_is_not_loaded(tmp_path):
    path = tmp_path / "run.ckpt"
    Checkpoint(path, {"seed": 1}).save({"it": 5})
    assert Checkpoint(path, {"seed": 1}).load() == {"it": 5}
    with pytest.warns(RuntimeWarning, match="another run"):
        assert Checkpoint(path, {"seed": 2}).load() is None
    path.write_bytes(b"not a pickle")
    with pytest.warns(RuntimeWarning, match="unreadable"):
        assert Checkpoint(path, {"seed": 1}).load() is None


def test_saves_are_spaced_by_every_s(tmp_path):
    ck = Checkpoint(tmp_path / "c", {"x": 1}, every_s=3600.0)
    assert not ck.maybe_save({"a": 1}) and not (tmp_path / "c").exists()
    ck.every_s = 0.0
    assert ck.maybe_save({"a": 1}) and ck.saves == 1
    ck.remove()
    assert not (tmp_path / "c").exists()


def _go2_pbmorl(checkpoint: Checkpoint | None = None):
    """PBMORL on the Go2 with a profile DM (wants each query's context, chooses at the end)."""
    from pbmorl.core.go2_profiles import Go2ProfileDM
    moppo = {**TINY, "eval_episodes": 1}
    return registry.algorithm_class("PBMORL")().run(
        "Go2-v0", Budget(6 * 128 * 4), 2, Go2ProfileDM("moderate"),
        {"moppo": moppo, "n_queries": 2, "iterations_per_round": 1}, progress=False,
        checkpoint=checkpoint)


def test_a_killed_go2_run_with_a_profile_dm_resumes_to_the_same_choice(tmp_path):
    whole = _strip(json.loads(_go2_pbmorl().to_json()))
    path, identity = tmp_path / "run.ckpt", {"algorithm": "PBMORL", "task": "Go2-v0"}
    with pytest.raises(_Killed):
        _go2_pbmorl(_DiesAfter(path, identity, 2))
    resumed = Checkpoint(path, identity, every_s=0.0)
    again = _strip(json.loads(_go2_pbmorl(resumed).to_json()))
    assert resumed.saves >= 1  # it resumed and went on saving
    assert "chosen" in whole["extra"] and whole["extra"]["chosen"]["profile"] == "moderate"
    assert again == whole  # the choice of the checkpoint's copy of the DM is in the record


def test_only_a_dm_that_is_not_checkpointable_turns_checkpoints_off(tmp_path):
    from pbmorl.core.go2_profiles import Go2ProfileDM
    from pbmorl.core.run import checkpoint_for

    ck = Checkpoint(tmp_path / "c", {"x": 1})

    class Live:
        wants_context, checkpointable = True, False

        def receive_context(self, ctx) -> None: ...

    assert checkpoint_for(ck, Go2ProfileDM("high")) is ck  # wants context, can be pickled
    assert checkpoint_for(ck, SimulatedDM(prefers_objective(0))) is ck
    assert checkpoint_for(ck, None) is ck
    assert checkpoint_for(ck, Live()) is None
    from pbmorl.interactive.dm import WebDM
    assert WebDM.checkpointable is False  # the browser page's run replays its session instead
