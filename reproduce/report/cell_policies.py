"""The policy behind each table cell: for every (task, preference, column) of a table, the EP
member that sets the cell's best ε* over its seeds, copied from that run's policies file
(:mod:`reproduce.grid.policy_files`) into a small committed file,

    <out>/policies/<table>/<task>_<preference>_<column>.npz

holding the member's parameters and normalisers (float arrays as float32: they run, they do not
resume training), its objective vector and a JSON ``cell`` entry (table, task, preference,
column, algorithm, seed, ε*, the record's path and checksum, the run's config). ``python -m
reproduce.watch FILE.npz`` renders it. A run's own choice (the Go2's tables,
:mod:`reproduce.go2.go2_outputs`) is copied from the record itself where the policies file is gone.
Cells whose run kept no policies (MOIA, PD-MORL, or a record made elsewhere without its policies
file) are listed as skipped; a committed cell file
whose record is unchanged (same record checksum) is kept when its run's policies file is absent,
as in a fresh clone, so tabulating committed records never loses them.
"""

from __future__ import annotations

import glob
import json
import os
import re

import numpy as np
import pandas as pd

from pbmorl.core.atomic import atomic_write
from reproduce.grid.policy_files import chosen_policy, load_policies, policies_path
from reproduce.report.members import MemberError, choose_member

__all__ = ["CELL_FORMAT", "write_cell_policies", "write_policy_file", "cell_file_name"]

CELL_FORMAT = "pbmorl-cell-policy-v1"


def cell_file_name(task: str, preference: str, column: str) -> str:
    """``<task>_<preference>_<column>.npz`` with the column label made a safe file name."""
    safe = re.sub(r"[^A-Za-z0-9._+-]+", "-", column).strip("-")
    return f"{task}_{preference}_{safe}.npz"


def write_cell_policies(ctx, per_seed: pd.DataFrame) -> tuple[list[str], list[str]]:
    """Write the ε*-setting policy of every cell of ``ctx`` (a :class:`reproduce.grid.cli.Context`
    whose table was scored into ``per_seed``); returns (files written or kept, cells skipped).
    Files of cells the table no longer has are removed."""

    folder = os.path.join(ctx.out, "policies", ctx.exp.name)
    eps = per_seed[per_seed.metric == "eps_star"].dropna(subset=["value"])
    columns = {c.label: c for c in ctx.exp.columns}
    written, skipped, expected = [], [], set()
    for (task, pref, label), rows in eps.groupby(["task", "preferred_objective", "algorithm"],
                                                 sort=True):
        best = rows.sort_values(["value", "seed"], kind="stable").iloc[0]
        spec = ctx.exp.spec(task, columns[label], pref, int(best.seed), ctx.budget)
        path = os.path.join(folder, cell_file_name(task, pref, label))
        expected.add(path)
        why = _write_cell(ctx, spec, task, pref, label, best, path)
        if why is None:
            written.append(path)
        else:
            skipped.append(f"{task} {pref} {label} ({why})")
    for old in glob.glob(os.path.join(glob.escape(folder), "*.npz")):
        if old not in expected:  # a cell this table no longer has
            os.remove(old)
    return written, skipped


def _record_checksum(record: str) -> str | None:
    with open(record) as fh:
        return json.load(fh).get("checksum")


def _write_cell(ctx, spec, task: str, pref: str, label: str, best: pd.Series,
                path: str) -> str | None:
    """Write one cell's file; None when written (or kept, still valid), else why not."""
    cell = {"table": ctx.exp.name, "task": task, "preference": pref, "column": label,
            "algorithm": spec.algorithm, "seed": int(best.seed), "eps_star": float(best.value),
            "budget": ctx.budget.name, "protocol": ctx.budget.protocol}
    return write_policy_file(spec.record_path(ctx.runs), ctx.results.get(spec), path, cell, pref)


def write_policy_file(record: str, result, path: str, cell: dict, preference: str | None
                      ) -> str | None:
    """Copy one EP member of ``record``'s run (``result``, None when unfinished) into the cell
    file ``path``, with ``cell`` (table, task, preference, column, algorithm, seed, ``eps_star``
    or None, budget, protocol) plus the member's index, the record's path, checksum and the
    run's config. The member is the one :func:`reproduce.report.members.choose_member` picks for
    ``preference`` (None: the run's own choice), from the run's policies file; with
    ``preference`` None and no policies file, the chosen policy the record keeps in itself
    (:func:`reproduce.grid.policy_files.chosen_policy`). Returns None when written, or kept (an
    existing file of the same record checksum whose run has neither, as in a fresh clone), else
    why not (a stale file is then removed)."""
    checksum = _record_checksum(record) if os.path.exists(record) else None
    member = _member(record, result, preference)
    if isinstance(member, str):
        if os.path.exists(path):
            with np.load(path, allow_pickle=False) as data:
                kept = json.loads(str(data["cell"])).get("record_checksum")
            if checksum is not None and kept == checksum:
                return None  # the committed file of an unchanged record
            os.remove(path)
        return member
    i, arrays = member
    tail = {k: cell[k] for k in ("budget", "protocol")}  # the key order of earlier files
    cell = {"format": CELL_FORMAT, **{k: v for k, v in cell.items() if k not in tail},
            "ep_index": i, "record": record, "record_checksum": checksum,
            "config": result.config, **tail}
    out = {"cell": np.array(json.dumps(cell)), "objectives": np.asarray(
        result.ep_objectives[i], dtype=np.float64)}
    for key, value in arrays.items():
        v = np.asarray(value)
        out[key] = v.astype(np.float32) if v.dtype == np.float64 and key != "objectives" else v
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    atomic_write(path, lambda fh: np.savez_compressed(fh, **out), binary=True)
    return None


def _member(record: str, result, preference: str | None) -> tuple[int, dict] | str:
    """(EP index, arrays) of the member :func:`write_policy_file` copies, or why there is none."""
    ppath = policies_path(record)
    if result is not None and not os.path.exists(ppath):
        kept = chosen_policy(result) if preference is None else None
        if kept is not None:
            return kept
    if result is None or not os.path.exists(ppath):
        return f"no policies file beside {record}"
    index = load_policies(ppath, members=[])
    try:
        i, _ = choose_member(result, list(index.available), None, preference)
    except MemberError as err:
        return str(err)
    return i, load_policies(ppath, members=[i]).members[i]
