"""The algorithms the suite runs, the tasks each applies to, and the simulated decision makers.

Names are spelt as the paper's tables print them. Which algorithm applies to which task follows
the paper's tables (``../shared/paper/tables``): PGMORL and RA appear on the MuJoCo tasks only and
MOIA on MMSD only (Table 7); PD-MORL on MuJoCo only (Table 8); the others on every task
(Table 6). The task *kind* (``envs.task_spec(t).kind``) decides, so the mmsd-ref variant counts as
MMSD. On the Go2 the paper runs PBMORL and scalarised PPO (Table 1), and PGMORL (Fig. 2C).

A preference is ``"f1"``, ``"f2"`` or ``"f3"``: a simulated DM preferring that objective
(:func:`pbmorl.core.decision.prefers_objective`); or ``"fz1"``..``"fz3"``: the fuzzy DM of App. D.5,
the linear utility 0.7·f_i + 0.3 shared equally by the other objectives
(:func:`pbmorl.core.decision.fuzzy_preference`; 0.7/0.3 is the paper's example). A-posteriori
methods ignore the DM; for them a grid may use :data:`NO_PREFERENCE` (``"none"``) to run once
and score the output set per preference. On the Go2 a preference is one of §4.1's profiles,
``"stationary"``, ``"moderate"`` or ``"high"`` (:mod:`pbmorl.core.go2_profiles`).
"""

from __future__ import annotations

import numpy as np

import envs
from baselines.meta_morl import METAMORL
from baselines.moia import MOIA
from baselines.mompo import MOMPO
from baselines.moral import MORAL
from baselines.morl_adaptation import MORLAdaptation
from baselines.pdmorl import PDMORL
from baselines.pgmorl import PGMORL
from baselines.ra import RA
from baselines.scalarized_ppo import ScalarizedPPO
from pbmorl.algorithm import PBMORL
from pbmorl.core.decision import SimulatedDM, fuzzy_preference, prefers_objective
from pbmorl.core.go2_profiles import GO2_PROFILES, Go2ProfileDM
from pbmorl.core.weights import das_dennis

__all__ = ["ALGORITHMS", "TASK_KINDS", "A_POSTERIORI", "NO_PREFERENCE", "algorithm_class",
           "applies", "tasks_for", "decision_maker", "check_run", "parallel_policies"]

# name (as printed in the paper) -> class with ``name``, ``config_class`` and ``run``
ALGORITHMS: dict[str, type] = {
    "PBMORL": PBMORL,
    "RA": RA,
    "PGMORL": PGMORL,
    "MORAL": MORAL,
    "MOIA": MOIA,
    "MOMPO": MOMPO,
    "META-MORL": METAMORL,
    "MORL-Adaptation": MORLAdaptation,
    "PD-MORL": PDMORL,
    "Scalarized-PPO": ScalarizedPPO,
}

# name -> task kinds it applies to (None: every task); from the paper's tables, see the docstring
_TABLE6 = frozenset({"mujoco", "mmsd"})
TASK_KINDS: dict[str, frozenset[str] | None] = {
    "PBMORL": None,
    "MORAL": _TABLE6,
    "MOMPO": _TABLE6,
    "META-MORL": _TABLE6,
    "MORL-Adaptation": _TABLE6,
    "RA": frozenset({"mujoco"}),
    "PGMORL": frozenset({"mujoco", "go2"}),
    "PD-MORL": frozenset({"mujoco"}),
    "MOIA": frozenset({"mmsd"}),
    "Scalarized-PPO": frozenset({"go2"}),
}

# methods whose output set does not depend on the decision maker
A_POSTERIORI: frozenset[str] = frozenset({"RA", "PGMORL", "MOIA", "PD-MORL", "Scalarized-PPO"})
NO_PREFERENCE = "none"
FUZZY_MAIN, FUZZY_OTHERS = 0.7, 0.3  # App. D.5's fuzzy preference


# methods that train K policies in parallel (a Das–Dennis grid of ``weight_divisions``, H = 5):
# under the paper's protocol each is charged B, K × B in total (reproduce.budgets); META-MORL's K
# is its meta-training tasks (``meta_tasks``, default the grid's count) and MOIA's its population,
# counted as PBMORL's K on the task (baselines/moia.py)
_PARALLEL = frozenset({"PBMORL", "RA", "PGMORL", "META-MORL", "MOIA"})


def parallel_policies(algorithm: str, task_id: str, config: dict | None = None) -> int:
    """K, the policies ``algorithm`` trains in parallel on ``task_id`` with ``config`` (plain
    overrides): the Das–Dennis count for the population methods, 1 for one-network methods."""
    algorithm_class(algorithm)
    if algorithm not in _PARALLEL:
        return 1
    config = config or {}
    if algorithm == "META-MORL" and config.get("meta_tasks"):
        return int(config["meta_tasks"])
    return len(das_dennis(envs.task_spec(task_id).n_obj, int(config.get("weight_divisions", 5))))


def algorithm_class(name: str) -> type:
    """The class registered under ``name``.

    Raises:
        KeyError: an unknown name (the message lists the known ones).
    """
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise KeyError(f"unknown algorithm {name!r}; known: {', '.join(ALGORITHMS)}") from None


def applies(algorithm: str, task_id: str) -> bool:
    """Whether ``algorithm`` runs on ``task_id`` in the paper's experiments."""
    if algorithm not in TASK_KINDS:
        raise KeyError(f"unknown algorithm {algorithm!r}; known: {', '.join(TASK_KINDS)}")
    kinds = TASK_KINDS[algorithm]
    return kinds is None or envs.task_spec(task_id).kind in kinds


def tasks_for(algorithm: str) -> list[str]:
    """The registered task ids ``algorithm`` applies to, in ``envs.TASKS`` order."""
    return [t for t in envs.TASKS if applies(algorithm, t)]


def decision_maker(preference: str, m: int, kind: str | None = None
                   ) -> SimulatedDM | Go2ProfileDM | None:
    """The simulated DM of a preference for a task with ``m`` objectives (of ``kind``).

    ``"f1"``..``"f3"`` -> ``SimulatedDM(prefers_objective(i))``; ``"fz1"``..``"fz3"`` -> the
    fuzzy DM (module docstring); a Go2 profile -> ``Go2ProfileDM``; :data:`NO_PREFERENCE` ->
    None.

    Raises:
        ValueError: anything else, an objective beyond ``m``, a Go2 profile on another kind of
            task, or an objective preference on the Go2.
    """
    if preference == NO_PREFERENCE:
        return None
    if preference in GO2_PROFILES:
        if kind is not None and kind != "go2":
            raise ValueError(f"preference {preference!r} is a Go2 profile; this task is "
                             f"{kind!r}")
        return Go2ProfileDM(preference)
    if kind == "go2":
        raise ValueError(f"on the Go2 a preference is one of {', '.join(GO2_PROFILES)}, "
                         f"got {preference!r}")
    kind = preference[:-1] if isinstance(preference, str) else None
    if kind not in ("f", "fz") or preference[-1] not in "123":
        raise ValueError(f"preference must be 'f1'..'f3', 'fz1'..'fz3' or {NO_PREFERENCE!r}, "
                         f"got {preference!r}")
    i = int(preference[-1]) - 1
    if i >= m:
        raise ValueError(f"preference {preference!r} needs at least {i + 1} objectives; the "
                         f"task has {m}")
    if kind == "fz":
        w = np.full(m, FUZZY_OTHERS / (m - 1))
        w[i] = FUZZY_MAIN
        return SimulatedDM(fuzzy_preference(w))
    return SimulatedDM(prefers_objective(i))


def check_run(algorithm: str, task_id: str, preference: str) -> None:
    """Refuse a run the paper does not define, with a message saying why.

    Raises:
        KeyError: unknown algorithm or task.
        ValueError: the algorithm does not apply to the task, the preference is malformed or
            beyond the task's objectives, or ``"none"`` for a method that needs a DM.
    """
    algorithm_class(algorithm)
    spec = envs.task_spec(task_id)
    if not applies(algorithm, task_id):
        raise ValueError(f"{algorithm} does not apply to {task_id} (kind {spec.kind!r}); it runs "
                         f"on: {', '.join(tasks_for(algorithm))}")
    if preference == NO_PREFERENCE and algorithm not in A_POSTERIORI:
        raise ValueError(f"{algorithm} needs a decision maker; preference {NO_PREFERENCE!r} is "
                         f"only for {', '.join(sorted(A_POSTERIORI))}")
    decision_maker(preference, spec.n_obj, spec.kind)
