"""What each paper table and figure runs: its tasks, preferences and columns (algorithm + config).

A column is what the paper prints as a column head: an algorithm of the registry with config
overrides (a PBMORL variant is PBMORL with another preference model, scalarisation, query count or
κ₁). :meth:`Experiment.specs` turns an experiment, a budget and seeds into the runner's grid; the
budget's MOPPO settings and query count are merged under the column's own overrides. Runs with the
same spec are shared between tables (Table 9's "PBMORL (40 queries)" is Table 6's PBMORL).
A-posteriori methods (RA, PGMORL, MOIA, PD-MORL) run once per task and seed
(preference ``"none"``); their output set is scored for every preference. Which algorithms learn
with MOPPO, query or are a-posteriori is read from their classes (:mod:`reproduce.grid.registry`); a
column's config keys are checked against its algorithm's config class when the column is defined
(an unknown field is a ValueError at import, not a failure in a worker).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import envs
from reproduce.grid import registry
from reproduce.grid.budgets import BudgetLevel
from reproduce.grid.runner import RunSpec

__all__ = ["Column", "Experiment", "EXPERIMENTS", "get_experiment", "PAPER_TASKS", "budget_spec"]

# the paper's task names → the suite's ids (MMSD is the spec's MMSD-v1; mmsd-ref is an extra)
PAPER_TASKS = {"Ant-v2": "MO-Ant-v2", "HalfCheetah-v2": "MO-HalfCheetah-v2",
               "Hopper-v2": "MO-Hopper-v2", "Hopper-v3": "MO-Hopper-v3",
               "Humanoid-v2": "MO-Humanoid-v2", "Swimmer-v2": "MO-Swimmer-v2",
               "Walker2d-v2": "MO-Walker2d-v2", "MMSD": "MMSD-v1"}
ALL_TASKS = tuple(PAPER_TASKS.values())
MUJOCO = tuple(t for t in ALL_TASKS if t != "MMSD-v1")


@dataclass(frozen=True)
class Column:
    """A column of a table.

    Attributes:
        label: our name for it (as the paper prints it where the paper has it).
        algorithm: the registry name.
        config: overrides of the algorithm's defaults (plain JSON data).
        paper_label: the paper CSV's name of the column, if it differs from ``label``.
        query_share: this column's queries as a share of the budget's (Table 9's 20 and 10 of
            40: 0.5 and 0.25); at the smoke budget's 2 queries that is 1 and 1 (at least one).

    Raises:
        KeyError: an algorithm the registry does not know.
        ValueError: a config key the algorithm's config class lacks (a nested ``moppo`` key
            one :class:`~pbmorl.core.moppo.MOPPOConfig` lacks), named with the column.
    """

    label: str
    algorithm: str
    config: dict[str, Any] = field(default_factory=dict)
    paper_label: str | None = None
    query_share: float | None = None

    def __post_init__(self) -> None:
        unknown = registry.unknown_config_fields(self.algorithm, self.config)
        if unknown:
            cls = registry.algorithm_class(self.algorithm).config_class
            raise ValueError(f"column {self.label!r} ({self.algorithm}): unknown config "
                             f"field(s) {', '.join(unknown)} of {cls.__name__}")


@dataclass(frozen=True)
class Experiment:
    """A table or figure: a grid of runs and how to lay its results out.

    Attributes:
        name: the module name (``table6``). title: what it shows. paper_table: the paper's
        table the numbers are compared with (None: none). tasks: task ids. columns: the columns,
        the first is the reference (PBMORL) whose advantage the sign checks test.
        metrics: ``eps_star`` and/or ``eps_bar``.
        preference_kinds: ``"f"`` (the DM prefers f_i: f1, f2, …) and/or ``"fz"`` (fuzzy: 0.7 on
        f_i, 0.3 shared by the others; App. D.5): fz1, fz2, …. ε is taken on objective i.
        preference_filter: only these preferences (None: all; :meth:`restricted`), e.g.
        ``("f2",)`` for one row of a task.
    """

    name: str
    title: str
    paper_table: int | None
    tasks: tuple[str, ...]
    columns: tuple[Column, ...]
    metrics: tuple[str, ...] = ("eps_star", "eps_bar")
    preference_kinds: tuple[str, ...] = ("f",)
    preference_filter: tuple[str, ...] | None = None

    def all_preferences(self, task_id: str) -> list[str]:
        """Every preference (row) of ``task_id``: f1..fm (and fz1..fzm), the filter aside."""
        m = envs.task_spec(task_id).n_obj
        return [f"{kind}{i + 1}" for kind in self.preference_kinds for i in range(m)]

    def preferences(self, task_id: str) -> list[str]:
        """The preferences (rows) of ``task_id`` this experiment runs: all, less any filtered
        out (``preference_filter``)."""
        prefs = self.all_preferences(task_id)
        if self.preference_filter is None:
            return prefs
        return [p for p in prefs if p in self.preference_filter]

    def restricted(self, preferences: Sequence[str] | None = None,
                   columns: Sequence[str] | None = None) -> Experiment:
        """This experiment on ``preferences`` only (rows, e.g. ``["f2"]``) and ``columns`` only
        (labels); None keeps all. The first column stays the reference where it is kept.

        Raises:
            ValueError: a preference no task of the experiment has, or an unknown column label
                (the message lists the valid ones).
        """
        out = self
        if preferences is not None:
            known = sorted({p for t in self.tasks for p in self.all_preferences(t)})
            unknown = sorted(set(preferences) - set(known))
            if unknown or not preferences:
                raise ValueError(f"{self.name} has no preference(s) {', '.join(unknown)}; its "
                                 f"preferences: {', '.join(known)}")
            out = replace(out, preference_filter=tuple(preferences))
        if columns is not None:
            labels = [c.label for c in self.columns]
            unknown = sorted(set(columns) - set(labels))
            if unknown or not columns:
                raise ValueError(f"{self.name} has no column(s) {', '.join(unknown)}; its "
                                 f"columns: {', '.join(labels)}")
            out = replace(out, columns=tuple(c for c in self.columns if c.label in columns))
        return out

    def cells(self, only: Sequence[str] | None = None) -> list[tuple[str, Column]]:
        """The (task, column) pairs this experiment runs, restricted to ``only`` tasks."""
        tasks = self.tasks
        if only:
            unknown = sorted(set(only) - set(tasks))
            if unknown:
                raise ValueError(f"{self.name} has no task(s) {', '.join(unknown)}; its tasks: "
                                 f"{', '.join(tasks)}")
            tasks = tuple(t for t in tasks if t in only)
        return [(t, c) for t in tasks for c in self.columns if registry.applies(c.algorithm, t)]

    def spec(self, task_id: str, column: Column, preference: str, seed: int,
             budget: BudgetLevel) -> RunSpec:
        """The run of one cell, preference and seed at ``budget``."""
        return budget_spec(column.algorithm, task_id, preference, seed, budget, column.config,
                           column.query_share)

    def specs(self, budget: BudgetLevel, seeds: Sequence[int],
              only: Sequence[str] | None = None) -> list[RunSpec]:
        """The grid, deduplicated, in a stable order."""
        out: dict[RunSpec, None] = {}
        for task, column in self.cells(only):
            for pref in self.preferences(task):
                for seed in seeds:
                    out[self.spec(task, column, pref, seed, budget)] = None
        return list(out)


def budget_spec(algorithm: str, task_id: str, preference: str, seed: int, budget: BudgetLevel,
                overrides: dict[str, Any], query_share: float | None = None) -> RunSpec:
    """A run at ``budget``: the budget's overrides of ``algorithm``, its MOPPO settings for the
    task and (for querying methods) its query count scaled by ``query_share``, then
    ``overrides`` merged on top (one level deep); a-posteriori methods get no preference.

    Raises:
        ValueError: the merged config has a field the algorithm's config class lacks.
    """
    cls = registry.algorithm_class(algorithm)
    config: dict[str, Any] = copy.deepcopy(budget.overrides.get(algorithm, {}))
    if cls.uses_moppo():
        config["moppo"] = {**budget.moppo_for(task_id), **config.get("moppo", {})}
    if cls.queries:
        share = 1.0 if query_share is None else query_share
        config["n_queries"] = max(1, round(share * budget.n_queries))
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(config.get(key), dict):
            config[key] = {**config[key], **value}
        else:
            config[key] = value
    unknown = registry.unknown_config_fields(algorithm, config)
    if unknown:  # the budget's overrides, checked here in the driver rather than in a worker
        raise ValueError(f"{algorithm} at budget {budget.name!r}: unknown config field(s) "
                         f"{', '.join(unknown)} of {cls.config_class.__name__}")
    if cls.a_posteriori:
        preference = registry.NO_PREFERENCE
    return RunSpec(algorithm, task_id, preference, seed, budget.name, budget.steps(task_id),
                   config, budget.protocol)


def _pbmorl(label: str = "PBMORL", paper_label: str | None = None,
            query_share: float | None = None, **config: Any) -> Column:
    return Column(label, "PBMORL", dict(config), paper_label, query_share)


_A_PRIORI_PEERS = (Column("MORL-Adaptation", "MORL-Adaptation"), Column("META-MORL", "META-MORL"),
                   Column("MOMPO", "MOMPO"), Column("MORAL", "MORAL"))
_FRONT_PEERS = (Column("PGMORL", "PGMORL"), Column("RA", "RA"), Column("MOIA", "MOIA"))
_KAPPA = tuple(_pbmorl(f"kappa1={k}%", f"kappa1={k}%,kappa2={100 - k}%", kappa1=k / 100)
               for k in (100, 80, 50, 20))

EXPERIMENTS: dict[str, Experiment] = {e.name: e for e in (
    Experiment("table2", "PBMORL vs the a-priori and interactive peers on Humanoid and MMSD", 2,
               ("MO-Humanoid-v2", "MMSD-v1"), (_pbmorl(), *_A_PRIORI_PEERS), ("eps_star",)),
    Experiment("table6", "PBMORL vs MORL-Adaptation, META-MORL, MOMPO and MORAL", 6, ALL_TASKS,
               (_pbmorl(), *_A_PRIORI_PEERS), ("eps_star",)),
    Experiment("table7", "PBMORL vs PGMORL, RA (MuJoCo) and MOIA (MMSD)", 7, ALL_TASKS,
               (_pbmorl(), *_FRONT_PEERS)),
    Experiment("table8", "PBMORL vs PD-MORL", 8,
               tuple(t for t in MUJOCO if t != "MO-Hopper-v3"),
               (_pbmorl(), Column("PD-MORL", "PD-MORL", paper_label="PDMORL"))),
    Experiment("table9", "PBMORL with 10, 20 and 40 queries vs the peers", 9, ALL_TASKS,
               (_pbmorl("PBMORL(40 queries)"), _pbmorl("PBMORL(20 queries)", query_share=0.5),
                _pbmorl("PBMORL(10 queries)", query_share=0.25), *_A_PRIORI_PEERS), ("eps_star",)),
    Experiment("table10", "PBMORL vs its preference-model variants RSMORL and WLMORL", 10,
               ALL_TASKS, (_pbmorl(), _pbmorl("RSMORL", preference_model="ranksvm"),
                           _pbmorl("WLMORL", preference_model="linear"))),
    Experiment("table11", "Translation's κ₁/κ₂ split", 11,
               ("MO-HalfCheetah-v2", "MO-Swimmer-v2", "MO-Walker2d-v2"),
               (_KAPPA[1], _KAPPA[0], *_KAPPA[2:])),
    Experiment("table12", "PBMORL vs PBMORL-TCH (Tchebycheff seeding)", 12, ALL_TASKS,
               (_pbmorl(), _pbmorl("PBMORL-TCH", seeding_scalarization="tch"))),
    Experiment("fig12", "PBMORL with deterministic and fuzzy (0.7/0.3) preferences", None,
               ("MO-Ant-v2", "MO-HalfCheetah-v2", "MO-Walker2d-v2"), (_pbmorl(),),
               preference_kinds=("f", "fz")),
    # the paper does not print the seeding durations it tried (App. D.7): ours, 1% to 40%
    Experiment("fig14", "PBMORL's seeding duration (share of the budget)", None,
               ("MO-Humanoid-v2", "MO-Ant-v2", "MO-Swimmer-v2"),
               (_pbmorl("seeding 1%", seeding_share=0.01), _pbmorl("seeding 5%"),
                _pbmorl("seeding 10%", seeding_share=0.10),
                _pbmorl("seeding 20%", seeding_share=0.20),
                _pbmorl("seeding 40%", seeding_share=0.40))),
)}


def get_experiment(name: str) -> Experiment:
    try:
        return EXPERIMENTS[name]
    except KeyError:
        raise ValueError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}") from None
