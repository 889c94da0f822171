"""What each Go2 table and figure runs (paper §4.1, App. C.1, D.8): rows of (algorithm, config,
preference), turned into the runner's grid like :mod:`reproduce.grid.experiments` does for the ε
tables.

- **Table 1** (and Fig. 2): PBMORL under the three profiles of :mod:`pbmorl.core.go2_profiles`, and
  scalarised PPO with the basic and the complex reward for the five weight pairs (C_v, C_e).
- **Table 5**: PBMORL on ``Go2-5obj-v0`` under the three profiles. The paper does not give the
  5-objective subtask count; Das–Dennis with H = 5 would give 126 policies, so we take H = 2
  (15 policies).
- **Tables 13, 14, 15**: PBMORL with α ∈ {0.1, 1, 2}, β ∈ {0.05, 0.1, 0.5}, η ∈ {0.2, 0.5, 1}
  (the defaults 1, 0.1 and 0.2 are Table 1's PBMORL runs, shared).
- **Fig. 2**: Table 1's runs, and PGMORL (no preference) for panel C.
- **Fig. 9**: the EP over training of Table 1's high-speed PBMORL run.

The Go2 budget and seeds are ours (:mod:`reproduce.grid.budgets`): 1 seed at the smoke and small
budgets, the budget's seeds at the paper budget.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from baselines.scalarized_ppo import RSL_RL_PPO
from envs.go2 import COMPLEX_WEIGHTS
from pbmorl.core.go2_profiles import GO2_PROFILES
from reproduce.grid.budgets import BudgetLevel
from reproduce.grid.experiments import budget_spec
from reproduce.grid.runner import RunSpec

__all__ = ["Go2Row", "Go2Experiment", "GO2_EXPERIMENTS", "get_go2_experiment", "go2_seeds",
           "WALK_SPEED"]

WALK_SPEED = 1.0  # m/s: a policy walks at this average speed with every test run surviving

PROFILES = tuple(GO2_PROFILES)  # stationary, moderate, high


@dataclass(frozen=True, eq=False)  # identity: rows are constants (and hold a dict)
class Go2Row:
    """One row of a Go2 table.

    Attributes:
        label: the paper's ``setting`` (e.g. ``"PBMORL"``, ``"alpha=0.1"``,
            ``"Scalarized PPO basic reward [0.1, 0.9]"``).
        algorithm: registry name. config: overrides of its defaults.
        preference: a Go2 profile, or ``"none"`` (scalarised PPO).
        policy: the paper's policy name (``pi^{p_1}``), where it has one.
    """

    label: str
    algorithm: str
    config: dict[str, Any] = field(default_factory=dict)
    preference: str = "none"
    policy: str | None = None

    @property
    def paper_preference(self) -> str:
        """The paper CSV's ``preference`` cell ('' for scalarised PPO)."""
        p = GO2_PROFILES.get(self.preference)
        return p.title if p is not None else ""


@dataclass(frozen=True)
class Go2Experiment:
    """A Go2 table or figure: its task, rows and paper table."""

    name: str
    title: str
    paper_table: int | None
    task_id: str
    rows: tuple[Go2Row, ...]

    def spec(self, row: Go2Row, seed: int, budget: BudgetLevel) -> RunSpec:
        """The run of one row and seed at ``budget`` (budget overrides under the row's)."""
        return budget_spec(row.algorithm, self.task_id, row.preference, seed, budget,
                           row.config)

    def specs(self, budget: BudgetLevel, seeds: Sequence[int]) -> list[RunSpec]:
        out: dict[RunSpec, None] = {}
        for row in self.rows:
            for seed in seeds:
                out[self.spec(row, seed, budget)] = None
        return list(out)


def go2_seeds(budget: BudgetLevel) -> int:
    """Default seeds of the Go2 experiments (module docstring)."""
    return budget.seeds if budget.name == "paper" else 1


def _pbmorl_rows(label: str = "PBMORL", **config: Any) -> tuple[Go2Row, ...]:
    return tuple(Go2Row(label, "PBMORL", dict(config), p, f"pi^{{p_{i + 1}}}")
                 for i, p in enumerate(PROFILES))


def _ppo_rows() -> tuple[Go2Row, ...]:
    rows = []
    for reward, tag in (("basic", "b"), ("complex", "c")):
        for i, (cv, ce) in enumerate(COMPLEX_WEIGHTS):
            # the PPO settings of the baseline (rsl_rl's, baselines/scalarized_ppo.py) under the
            # budget's rollout settings
            rows.append(Go2Row(f"Scalarized PPO {reward} reward [{cv}, {ce}]", "Scalarized-PPO",
                               {"reward": reward, "weights": [cv, ce], "moppo": dict(RSL_RL_PPO)},
                               policy=f"pi^{{{tag}_{i + 1}}}"))
    return tuple(rows)


_DEFAULTS = {"alpha": 1.0, "beta": 0.1, "eta": 0.2}  # PBMORLConfig's (the paper's main setting)


def _sensitivity(param: str, values: Sequence[float]) -> tuple[Go2Row, ...]:
    rows: list[Go2Row] = []
    for v in values:
        config = {} if v == _DEFAULTS[param] else {param: v}  # the default is Table 1's run
        rows += _pbmorl_rows(f"{param}={v:g}" if v != int(v) else f"{param}={v:.1f}", **config)
    return tuple(rows)


GO2_EXPERIMENTS: dict[str, Go2Experiment] = {e.name: e for e in (
    Go2Experiment("table1", "Go2: PBMORL under three preferences vs scalarised PPO", 1,
                  "Go2-v0", _pbmorl_rows() + _ppo_rows()),
    Go2Experiment("table5", "Go2 with 5 objectives: PBMORL under three preferences", 5,
                  "Go2-5obj-v0", _pbmorl_rows("PBMORL (5-objective Go2)", weight_divisions=2)),
    Go2Experiment("table13", "Go2: sensitivity to UCB's alpha", 13, "Go2-v0",
                  _sensitivity("alpha", (0.1, 1.0, 2.0))),
    Go2Experiment("table14", "Go2: sensitivity to translation's beta", 14, "Go2-v0",
                  _sensitivity("beta", (0.05, 0.1, 0.5))),
    Go2Experiment("table15", "Go2: sensitivity to the weight bias eta", 15, "Go2-v0",
                  _sensitivity("eta", (0.2, 0.5, 1.0))),
    Go2Experiment("fig2", "Go2: the policies of Table 1 in objective space, snapshots, and "
                  "PBMORL vs PGMORL under the moderate preference", None, "Go2-v0",
                  _pbmorl_rows() + _ppo_rows() + (Go2Row("PGMORL", "PGMORL"),)),
    Go2Experiment("fig9", "Go2: the EP over training under the high-speed preference", None,
                  "Go2-v0", tuple(r for r in _pbmorl_rows() if r.preference == "high")),
)}


def get_go2_experiment(name: str) -> Go2Experiment:
    try:
        return GO2_EXPERIMENTS[name]
    except KeyError:
        raise ValueError(f"unknown Go2 experiment {name!r}; known: "
                         f"{', '.join(GO2_EXPERIMENTS)}") from None
