"""The paper's qualitative claims about the Go2 (Tables 1 and 5), checked on our numbers.

:func:`claim_table` is what ``<name>_claims.csv`` holds and the README's Go2 verdict reads
(:mod:`reproduce.report.verdict`); :func:`claims` gives the same as Markdown bullets.
"""

from __future__ import annotations

import json
from typing import Protocol

import numpy as np
import pandas as pd

from reproduce.go2.go2_experiments import Go2Experiment

__all__ = ["claim_table", "claims", "Go2Table", "MODERATE_TARGET", "MODERATE_TOLERANCE",
           "PAPER_DOMINATED", "CLAIM_COLUMNS"]


class Go2Table(Protocol):
    """What the claims read of a table's context (:class:`reproduce.go2.go2_tables.Go2Context`)."""

    exp: Go2Experiment


MODERATE_TARGET = 2.5  # m/s, the moderate profile's target (go2.md §6)
MODERATE_TOLERANCE = 0.5  # m/s: "near the target" for the verdict (paper: 0.10 away)
PAPER_DOMINATED = (9, 10)  # Table 1: 9 of the 10 scalarised-PPO policies dominated (all but c5)
CLAIM_COLUMNS = ["claim", "ours", "paper", "holds"]


def claim_table(ctx: Go2Table, seeds_df: pd.DataFrame) -> pd.DataFrame:
    """The paper's qualitative claims about Tables 1 and 5, checked on our numbers (seed means):
    one row per claim whose rows have finished, with ``ours`` and ``paper`` as text and
    ``holds`` ("yes"/"no"). Empty for the sensitivity tables.

    - order: PBMORL's speeds stationary < moderate < high;
    - moderate: the moderate profile's speed within ``MODERATE_TOLERANCE`` m/s of 2.5 m/s;
    - dominated: at least the paper's share (9 of 10) of the scalarised-PPO policies present is
      dominated in objective space by some PBMORL policy (maximisation of both objectives).
    """
    rows: list[dict[str, str]] = []
    if not len(seeds_df) or ctx.exp.name not in ("table1", "table5"):
        return pd.DataFrame(rows, columns=CLAIM_COLUMNS)
    pb = seeds_df[seeds_df.setting.str.startswith("PBMORL")]
    by_pref = pb.groupby("preference")["avg_speed_mps"].mean().to_dict()
    names = ("Stationary", "Moderate speed", "High speed")
    if set(names) <= set(by_pref):
        v = [by_pref[n] for n in names]
        rows.append({"claim": "PBMORL's speeds are ordered stationary < moderate < high",
                     "ours": ", ".join(f"{x:.3f}" for x in v) + " m/s", "paper": "yes",
                     "holds": "yes" if v[0] < v[1] < v[2] else "no"})
    if "Moderate speed" in by_pref:
        gap = abs(by_pref["Moderate speed"] - MODERATE_TARGET)
        rows.append({"claim": f"PBMORL's moderate-speed policy is within {MODERATE_TOLERANCE} "
                              f"m/s of the {MODERATE_TARGET} m/s target",
                     "ours": f"{gap:.3f} m/s away", "paper": "0.10 m/s away",
                     "holds": "yes" if gap <= MODERATE_TOLERANCE else "no"})
    ppo = seeds_df[seeds_df.setting.str.startswith("Scalarized")]
    if len(pb) and len(ppo):
        P, Q = (np.array([json.loads(x) for x in df.objectives]) for df in (pb, ppo))
        dominated = sum(bool(((P >= q).all(axis=1) & (P > q).any(axis=1)).any()) for q in Q)
        k, n = PAPER_DOMINATED
        rows.append({"claim": "Scalarised-PPO policies are dominated in objective space by a "
                              "PBMORL policy",
                     "ours": f"{dominated} of {len(Q)}", "paper": f"{k} of {n}, all but π^c5",
                     "holds": "yes" if dominated * n >= k * len(Q) else "no"})
    return pd.DataFrame(rows, columns=CLAIM_COLUMNS)


def claims(ctx: Go2Table, seeds_df: pd.DataFrame) -> list[str]:
    """:func:`claim_table` as Markdown bullets."""
    return [f"- {r.claim} (paper: {r.paper}): **{r.holds}** ({r.ours})."
            for r in claim_table(ctx, seeds_df).itertuples()]
