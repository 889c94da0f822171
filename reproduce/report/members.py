"""Which EP member of a record a table cell's policy or a video shows, and why: ``policy`` (an
index) where given; else the member that sets ε* for ``preference`` (the one closest to the
golden policy, :func:`reproduce.report.tables.golden_for`, :func:`pbmorl.core.metrics.epsilon`);
else the policy the run chose where its record names one (``extra["chosen"]``), the only member
of a one-member EP, or the ε*-setting member for the record's own preference.

:mod:`reproduce.report.cell_policies` and ``python -m reproduce.watch``
(:mod:`reproduce.runs.watch_sources`, which reports a :class:`MemberError` as its ``WatchError``)
share it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["MemberError", "choose_member"]


class MemberError(ValueError):
    """No member can be chosen: an index out of range, no stored policy for it, no way to
    choose one (the message says which, and what to pass)."""


def _preference_objective(preference: str, m: int) -> int | None:
    """Objective index of an 'f1'..'f3' / 'fz1'..'fz3' preference; None for others."""
    head, tail = preference[:-1], preference[-1:]
    if head in ("f", "fz") and tail.isdigit() and 1 <= int(tail) <= m:
        return int(tail) - 1
    return None


def choose_member(result: Any, stored: Sequence[int], policy: int | None,
                  preference: str | None) -> tuple[int, str]:
    """The EP index to show and why (module docstring). ``stored``: the indices with a policy.

    Raises:
        MemberError: an index out of range, no stored policy for it, no way to choose one.
    """
    import envs
    from pbmorl.core.metrics import epsilon

    F = np.asarray(result.ep_objectives, dtype=float)
    n = len(F)
    if n == 0:
        raise MemberError("the record's EP is empty: no policy to watch")
    if policy is not None:
        if not 0 <= policy < n:
            raise MemberError(f"--policy {policy} is out of range: the EP has {n} member(s), "
                              f"0..{n - 1}")
        i, why = policy, "--policy"
    else:
        spec = envs.task_spec(result.task_id)
        chosen = result.extra.get("chosen")
        target = chosen.get("objectives") if isinstance(chosen, dict) else None
        hits = (np.flatnonzero((F == np.asarray(target, dtype=float)).all(axis=1))
                if target is not None and len(target) == F.shape[1] else np.zeros(0, int))
        pref = preference or (result.extra.get("run_spec") or {}).get("preference")
        if preference is None and hits.size:
            i, why = int(hits[0]), "the policy the run chose (extra['chosen'])"
        elif preference is None and n == 1:
            i, why = 0, "the EP's only member"
        elif spec.golden is None:
            raise MemberError(f"{result.task_id} has no golden value (no ε*) to choose a member "
                              f"by: pass --policy I (0..{n - 1})")
        elif pref in (None, "none"):
            raise MemberError(f"an a-posteriori record (no preference): pass --policy I "
                              f"(0..{n - 1}) or --preference f1..f{spec.n_obj}")
        else:
            obj = _preference_objective(pref, spec.n_obj)
            if obj is None:
                raise MemberError(f"preference {pref!r} names no objective (f1..f{spec.n_obj}):"
                                  f" pass --policy I (0..{n - 1})")
            from reproduce.report.tables import golden_for
            eps = epsilon(F, obj, golden_for(result.task_id, obj, result), spec.eps_scale)
            i = int(np.argmin(eps))
            why = f"sets ε* for {pref}: ε = {eps[i]:.6g}"
    if i not in stored:
        raise MemberError(f"EP member {i} has no stored policy ({result.algorithm} keeps "
                          f"{'none' if not stored else 'policies of members ' + str(list(stored))})"
                          )
    return i, why
