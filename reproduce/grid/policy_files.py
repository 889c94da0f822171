"""EP policies beside a run record: ``X.policies.npz`` next to ``X.json``, one MOPPO snapshot per
EP member (``ep<i>/...``) with the record's checksum, written atomically, read without pickle
(:class:`reproduce.grid.store.RecordStore` writes it; ``python -m reproduce.watch`` reads it).

A record can also keep one policy itself: the one its decision maker chose
(``extra["chosen"]["policy"]``, :mod:`pbmorl.core.snapshots`: the Go2's tables), which
:func:`chosen_policy` reads, so that policy survives where the policies file does not."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass

import numpy as np

from pbmorl.core.atomic import atomic_write
from pbmorl.core.interface import RunResult
from reproduce.grid.checksum import content_checksum

__all__ = ["POLICIES_FORMAT", "StoredPolicies", "policies_path", "write_policies",
           "load_policies", "chosen_policy", "save_run"]

POLICIES_FORMAT = "pbmorl-policies-v1"


def policies_path(record_path: str | os.PathLike) -> str:
    """The policies file beside a record: ``X.json`` → ``X.policies.npz``."""
    path = os.fspath(record_path)
    return (path[:-5] if path.endswith(".json") else path) + ".policies.npz"


def write_policies(path: str | os.PathLike, result: RunResult, checksum: str,
                   tmp: str | None = None) -> bool:
    """Write ``result.policies`` to ``path`` atomically (through ``tmp``, default
    ``.<name>.tmp`` beside it); returns whether there was anything to write (nothing is written
    otherwise)."""
    policies = result.policies
    F = np.asarray(result.ep_objectives, dtype=np.float64)
    if not policies or all(p is None for p in policies):
        return False
    if len(policies) != len(F):
        raise ValueError(f"{len(policies)} policies for {len(F)} EP members")
    arrays: dict[str, np.ndarray] = {"format": np.array(POLICIES_FORMAT),
                                     "record_checksum": np.array(checksum)}
    members = [i for i, p in enumerate(policies) if p is not None]
    arrays["members"] = np.array(members, dtype=np.int64)
    for i in members:
        arrays[f"ep{i}/objectives"] = F[i].copy()
        for key, value in policies[i].items():  # type: ignore[union-attr]
            arrays[f"ep{i}/{key}"] = np.asarray(value)
    path = os.fspath(path)
    folder, name = os.path.split(path)
    # a file object: savez adds no suffix
    atomic_write(path, lambda fh: np.savez(fh, **arrays), binary=True,
                 tmp=tmp or os.path.join(folder, f".{name}.tmp"))
    return True


def save_run(run: RunResult, path: str | os.PathLike) -> str | None:
    """Save ``run`` at ``path`` (:meth:`RunResult.save`) and the EP policies it kept beside it
    (:func:`policies_path`, carrying the saved record's content checksum, as a grid's record
    does), so that ``python -m reproduce.watch PATH`` can render them. Returns the policies
    file's path, or None where the run kept no policies (a stale file there is removed)."""
    run.save(path)
    with open(path, encoding="utf-8") as fh:
        checksum = content_checksum(json.load(fh))
    ppath = policies_path(path)
    if write_policies(ppath, run, checksum):
        return ppath
    if os.path.exists(ppath):
        os.unlink(ppath)
    return None


@dataclass(frozen=True)
class StoredPolicies:
    """An opened policies file: ``record_checksum`` (the record it was written with),
    ``available`` (the EP indices with a policy) and, per loaded EP index, the member's arrays
    (``objectives`` and its policy's keys, without the ``ep<i>/``)."""

    path: str
    record_checksum: str
    available: tuple[int, ...]
    members: dict[int, dict[str, np.ndarray]]


def load_policies(path: str | os.PathLike, members: list[int] | None = None) -> StoredPolicies:
    """Open a policies file without pickle (only the EP indices ``members``, default all).

    Raises:
        FileNotFoundError: no such file. ValueError: not a policies file.
    """
    path = os.fspath(path)
    with np.load(path, allow_pickle=False) as data:
        if "format" not in data.files or str(data["format"]) != POLICIES_FORMAT:
            raise ValueError(f"{path} is not a {POLICIES_FORMAT} file")
        present = [int(i) for i in data["members"]]
        wanted = present if members is None else [i for i in members if i in present]
        out: dict[int, dict[str, np.ndarray]] = {i: {} for i in wanted}
        prefixes = {f"ep{i}/": i for i in wanted}
        for key in data.files:
            head, sep, rest = key.partition("/")
            i = prefixes.get(head + sep)
            if i is not None:
                out[i][rest] = data[key]
        return StoredPolicies(path, str(data["record_checksum"]), tuple(present), out)


def chosen_policy(result: RunResult) -> tuple[int, dict[str, np.ndarray]] | None:
    """The chosen policy a record keeps in itself (``extra["chosen"]``: its EP index, the
    first member whose objective vector equals the chosen one, and its acting arrays, float64,
    :data:`pbmorl.core.snapshots.ACTING_KEYS`: no critic, return statistics or Adam state);
    None when the record keeps none, or the chosen vector is not an EP member's."""
    from pbmorl.core.snapshots import decode_policy

    chosen = result.extra.get("chosen")
    if not isinstance(chosen, dict) or not chosen.get("policy") or not chosen.get("objectives"):
        return None
    F = np.asarray(result.ep_objectives, dtype=float)
    target = np.asarray(chosen["objectives"], dtype=float)
    if F.ndim != 2 or F.shape[1] != target.size:
        return None
    hits = np.flatnonzero((F == target).all(axis=1))
    return (int(hits[0]), decode_policy(chosen["policy"])) if hits.size else None
