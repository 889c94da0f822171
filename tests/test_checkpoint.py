"""In-run checkpoints: a run killed after its k-th checkpoint resumes to the record an
uninterrupted run gives (wall times aside)."""

from __future__ import annotations

import json
import math

import pytest

from pbmorl.core.checkpoint import Checkpoint
from pbmorl.core.decision import SimulatedDM, prefers_objective
from pbmorl.core.interface import Budget
from reproduce import registry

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
}


def _run(algorithm: str, checkpoint: Checkpoint | None = None):
    task, budget, config = CASES[algorithm]
    dm = SimulatedDM(prefers_objective(0)) if not registry.algorithm_class(
        algorithm).a_posteriori else None
    return registry.algorithm_class(algorithm)().run(task, budget, 3, dm, config, progress=False,
                                                     checkpoint=checkpoint)


@pytest.mark.parametrize("algorithm", sorted(CASES))
@pytest.mark.parametrize("kill_after", [1, 3])
def test_a_killed_run_resumes_to_the_uninterrupted_record(tmp_path, algorithm, kill_after):
    whole = _strip(json.loads(_run(algorithm).to_json()))
    path, identity = tmp_path / "run.ckpt", {"algorithm": algorithm, "seed": 3}
    with pytest.raises(_Killed):
        _run(algorithm, _DiesAfter(path, identity, kill_after))
    assert path.exists()
    resumed = Checkpoint(path, identity, every_s=0.0)
    assert resumed.load() is not None
    again = _strip(json.loads(_run(algorithm, resumed).to_json()))
    assert again == whole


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
