"""Where ``python -m reproduce.watch`` finds the policy to watch: every policy file the suite
writes, as a :class:`Source` (a record-like object, the policy's arrays, its EP index, why it was
chosen, and a label for the video's title).

- a grid's run record ``X.json`` with its policies file ``X.policies.npz`` beside it
  (:meth:`reproduce.grid.store.RecordStore.save`), or the chosen policy the record keeps in itself;
- a record saved from Python with :func:`reproduce.grid.policy_files.save_run` (the record and its
  EP policies beside it); one saved with plain ``RunResult.save`` keeps no policies, and the
  message says how to save it with them;
- a table cell's policy ``results/<budget>/policies/<table>/X.npz``
  (:mod:`reproduce.report.cell_policies`);
- a browser session's policy file: ``final/pNN.npz`` (the page's downloads) or
  ``queries/qNNN/left.npz`` / ``right.npz`` (:mod:`pbmorl.interactive.session`), with the
  session's ``run.json`` and the objective vector the page showed, when the file is still in its
  session folder.

A records' policies file (``X.policies.npz``) passed by itself is answered with the record to
pass instead.
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from reproduce.report import members
from reproduce.runs.video import VideoError

__all__ = ["WatchError", "Source", "load_source", "choose_member", "RERUN_HINT",
           "KEEPS_NO_POLICIES", "SAVE_HINT"]

RERUN_HINT = ("records keep their EP policies only when the run was made locally by a version "
              "that writes them; rerun the record's grid locally into a fresh record folder, e.g. "
              "`python -m reproduce.table2 --budget smoke --only MO-Swimmer-v2 --runs "
              "local/runs` (a finished record is never rerun: use a new --runs folder or move "
              "the record aside), then watch the new record")


# algorithms whose records never get a policies file (pbmorl.core.recording)
KEEPS_NO_POLICIES = {"MOIA": "its output is open-loop action schedules, not policies",
                     "PD-MORL": "its policies are TD3 networks, not MOPPO slots"}


SNAPSHOT_FORMAT = "pbmorl-policy-v1"  # a MOPPO slot snapshot's meta (pbmorl/core/moppo/slots.py)
SAVE_HINT = ("RunResult.save keeps no policies; save the run with its EP policies beside it: "
             "`from reproduce.grid.policy_files import save_run; save_run(run, \"run.json\")` "
             "(writes run.json and run.policies.npz), then watch run.json")

class WatchError(VideoError):
    """A problem the command reports in one line (exit status 2); a video that cannot be
    written (:class:`~reproduce.runs.video.VideoError`) is one too."""


@dataclass(frozen=True)
class Source:
    """A policy to watch: ``result`` (a RunResult, or an object with its ``task_id``, ``seed``,
    ``algorithm``, ``config``, ``ep_objectives`` (n, m) and ``extra``), the policy's
    ``arrays``, its EP ``index``, ``why`` it was chosen, and ``label`` (what the video's title
    calls it). ``stored`` is False where no objective vector is known for it."""

    result: Any
    arrays: Mapping[str, Any]
    index: int
    why: str
    label: str
    stored: bool = True


def choose_member(result: Any, stored: Sequence[int], policy: int | None,
                  preference: str | None) -> tuple[int, str]:
    """The EP index to watch and why (module docstring), by
    :func:`reproduce.report.members.choose_member`. ``stored``: the indices with a policy.

    Raises:
        WatchError: an index out of range, no stored policy for it, no way to choose one.
    """
    try:
        return members.choose_member(result, stored, policy, preference)
    except members.MemberError as err:
        raise WatchError(str(err)) from None


def _load(path: str) -> tuple[Any, dict[str, Any]]:
    """The record at ``path`` and its raw JSON."""
    from pbmorl.core.interface import RunResult
    try:
        with open(path) as fh:
            raw = json.load(fh)
        return RunResult.from_dict(raw), raw
    except FileNotFoundError:
        raise WatchError(f"no record {path}") from None
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise WatchError(f"{path} is not a readable run record ({type(err).__name__}: "
                         f"{err})") from None


def _from_record(args: argparse.Namespace) -> Source:
    """A run record: the chosen member's arrays from its policies file (or the chosen policy it
    keeps itself)."""
    from reproduce.grid.policy_files import chosen_policy
    from reproduce.grid.store import content_checksum, load_policies, policies_path

    result, raw = _load(args.record)
    pref = (result.extra.get("run_spec") or {}).get("preference", "?")
    print(f"record: {args.record} ({result.algorithm} on {result.task_id}, seed {result.seed}, "
          f"preference {pref}; EP of {len(result.ep_objectives)})")
    label = f"{result.algorithm} {'' if pref == '?' else pref + ' '}seed {result.seed}"
    ppath = policies_path(args.record)
    kept = chosen_policy(result) if not os.path.exists(ppath) else None
    if kept is not None and args.preference is None and args.policy in (None, kept[0]):
        return Source(result, kept[1], kept[0], "the policy the run chose, kept in its record",
                      f"{label}, EP member {kept[0]}")
    grid = "run_spec" in result.extra  # written by a grid, not by RunResult.save
    if not os.path.exists(ppath):
        if result.algorithm in KEEPS_NO_POLICIES:
            raise WatchError(f"{result.algorithm} keeps no policies to watch: "
                             f"{KEEPS_NO_POLICIES[result.algorithm]}")
        raise WatchError(f"no policies file {ppath}: {RERUN_HINT if grid else SAVE_HINT}")
    try:
        index = load_policies(ppath, members=[])
    except ValueError as err:
        raise WatchError(str(err)) from None
    checksum = raw.get("checksum") or content_checksum(raw)
    if index.record_checksum != checksum:
        raise WatchError(f"{ppath} was written with another record (its record checksum "
                         f"differs): {RERUN_HINT if grid else SAVE_HINT}")
    i, why = choose_member(result, list(index.available), args.policy, args.preference)
    return Source(result, load_policies(ppath, members=[i]).members[i], i, why,
                  f"{label}, EP member {i}")


def _read_npz(path: str) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise WatchError(f"no policy file {path}") from None
    except (OSError, ValueError) as err:
        raise WatchError(f"{path} is not a readable .npz ({err})") from None


def _from_cell(args: argparse.Namespace, arrays: dict[str, np.ndarray]) -> Source:
    """A table cell's policy file (:mod:`reproduce.report.cell_policies`) as a one-member record."""
    cell = json.loads(str(arrays["cell"]))
    if args.policy not in (None, 0):
        raise WatchError("a cell policy file holds one policy: --policy must be 0 or left out")
    result = SimpleNamespace(task_id=cell["task"], seed=int(cell["seed"]),
                             algorithm=cell["algorithm"], config=cell["config"],
                             ep_objectives=np.asarray([arrays["objectives"]], dtype=float),
                             extra={"run_spec": {"preference": cell["preference"]}})
    print(f"cell: {cell['table']} {cell['task']} {cell['preference']} {cell['column']} "
          f"(budget {cell['budget']}, protocol {cell['protocol']}): seed {cell['seed']}, "
          + ("" if cell.get("eps_star") is None else f"ε* = {cell['eps_star']:.6g}, ")
          + f"EP member {cell['ep_index']} of {cell['record']}")
    return Source(result, arrays, 0, f"the policy behind the cell, EP member {cell['ep_index']}",
                  f"{cell['table']} {cell['preference']} {cell['column']} cell "
                  f"(seed {cell['seed']})")


def _session_of(path: str) -> tuple[str, dict[str, Any]] | None:
    """The browser session folder holding ``path`` (up to three levels up) and its run.json."""
    from pbmorl.interactive.session import SESSION_FORMAT

    folder = os.path.dirname(os.path.abspath(path))
    for _ in range(3):
        try:
            with open(os.path.join(folder, "run.json"), encoding="utf-8") as fh:
                run = json.load(fh)
            if isinstance(run, dict) and run.get("format") == SESSION_FORMAT:
                return folder, run
        except (OSError, ValueError):
            pass
        folder = os.path.dirname(folder)
    return None


def _shown_vector(root: str, rel: str) -> list[float] | None:
    """The objective vector the page showed for the policy file ``rel`` of session ``root``."""
    listed: list[Any] = []
    for name in ("final/final.json", *sorted(
            os.path.relpath(q, root) for q in _queries(root))):
        try:
            with open(os.path.join(root, name), encoding="utf-8") as fh:
                data = json.load(fh)
        except (OSError, ValueError):
            continue
        listed += data if isinstance(data, list) else [data.get("left"), data.get("right")]
    hits = [e["F"] for e in listed if isinstance(e, dict) and e.get("policy") == rel]
    return hits[0] if hits else None


def _queries(root: str) -> list[str]:
    import glob

    return glob.glob(os.path.join(glob.escape(root), "queries", "q*", "query.json"))


def _from_session(args: argparse.Namespace, arrays: dict[str, np.ndarray],
                  meta: dict[str, Any]) -> Source:
    """A browser session's policy (a MOPPO snapshot): the task from its metadata, the config and
    seed from the session's run.json, the vector the page showed for it."""
    if args.policy not in (None, 0):
        raise WatchError("a session policy file holds one policy: --policy must be 0 or left "
                         "out")
    found = _session_of(args.record)
    root, run = found if found is not None else (None, {})
    rel = os.path.relpath(os.path.abspath(args.record), root).replace(os.sep, "/") if root \
        else os.path.basename(args.record)
    F = _shown_vector(root, rel) if root else None
    config = run.get("config") or {"moppo": {"hidden": meta.get("hidden", 64)}}
    result = SimpleNamespace(task_id=meta["task_id"], seed=int(run.get("seed", 0)),
                             algorithm="PBMORL", config=config,
                             ep_objectives=np.asarray([F if F is not None else
                                                       [np.nan] * int(meta["m"])], dtype=float),
                             extra={})
    where = f"session {root}" if root else "no session folder around it (its config unknown: " \
        "the default MOPPO settings)"
    print(f"session policy: {args.record} ({meta['task_id']}; {where})")
    return Source(result, arrays, 0, f"the browser session's {rel}",
                  f"browser session {rel}", stored=F is not None)


def load_source(args: argparse.Namespace) -> Source:
    """The policy ``args.record`` names (module docstring), or a WatchError saying which file to
    pass instead."""
    from reproduce.grid.policy_files import POLICIES_FORMAT
    from reproduce.report.cell_policies import CELL_FORMAT

    if not args.record.endswith(".npz"):
        return _from_record(args)
    arrays = _read_npz(args.record)
    if "cell" in arrays and json.loads(str(arrays["cell"])).get("format") == CELL_FORMAT:
        return _from_cell(args, arrays)
    if "format" in arrays and str(arrays["format"]) == POLICIES_FORMAT:
        record = args.record[:-len(".policies.npz")] + ".json"
        raise WatchError(f"{args.record} is a run record's policies file: pass the record "
                         f"itself, python -m reproduce.watch {record}")
    meta = json.loads(str(arrays["meta"])) if "meta" in arrays else {}
    if meta.get("format") == SNAPSHOT_FORMAT and "task_id" in meta:
        return _from_session(args, arrays, meta)
    raise WatchError(f"{args.record} is none of the policy files watch reads: a run record "
                     "(X.json, its policies beside it), a table cell's policy "
                     "(results/<budget>/policies/<table>/X.npz) or a browser session's policy "
                     "(SESSION/final/pNN.npz, SESSION/queries/qNNN/left.npz)")
