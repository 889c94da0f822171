"""Adding a peer: a toy algorithm (``tests/toy_peer.py``) registered with one call runs end to end
through the runner, with its facts read from its class; experiment columns are checked against
its config class when they are defined; AlgorithmBase refuses an incomplete class."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from threadpoolctl import threadpool_limits
from toy_peer import ToyConfig, ToyPeer, toy_weight

from pbmorl.core.archive import nondominated_mask
from pbmorl.core.interface import AlgorithmBase, Budget
from pbmorl.core.moppo import MOPPO, MOPPOConfig
from reproduce.grid import registry
from reproduce.grid.budgets import get_budget
from reproduce.grid.experiments import Column, Experiment, budget_spec
from reproduce.grid.runner import RunSpec, execute

TINY = {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 2,
        "torch_threads": 1}
WEIGHT = [0.6, 0.3, 0.1]


@pytest.fixture
def toy():
    registry.register(ToyPeer)  # the one line that adds a peer
    yield ToyPeer
    registry.unregister(ToyPeer.name)
    assert "Toy" not in registry.ALGORITHMS


def test_registered_toy_runs_end_to_end(toy):
    spec = RunSpec("Toy", "MMSD-v1", "none", 0, "smoke", 3 * 64,
                   {"weight": WEIGHT, "moppo": TINY})
    result = execute(spec)
    # independently: the same MOPPO stepped by hand, three iterations of 64 env steps
    w = toy_weight(ToyConfig(WEIGHT), 3)
    with threadpool_limits(limits=1):
        trainer = MOPPO("MMSD-v1", w[None], MOPPOConfig(**TINY).resolve("MMSD-v1"), seed=0,
                        total_iterations=3)
        F = np.array([trainer.step().objectives[0] for _ in range(3)])
    assert result.algorithm == "Toy" and result.status == "ok"
    assert result.train_env_steps == 3 * 64 == spec.total_env_steps
    np.testing.assert_array_equal([p.objectives for p in result.points], F)
    assert [p.iteration for p in result.points] == [0, 1, 2]
    assert all(np.allclose(p.weight, WEIGHT) for p in result.points)
    np.testing.assert_array_equal(np.sort(result.ep_objectives, axis=0),
                                  np.sort(F[nondominated_mask(F)], axis=0))
    assert result.config["moppo"]["num_envs"] == 2 and result.extra["run_spec"] == spec.to_dict()


def test_registry_reads_the_toys_facts(toy):
    assert registry.algorithm_class("Toy") is ToyPeer
    assert registry.tasks_for("Toy") == ["MMSD-v1", "MMSD-ref-v1"]
    assert registry.parallel_policies("Toy", "MMSD-v1") == 1
    registry.check_run("Toy", "MMSD-v1", "none")  # a-posteriori: no DM needed
    with pytest.raises(ValueError, match="Toy does not apply to MO-Swimmer-v2 .*'mujoco'"):
        registry.check_run("Toy", "MO-Swimmer-v2", "none")
    with pytest.raises(ValueError, match="'Toy' is already registered"):
        registry.register(type("OtherToy", (ToyPeer,), {}))
    registry.register(ToyPeer)  # the same class again: a no-op
    with pytest.raises(TypeError, match="AlgorithmBase"):
        registry.register(dict)


def test_columns_are_checked_against_the_config_class_when_defined(toy):
    ok = Column("toy", "Toy", {"weight": WEIGHT, "moppo": {"num_envs": 2}})
    Experiment("toy-table", "the toy", None, ("MMSD-v1",), (ok,))
    with pytest.raises(ValueError, match=r"column 'toy' \(Toy\): .*\bwieght\b.*ToyConfig"):
        Experiment("toy-table", "the toy", None, ("MMSD-v1",),
                   (Column("toy", "Toy", {"wieght": WEIGHT}),))
    with pytest.raises(ValueError, match=r"column 'toy-m' \(Toy\): .*moppo\.num_env\b"):
        Column("toy-m", "Toy", {"moppo": {"num_env": 2}})
    with pytest.raises(KeyError, match="unknown algorithm 'Nope'"):
        Column("nope", "Nope")
    smoke = get_budget("smoke")  # a run's merged config is checked in the driver too
    spec = budget_spec("Toy", "MMSD-v1", "f1", 0, smoke, {"weight": WEIGHT})
    assert spec.preference == "none" and spec.config["moppo"] == smoke.moppo_for("MMSD-v1")
    with pytest.raises(ValueError, match=r"Toy at budget 'smoke': .*moppo\.lr_typo"):
        budget_spec("Toy", "MMSD-v1", "none", 0, smoke, {"moppo": {"lr_typo": 1}})


def test_without_registration_the_toy_is_unknown():
    with pytest.raises(KeyError, match="unknown algorithm 'Toy'"):
        registry.check_run("Toy", "MMSD-v1", "none")


def test_algorithm_base_refuses_an_incomplete_class():
    @dataclass(frozen=True)
    class Cfg:
        x: int = 1

    with pytest.raises(TypeError, match="non-empty str ``name``"):
        type("NoName", (AlgorithmBase,), {"config_class": Cfg, "run": lambda self: None})
    with pytest.raises(TypeError, match="config_class must be a dataclass"):
        type("NoConfig", (AlgorithmBase,), {"name": "X", "config_class": dict,
                                            "run": lambda self: None})
    with pytest.raises(TypeError, match="config_class must be a dataclass"):
        type("Missing", (AlgorithmBase,), {"name": "X", "run": lambda self: None})
    with pytest.raises(TypeError, match="task_kinds"):
        type("BadKinds", (AlgorithmBase,), {"name": "X", "config_class": Cfg,
                                            "task_kinds": {"mmsd"}, "run": lambda self: None})
    ok = type("Fine", (AlgorithmBase,), {"name": "X", "config_class": Cfg,
                                         "run": lambda self: None})
    assert not ok.uses_moppo() and ok.applies_to("go2") and ok.parallel_policies(3) == 1
    assert Budget(10).total(3) == 10
