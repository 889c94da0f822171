"""The three budgets of every table and figure, in one place (printed with every output).

- ``paper``: the paper's Table 4: 8×10^6 training env steps on MuJoCo (m = 2 and 3), 4×10^6 on
  MMSD, 40 decision-maker queries, seeding 5% (MuJoCo) or 1% (MMSD) of the budget, 6 or 21
  subtasks, PGMORL's MOPPO settings per task; 10 seeds. For a cluster (``--executor ray``).
- ``small``: what one 2-core machine finishes in 1.5 to 2 days per table (``--plan`` for Table 6's
  450 runs, 2026-12-21, Zen 3: 33–48 h on 2 workers, 67–95 core-hours): 5×10^5 env steps per policy
  on MuJoCo (1/16 of the paper's) and 2×10^5 on MMSD (1/20), 40 queries, 5 seeds (with 3 a
  two-sided rank-sum test cannot reach p < 0.05; with 5 it can), and MOPPO rollouts of 512 steps
  per copy instead of 2048 on MuJoCo, so that the short budget still allows the query rounds that
  40 queries need (at most one query per policy and round).
- ``smoke``: what CI runs, the whole of Table 6 in minutes: 8 MOPPO iterations of tiny batches
  per policy, PBMORL rounds of 2 iterations, 2 queries, 1 seed. Its numbers check the pipeline,
  not the method.

The Go2 (Tables 1, 5, 13–15; columns ``go2`` and ``go2_5obj``) has no budget in the paper. Ours:
``paper`` 8×10^6 env steps per policy (MuJoCo's) with the Go2's MOPPO defaults (8 copies × 1024
steps per task, 5 test runs per evaluation); ``small`` 1×10^6 per policy for Go2-v0 and for each of
the 15 policies of Go2-5obj-v0, 1 seed, 8 × 512-step rollouts and 2 test runs per evaluation (far
below what a quadruped needs to learn a gait); ``smoke`` a few tiny iterations with 1 test run.

``go2-walk`` (issue 23) is for the Go2 tables only: 2×10^7 env steps per policy (the learning-curve
check's budget, ``python -m reproduce.go2_walk``), 1 seed, and MOPPO set up for a legged robot for
every MOPPO-based algorithm (256 copies × 24-step rollouts, 5 epochs × 4 minibatches, rsl_rl's
KL-targeted learning rate from 1e-3, entropy 0.01, ELU hidden layers under torch's default
initialisation as rsl_rl's, but 256 → 128 wide instead of 512 → 256 → 128: on this CPU the wide
network's update makes training 2.5× slower, 4.0k against 10.0k env steps/s for the 64-unit
network and 5.8k for 256 → 128; 5 test runs per evaluation; scalarised PPO evaluates every 40
iterations, about 2.5×10^5 env steps).

``go2-4m`` (issue 23) is ``go2-walk``'s setup at 4×10^6 env steps per policy: the budget of
Table 1 and Figs. 2 and 9 on this machine. On the machine that made the learning-curve check
(2026-12-17) its [0.9, 0.1] run first walked at 3.4×10^6 steps (1.34 m/s, every episode
surviving) and stayed at 1.34–1.47 m/s up to 4.7×10^6 (``results/go2-walk/go2_walk.csv``). The
same run (same config and seed) on the machine of 2026-12-19 already differs at its first
evaluation (2.5×10^5 steps) and still stands at 3.9×10^6 (0.008 m/s): the trajectory depends on
the machine's floating point, not on the budget (a rerun there of the first 2.5×10^5 and
4.9×10^5 steps gives that record's evaluations exactly), so walking by 4×10^6 is one seed's
outcome on one machine, not a property of the setup. The bound is time: a session's checkpoints
do not outlive it here (the work tree is laid anew), so every run must finish inside one 3-hour
session. ``--plan`` on one idle core estimates PGMORL (6 policies, the slowest run) at 2.6 h and
a PBMORL run at 1.9 h; PBMORL runs took 2.5 h each two at a time, so a PBMORL run fits a
session only when it starts with it.

``go2-8m`` (issue 33) is ``go2-walk``'s setup at 8×10^6 env steps per policy, where a
speed-leaning policy should have room to learn a gait (at 4×10^6 none of Table 1's chosen policies
walked). To fit a session, its runs go one at a time on the whole machine (``--whole-machine``)
and PBMORL and PGMORL evaluate their policies only where the method reads them: PBMORL after the
last iteration of seeding and of each round (``evaluation="round"``, :mod:`pbmorl.algorithm`),
PGMORL after the last of the warm-up and of each generation (``evaluation="generation"``).
Evaluating the 6 policies after every iteration took 0.29 of a PBMORL Go2 run's wall time (one
Zen 3 core, 2026-12-24: 3.9 s against 9.4 s of training per iteration). The test runs are still 5
of 20 s, so the EP and Table 1 are scored as at ``go2-4m``; the EP holds round-end (generation-end)
policies only. Scalarised PPO evaluates every 40 iterations, as at ``go2-walk``.
Its three-seed learning check (``python -m reproduce.go2_walk --budget go2-8m --seeds 3 --rows
'Scalarized PPO basic reward [0.9, 0.1]'``, 2026-12-24) does not back the level: on Zen 3
(``results/go2-8m/partial/``) seed 1 walks from 2.2×10^6 steps and seeds 0 and 2 stand to 8×10^6;
on Zen 4 (``results/go2-8m-zen4/partial/``) seeds 0 and 1 walk, from 5.65×10^6 and 3.44×10^6,
and seed 2 stands.

Everything else (seeding share, subtask counts, algorithm hyperparameters) is the algorithms'
defaults. Evaluation steps are counted separately and not charged.

**Protocols** (method.md "Budget", corrected 2026-12-17). A budget's env steps are B, read by one
of two protocols (:data:`PROTOCOLS`):

- ``paper`` (the default of every replication table): every policy trained in parallel is
  charged B, as the authors' code (built on PGMORL's, which counts steps per task) does. A method
  with K parallel policies (PBMORL and its variants, RA, PGMORL, META-MORL's meta-training tasks,
  MOIA's population) spends K × B in total; a one-network method (MOMPO, MORAL, MORL-Adaptation,
  PD-MORL, scalarised PPO) spends B. Runs get ``Budget(B, per_task=True)``.
- ``equal-compute``: every method spends the same total B, whatever its K (the suite's second
  view, which the paper does not have). Runs get ``Budget(B)``; records live under
  ``results/runs/<budget>-equal-compute/`` and tables under ``results/<budget>-equal-compute/``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import envs
from pbmorl.core.interface import Budget

__all__ = ["BudgetLevel", "BUDGETS", "get_budget", "setting_of", "PROTOCOLS", "check_protocol",
           "protocol_budget", "folder_name", "protocol_summary"]

PROTOCOLS = ("paper", "equal-compute")
_PROTOCOL_TEXT = {
    "paper": "the paper's: every policy trained in parallel is charged B (K parallel policies "
             "spend K × B in total, one network B)",
    "equal-compute": "equal compute: every method spends the same total B, whatever its number "
                     "of parallel policies K",
}


def check_protocol(protocol: str) -> str:
    """``protocol`` if it is one of :data:`PROTOCOLS`, else a ValueError listing them."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; known: {', '.join(PROTOCOLS)}")
    return protocol


def protocol_budget(env_steps: int, protocol: str) -> Budget:
    """The :class:`~pbmorl.core.interface.Budget` a run of B = ``env_steps`` gets under
    ``protocol``."""
    return Budget(int(env_steps), per_task=check_protocol(protocol) == "paper")


def folder_name(budget: str, protocol: str) -> str:
    """The records' and outputs' folder name of a budget under a protocol: ``small`` under
    ``paper``, ``small-equal-compute`` under ``equal-compute``."""
    return budget if check_protocol(protocol) == "paper" else f"{budget}-{protocol}"


def protocol_summary(protocol: str) -> str:
    """One line saying what ``protocol`` charges."""
    return f"protocol {check_protocol(protocol)}: {_PROTOCOL_TEXT[protocol]}"


def setting_of(task_id: str) -> str:
    """Table 4's column of a task (:attr:`envs.TaskSpec.setting`): ``"mujoco2"``,
    ``"mujoco3"``, ``"mmsd"``, or ours for the Go2, ``"go2"`` and ``"go2_5obj"``."""
    return envs.task_spec(task_id).setting


@dataclass(frozen=True)
class BudgetLevel:
    """One budget.

    Attributes:
        name: ``smoke``, ``small`` or ``paper``.
        env_steps: B, training env steps per policy (``paper`` protocol) or per run
            (``equal-compute``), per Table 4 column (:func:`setting_of`).
        n_queries: decision-maker queries of the query-based methods (PBMORL, MORAL).
        seeds: default number of seeds (0 … seeds − 1).
        moppo: MOPPO overrides per Table 4 column, applied to every MOPPO-based algorithm.
        overrides: further config overrides per algorithm (e.g. MORAL's posterior samples).
        description: one line printed with every output.
        protocol: how B is charged, ``"paper"`` or ``"equal-compute"`` (module docstring);
            :meth:`with_protocol` gives the same budget under the other.
    """

    name: str
    env_steps: dict[str, int]
    n_queries: int
    seeds: int
    moppo: dict[str, dict[str, Any]] = field(default_factory=dict)
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    description: str = ""
    protocol: str = "paper"

    def __post_init__(self) -> None:
        check_protocol(self.protocol)

    def with_protocol(self, protocol: str) -> BudgetLevel:
        """This budget under ``protocol``."""
        return replace(self, protocol=check_protocol(protocol))

    @property
    def folder(self) -> str:
        """The folder name of its records and outputs (:func:`folder_name`)."""
        return folder_name(self.name, self.protocol)

    def steps(self, task_id: str) -> int:
        """B for ``task_id``'s Table 4 column.

        Raises:
            ValueError: this budget has no steps for that column (``go2-walk`` is for the Go2
                only)."""
        setting = setting_of(task_id)
        if setting not in self.env_steps:
            raise ValueError(f"budget {self.name!r} has no env steps for {task_id} (column "
                             f"{setting!r}; it has {', '.join(self.env_steps)}): choose another "
                             f"--budget")
        return self.env_steps[setting]

    def moppo_for(self, task_id: str) -> dict[str, Any]:
        return dict(self.moppo.get(setting_of(task_id), {}))

    def summary(self) -> str:
        """A line for outputs: the steps per column, queries, seeds and MOPPO overrides."""
        steps = ", ".join(f"{k} {v:,}" for k, v in self.env_steps.items())
        moppo = "; ".join(f"{k}: {v}" for k, v in self.moppo.items()) or "task defaults"
        return (f"budget {self.name}: B = env steps ({steps}); {protocol_summary(self.protocol)}; "
                f"{self.n_queries} queries; {self.seeds} seed(s); MOPPO overrides: {moppo}")


_SMOKE_MUJOCO = {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 1,
                 "torch_threads": 1}
_SMOKE_MMSD = {"num_steps": 128, "num_minibatches": 4, "update_epochs": 1, "torch_threads": 1}
_ONE_THREAD = {"torch_threads": 1}  # runs are reproducible per thread count: fix it
_SMOKE_GO2 = {"num_envs": 2, "num_steps": 64, "num_minibatches": 4, "update_epochs": 1,
              "eval_episodes": 1, "torch_threads": 1}
_SMALL_GO2 = {"num_steps": 512, "eval_episodes": 2, "torch_threads": 1}
# go2-walk (issue 23): PPO set up for a legged robot as rsl_rl does it (go2.md §5: many copies ×
# short rollouts, 5 epochs × 4 minibatches, lr 1e-3 under its KL-targeted schedule, entropy 0.01,
# grad clip 1), with the network chosen by the measured learning curve (reproduce.go2.go2_walk)
_WALK_GO2 = {"num_envs": 256, "num_steps": 24, "update_epochs": 5, "num_minibatches": 4,
             "learning_rate": 1e-3, "desired_kl": 0.01, "anneal_lr": False, "gamma": 0.99,
             "gae_lambda": 0.95, "clip_coef": 0.2, "ent_coef": 0.01, "vf_coef": 1.0,
             "max_grad_norm": 1.0, "hidden": [256, 128], "activation": "elu", "init": "torch",
             "eval_episodes": 5, "torch_threads": 1}

BUDGETS: dict[str, BudgetLevel] = {
    "smoke": BudgetLevel(
        "smoke", {"mujoco2": 1_024, "mujoco3": 1_024, "mmsd": 1_024, "go2": 1_024,
                  "go2_5obj": 1_024}, n_queries=2, seeds=1,
        moppo={"mujoco2": _SMOKE_MUJOCO, "mujoco3": _SMOKE_MUJOCO, "mmsd": _SMOKE_MMSD,
               "go2": _SMOKE_GO2, "go2_5obj": _SMOKE_GO2},
        overrides={"PBMORL": {"iterations_per_round": 2},
                   "MORAL": {"n_samples": 200, "warmup": 50},
                   "MOIA": {"n_archive": 20, "n_active": 4, "n_clones": 8},
                   "PD-MORL": {"batch_size": 64, "hidden": 64, "learning_starts": 300,
                               "prerun_share": 0.5, "eval_every": 10**9}},
        description="CI: checks the pipeline end to end, not the method"),
    "small": BudgetLevel(
        "small", {"mujoco2": 500_000, "mujoco3": 500_000, "mmsd": 200_000, "go2": 1_000_000,
                  "go2_5obj": 1_000_000}, n_queries=40,
        seeds=5, moppo={"mujoco2": {"num_steps": 512, **_ONE_THREAD},
                        "mujoco3": {"num_steps": 512, **_ONE_THREAD}, "mmsd": _ONE_THREAD,
                        "go2": _SMALL_GO2, "go2_5obj": _SMALL_GO2},
        description="one 2-core machine, 1.5 to 2 days per table"),
    "paper": BudgetLevel(
        "paper", {"mujoco2": 8_000_000, "mujoco3": 8_000_000, "mmsd": 4_000_000,
                  "go2": 8_000_000, "go2_5obj": 8_000_000},
        n_queries=40, seeds=10,
        moppo={"mujoco2": _ONE_THREAD, "mujoco3": _ONE_THREAD, "mmsd": _ONE_THREAD,
               "go2": _ONE_THREAD, "go2_5obj": _ONE_THREAD},
        description="the paper's Table 4, for a cluster"),
    "go2-walk": BudgetLevel(
        "go2-walk", {"go2": 20_000_000, "go2_5obj": 20_000_000}, n_queries=40, seeds=1,
        moppo={"go2": _WALK_GO2, "go2_5obj": _WALK_GO2},
        overrides={"Scalarized-PPO": {"eval_every": 40}},
        description="the Go2 at a budget where it learns to walk (reproduce.go2_walk)"),
    "go2-4m": BudgetLevel(
        "go2-4m", {"go2": 4_000_000, "go2_5obj": 4_000_000}, n_queries=40, seeds=1,
        moppo={"go2": _WALK_GO2, "go2_5obj": _WALK_GO2},
        overrides={"Scalarized-PPO": {"eval_every": 40}},
        description="go2-walk's setup at 4e6 steps per policy: Table 1 and Figs. 2 and 9 on one "
                    "machine, one PBMORL run inside one session"),
    "go2-8m": BudgetLevel(
        "go2-8m", {"go2": 8_000_000, "go2_5obj": 8_000_000}, n_queries=40, seeds=1,
        moppo={"go2": _WALK_GO2, "go2_5obj": _WALK_GO2},
        overrides={"Scalarized-PPO": {"eval_every": 40}, "PBMORL": {"evaluation": "round"},
                   "PGMORL": {"evaluation": "generation"}},
        description="go2-walk's setup at 8e6 steps per policy, PBMORL and PGMORL evaluating at "
                    "round and generation ends only: one run on the whole machine per session"),
}


def get_budget(name: str) -> BudgetLevel:
    """The budget called ``name``, or a ValueError listing the known ones."""
    try:
        return BUDGETS[name]
    except KeyError:
        raise ValueError(f"unknown budget {name!r}; known: {', '.join(BUDGETS)}") from None
