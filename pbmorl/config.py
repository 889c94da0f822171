"""PBMORL's settings: :class:`PBMORLConfig`, the paper's defaults, validated where defined
(method.md; :mod:`pbmorl.algorithm` says how each is used)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from pbmorl.core.moppo import MOPPOConfig, WithMOPPO
from pbmorl.core.recording import WHEN_SET

__all__ = ["PBMORLConfig"]


@dataclass(frozen=True)
class PBMORLConfig(WithMOPPO):
    """PBMORL's settings (defaults: the paper's; method.md).

    Attributes:
        weight_divisions: H of the seeding weights (5: 6 tasks for m = 2, 21 for m = 3).
        dense_divisions: H̃ of translation's dense weights (20).
        seeding_share: share of the budget for seeding; None: the task's (Table 4, ``TaskSpec``).
        n_queries: decision-maker queries q (40).
        iterations_per_round: MOPPO iterations of one round (st_r; the authors' 10).
        ep_prune, ep_prune_every, ep_prune_keep: EP pruning (module docstring): on, every 10
            rounds, keeping 85%.
        buffer_size, buffer_directions: the population's performance buffers (PGMORL's 2 per
            direction, 100 directions for m = 2).
        alpha, beta, eta, kappa1: eq. 2's α, translation's β, η and κ1 share (κ2 = 1 − κ1).
        consultation: "ucb" (eq. 2) or "random".
        preference_model: "gp", "ranksvm" (RSMORL) or "linear" (WLMORL).
        gp_lengthscale, gp_outputscale, gp_tie_margin: the GP's kernel and tie margin.
        gp_hyperparameters: "fixed" (the two above) or "evidence" (re-chosen by the Laplace
            evidence over a grid at every fit).
        seeding_scalarization: "ws" or "tch" (PBMORL-TCH) during seeding.
        evaluation: "iteration" (every MOPPO iteration evaluates the K policies) or "round"
            (only the last iteration of seeding and of each round; module docstring, item 5).
        moppo: MOPPO hyperparameters. env_options: options of the task's simulator.
    """

    weight_divisions: int = 5
    dense_divisions: int = 20
    seeding_share: float | None = None
    n_queries: int = 40
    iterations_per_round: int = 10
    ep_prune: bool = True
    ep_prune_every: int = 10
    ep_prune_keep: float = 0.85
    buffer_size: int = 2
    buffer_directions: int = 100
    alpha: float = 1.0
    beta: float = 0.1
    eta: float = 0.2
    kappa1: float = 0.8
    consultation: Literal["ucb", "random"] = "ucb"
    preference_model: Literal["gp", "ranksvm", "linear"] = "gp"
    gp_lengthscale: float = 0.25
    gp_outputscale: float = 4.0
    gp_tie_margin: float = 0.5
    gp_hyperparameters: Literal["fixed", "evidence"] = "fixed"
    seeding_scalarization: Literal["ws", "tch"] = "ws"
    evaluation: Literal["iteration", "round"] = field(default="iteration", metadata=WHEN_SET)
    moppo: MOPPOConfig = field(default_factory=MOPPOConfig)
    env_options: dict[str, Any] = field(default_factory=dict)

    def validate(self) -> None:
        if self.consultation not in ("ucb", "random"):
            raise ValueError(f"consultation must be 'ucb' or 'random', got {self.consultation!r}")
        if self.preference_model not in ("gp", "ranksvm", "linear"):
            raise ValueError("preference_model must be 'gp', 'ranksvm' or 'linear', got "
                             f"{self.preference_model!r}")
        if self.gp_hyperparameters not in ("fixed", "evidence"):
            raise ValueError("gp_hyperparameters must be 'fixed' or 'evidence'")
        if self.seeding_scalarization not in ("ws", "tch"):
            raise ValueError("seeding_scalarization must be 'ws' or 'tch'")
        if self.evaluation not in ("iteration", "round"):
            raise ValueError(f"evaluation must be 'iteration' or 'round', got {self.evaluation!r}")
        if self.n_queries < 0 or self.iterations_per_round < 1:
            raise ValueError("n_queries must be >= 0 and iterations_per_round >= 1")
        if self.ep_prune_every < 1 or not 0 < self.ep_prune_keep <= 1:
            raise ValueError("need ep_prune_every >= 1 and 0 < ep_prune_keep <= 1")
        if self.buffer_size < 1 or self.buffer_directions < 1:
            raise ValueError("need buffer_size >= 1 and buffer_directions >= 1")
        if self.seeding_share is not None and not 0 < self.seeding_share < 1:
            raise ValueError(f"seeding_share must be in (0, 1), got {self.seeding_share}")
        if not (self.alpha >= 0 and self.beta >= 0 and 0 < self.eta <= 1
                and 0 < self.kappa1 <= 1):
            raise ValueError("need alpha >= 0, beta >= 0, 0 < eta <= 1, 0 < kappa1 <= 1")
