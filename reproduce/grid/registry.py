"""The algorithms the suite runs, the tasks each applies to, and the simulated decision makers.

:data:`ALGORITHMS` is the one name → class table; every fact about an algorithm (the task kinds
it runs on, a-posteriori or not, whether it queries, how many policies it trains in parallel, its
config class) is declared by its class (:class:`pbmorl.core.interface.AlgorithmBase`), and a peer
is added by one :func:`register` line. Names are spelt as the paper's tables print them. Which
algorithm applies to which task (the classes' ``task_kinds``) follows the paper's tables
(``../shared/paper/tables``): PGMORL and RA appear on the MuJoCo tasks only and MOIA on MMSD only
(Table 7); PD-MORL on MuJoCo only (Table 8); the others on every task (Table 6). The task *kind*
(``envs.task_spec(t).kind``) decides, so the mmsd-ref variant counts as MMSD. On the Go2 the paper
runs PBMORL and scalarised PPO (Table 1), and PGMORL (Fig. 2C).

A preference is ``"f1"``, ``"f2"`` or ``"f3"``: a simulated DM preferring that objective
(:func:`pbmorl.core.decision.prefers_objective`); or ``"fz1"``..``"fz3"``: the fuzzy DM of App. D.5,
the linear utility 0.7·f_i + 0.3 shared equally by the other objectives
(:func:`pbmorl.core.decision.fuzzy_preference`; 0.7/0.3 is the paper's example). A-posteriori
methods ignore the DM; for them a grid may use :data:`NO_PREFERENCE` (``"none"``) to run once
and score the output set per preference. On the Go2 a preference is one of §4.1's profiles,
``"stationary"``, ``"moderate"`` or ``"high"`` (:mod:`pbmorl.core.go2_profiles`).
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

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
from pbmorl.core.interface import AlgorithmBase, Budget
from pbmorl.core.moppo import MOPPOConfig

__all__ = ["ALGORITHMS", "NO_PREFERENCE", "register", "unregister", "algorithm_class",
           "applies", "tasks_for", "decision_maker", "check_run", "parallel_policies",
           "unknown_config_fields", "evaluated_share"]

# name (as printed in the paper) -> class; each class declares its own facts (task kinds,
# a-posteriori, queries, parallel policies, config class: pbmorl.core.interface.AlgorithmBase)
ALGORITHMS: dict[str, type[AlgorithmBase]] = {}
NO_PREFERENCE = "none"
FUZZY_MAIN, FUZZY_OTHERS = 0.7, 0.3  # App. D.5's fuzzy preference


def register(cls: type[AlgorithmBase]) -> type[AlgorithmBase]:
    """Add ``cls`` to :data:`ALGORITHMS` under ``cls.name`` and return it (a decorator too).

    Raises:
        TypeError: ``cls`` is not an :class:`~pbmorl.core.interface.AlgorithmBase` subclass.
        ValueError: another class is registered under that name.
    """
    if not (isinstance(cls, type) and issubclass(cls, AlgorithmBase)):
        raise TypeError(f"only AlgorithmBase subclasses can be registered, got {cls!r}")
    if ALGORITHMS.get(cls.name, cls) is not cls:
        raise ValueError(f"{cls.name!r} is already registered "
                         f"({ALGORITHMS[cls.name].__qualname__})")
    ALGORITHMS[cls.name] = cls
    return cls


def unregister(name: str) -> None:
    """Remove the class registered under ``name``.

    Raises:
        KeyError: none is.
    """
    algorithm_class(name)
    del ALGORITHMS[name]


for _cls in (PBMORL, RA, PGMORL, MORAL, MOIA, MOMPO, METAMORL, MORLAdaptation, PDMORL,
             ScalarizedPPO):
    register(_cls)


def algorithm_class(name: str) -> type[AlgorithmBase]:
    """The class registered under ``name``.

    Raises:
        KeyError: an unknown name (the message lists the known ones).
    """
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise KeyError(f"unknown algorithm {name!r}; known: {', '.join(ALGORITHMS)}") from None


def parallel_policies(algorithm: str, task_id: str, config: dict | None = None) -> int:
    """K, the policies ``algorithm`` trains in parallel on ``task_id`` with ``config`` (plain
    overrides): its class's :meth:`~pbmorl.core.interface.AlgorithmBase.parallel_policies`
    (the Das–Dennis count of ``weight_divisions`` for the population methods, META-MORL's
    ``meta_tasks`` where set, 1 for one-network methods)."""
    cls = algorithm_class(algorithm)
    return cls.parallel_policies(envs.task_spec(task_id).n_obj, config) if cls.parallel else 1


def evaluated_share(algorithm: str, task_id: str, budget: Budget,
                    config: dict[str, Any] | None = None) -> float:
    """The share of a run's MOPPO iterations that evaluate its policies (``algorithm``'s
    :meth:`~pbmorl.core.interface.AlgorithmBase.evaluated_share`: 1 unless its config
    evaluates at round or generation ends only)."""
    return algorithm_class(algorithm).evaluated_share(task_id, budget, config)


def applies(algorithm: str, task_id: str) -> bool:
    """Whether ``algorithm`` runs on ``task_id`` in the paper's experiments (its class's
    ``task_kinds`` hold the task's kind)."""
    return algorithm_class(algorithm).applies_to(envs.task_spec(task_id).kind)


def unknown_config_fields(algorithm: str, config: dict[str, Any]) -> list[str]:
    """The keys of ``config`` (plain overrides) that ``algorithm``'s config class lacks, sorted;
    a nested ``moppo`` dict's keys are checked against
    :class:`~pbmorl.core.moppo.MOPPOConfig`'s fields and named ``moppo.<key>``."""
    cls = algorithm_class(algorithm)
    known = {f.name for f in fields(cls.config_class)}
    unknown = [k for k in config if k not in known]
    if cls.uses_moppo() and isinstance(config.get("moppo"), dict):
        moppo = {f.name for f in fields(MOPPOConfig)}
        unknown += [f"moppo.{k}" for k in config["moppo"] if k not in moppo]
    return sorted(unknown)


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
    if preference == NO_PREFERENCE and not algorithm_class(algorithm).a_posteriori:
        a_posteriori = sorted(n for n, c in ALGORITHMS.items() if c.a_posteriori)
        raise ValueError(f"{algorithm} needs a decision maker; preference {NO_PREFERENCE!r} is "
                         f"only for {', '.join(a_posteriori)}")
    decision_maker(preference, spec.n_obj, spec.kind)
