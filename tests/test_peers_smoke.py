"""Every peer implemented so far, end to end on every task it applies to, at a smoke budget."""

from __future__ import annotations

import pytest

import envs
from baselines.meta_morl import METAMORL
from baselines.mompo import MOMPO
from baselines.moral import MORAL
from baselines.morl_adaptation import MORLAdaptation
from pbmorl.core.decision import SimulatedDM, prefers_objective
from pbmorl.core.interface import Budget, RunResult

ALL = list(envs.MUJOCO_TASK_IDS) + ["MMSD-v1", "MMSD-ref-v1"]


def tiny(task):
    if envs.task_spec(task).kind == "mujoco":
        return 128, {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 1,
                     "torch_threads": 1}
    return 512, {"num_minibatches": 4, "update_epochs": 1, "torch_threads": 1}


@pytest.mark.parametrize("task", ALL)
@pytest.mark.parametrize("algo", ["MORAL", "MOMPO", "META-MORL", "MORL-Adaptation"])
def test_peer_smoke(algo, task):
    batch, moppo = tiny(task)
    dm = SimulatedDM(prefers_objective(0))
    if algo == "MORAL":
        # queries compare finished episodes: non-terminating tasks need a full horizon first
        r = MORAL().run(task, Budget(batch * 9), 0, dm,
                        {"moppo": moppo, "n_queries": 2, "n_samples": 100, "warmup": 50},
                        progress=False)
        assert len(r.queries) == 2
    elif algo == "MOMPO":
        r = MOMPO().run(task, Budget(batch * 2), 0, dm, {"moppo": moppo}, progress=False)
    elif algo == "MORL-Adaptation":
        r = MORLAdaptation().run(task, Budget(batch * 2), 0, dm, {"moppo": moppo},
                                 progress=False)
        assert len(r.extra["final_front"]) == (
            6 if envs.task_spec(task).n_obj == 2 else 21)
    else:
        K = 6 if envs.task_spec(task).n_obj == 2 else 21
        r = METAMORL().run(task, Budget(batch * (K + 1)), 0, dm,
                           {"moppo": moppo, "meta_share": K / (K + 1) + 1e-9},
                           progress=False)
        assert r.extra["meta_steps"] == 1 and r.extra["fine_tuning_iterations"] == 1
    assert r.status == "ok" and r.train_env_steps > 0 and len(r.points) > 0
    assert RunResult.from_json(r.to_json()).to_json() == r.to_json()
