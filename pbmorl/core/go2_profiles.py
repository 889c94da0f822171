"""The simulated decision makers of the Go2 experiments (paper §4.1): stationary, moderate speed
and high speed.

The paper names the three profiles but gives no utility; these are the spec's (go2.md §6). The
oracle reads the evaluation measures of each policy (:mod:`pbmorl.core.moppo.evaluate`, over the
evaluation protocol's test runs): the average forward speed v̄ (m/s, total world-x distance over
total time), the average torque τ̄ (N·m, mean over every step of ‖τ‖₂ of the 12 applied torques,
each step's value the mean over its 4 substeps; go2.md §7) and the survived share L (mean episode
length over the 1000-step horizon):

- stationary: u = −|v̄| − 0.02 τ̄ − 10 (1 − L)
- moderate:   u = −|v̄ − 2.5| − 0.02 τ̄ − 10 (1 − L)
- high speed: u = v̄ − 0.02 τ̄ − 10 (1 − L)

|u₁ − u₂| < 0.01 is a tie (INDIFFERENT). The objective vector itself is not used: the measures
arrive with the query's context (``QueryContext.measures``), which PBMORL sends to decision makers
that ask for it, as it does for the browser. At the end of the run the DM picks, from the final
EP, the member of highest utility: its objective vector, measures and policy are ``choice``, the
representative policy of Table 1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pbmorl.core.decision import Answer, QueryContext
from pbmorl.core.snapshots import encode_policy

__all__ = ["GO2_PROFILES", "Go2Profile", "go2_utility", "Go2ProfileDM", "TIE"]

TIE = 0.01  # |Δu| below this is indifference (go2.md §6)
TORQUE_COST = 0.02  # utility per N·m of average torque
FALL_COST = 10.0  # utility per share of the episode not survived


@dataclass(frozen=True)
class Go2Profile:
    """A profile: ``target`` m/s (None: faster is better) and its paper name."""

    name: str
    title: str
    target: float | None


GO2_PROFILES: dict[str, Go2Profile] = {
    "stationary": Go2Profile("stationary", "Stationary", 0.0),
    "moderate": Go2Profile("moderate", "Moderate speed", 2.5),
    "high": Go2Profile("high", "High speed", None),
}


def go2_utility(profile: str, speed: float, torque: float, survived: float) -> float:
    """u of ``profile`` (module docstring) for v̄ m/s, τ̄ N·m and survived share L ∈ [0, 1]."""
    try:
        p = GO2_PROFILES[profile]
    except KeyError:
        raise ValueError(f"unknown Go2 profile {profile!r}; known: "
                         f"{', '.join(GO2_PROFILES)}") from None
    values = np.array([speed, torque, survived], dtype=np.float64)
    if not np.isfinite(values).all():
        raise ValueError(f"Go2 utility needs finite measures, got {values.tolist()}")
    motion = float(speed) if p.target is None else -abs(float(speed) - p.target)
    return motion - TORQUE_COST * float(torque) - FALL_COST * (1.0 - float(survived))


class Go2ProfileDM:
    """A simulated Go2 decision maker answering by :func:`go2_utility` of its profile.

    Args:
        profile: ``"stationary"``, ``"moderate"`` or ``"high"``.
        tie: indifference threshold on |Δu|.
    """

    wants_context = True

    def __init__(self, profile: str, tie: float = TIE) -> None:
        if profile not in GO2_PROFILES:
            raise ValueError(f"unknown Go2 profile {profile!r}; known: "
                             f"{', '.join(GO2_PROFILES)}")
        if not tie >= 0:
            raise ValueError(f"tie must be >= 0, got {tie}")
        self.profile, self.tie = profile, float(tie)
        self._ctx: QueryContext | None = None
        self.n_queries = 0
        self.choice: dict[str, Any] | None = None

    def utility_of(self, measures: dict[str, float]) -> float:
        return go2_utility(self.profile, measures["speed"], measures["torque"],
                           measures["survived"])

    def _measures(self, F: np.ndarray) -> dict[str, float]:
        key = tuple(float(x) for x in np.asarray(F))
        found = self._ctx.measures.get(key) if self._ctx is not None else None
        if found is None:
            raise RuntimeError(
                "Go2ProfileDM needs the measures of both policies: run it with PBMORL on a Go2 "
                "task (it sends them in the query's context)")
        return found

    def receive_context(self, ctx: QueryContext) -> None:
        self._ctx = ctx
        if ctx.pair is None:  # the run ended: choose from the final EP
            self._choose(ctx)

    def compare(self, F1: np.ndarray, F2: np.ndarray) -> Answer:
        self.n_queries += 1
        u1, u2 = self.utility_of(self._measures(F1)), self.utility_of(self._measures(F2))
        if abs(u1 - u2) < self.tie:
            return Answer.INDIFFERENT
        return Answer.BETTER if u1 > u2 else Answer.WORSE

    def _choose(self, ctx: QueryContext) -> None:
        best, best_u = None, -np.inf
        for F in ctx.ep:
            key = tuple(float(x) for x in F)
            ms = ctx.measures.get(key)
            if ms is None:
                continue
            u = self.utility_of(ms)
            if u > best_u:
                best, best_u = key, u
        if best is None:
            return
        snap = ctx.snapshots.get(best)
        self.choice = {"objectives": list(best), "measures": dict(ctx.measures[best]),
                       "utility": float(best_u), "profile": self.profile,
                       "policy": encode_policy(snap) if snap is not None else None}
