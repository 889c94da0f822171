"""The policies behind a Go2 table and their videos.

Every finished run of a Go2 table (PBMORL under a DM profile, a scalarised-PPO weight) has one
chosen policy, the one its row reports (``extra["chosen"]``). :func:`write_go2_policies` copies
it (from the run's policies file, git-ignored and lost with the machine, else from the copy the
record keeps in ``extra["chosen"]``) into a small committed file in the format of
:mod:`reproduce.report.cell_policies`,

    <out>/policies/<table>/<task>_<preference>_<row label>-s<seed>.npz

so that ``python -m reproduce.watch FILE.npz`` renders it from a fresh clone.
:func:`write_videos` renders a GIF of each PBMORL run's chosen policy: from the record (its
policies file, else its own copy of the chosen policy: the float64 parameters it was evaluated
with), else from the committed file (float32 parameters), else the run is listed as skipped,
with the reason.
"""

from __future__ import annotations

import glob
import os

from reproduce.grid.policy_files import chosen_policy, policies_path
from reproduce.report.cell_policies import cell_file_name, write_policy_file

__all__ = ["write_go2_policies", "write_videos", "go2_policy_path"]


def go2_policy_path(ctx, row, seed: int) -> str:
    """The committed file of the chosen policy of ``row``'s run with ``seed``."""
    return os.path.join(ctx.out, "policies", ctx.exp.name,
                        cell_file_name(ctx.exp.task_id, row.preference, f"{row.label} s{seed}"))


def write_go2_policies(ctx) -> tuple[list[str], list[str]]:
    """Write (or keep) the chosen policy of every finished run of the Go2 table ``ctx`` (a
    :class:`reproduce.go2.go2_tables.Go2Context`); returns (files written or kept, runs skipped
    with the reason). Files of runs the table no longer has are removed."""
    written, skipped, expected = [], [], set()
    for (row, seed), result in sorted(ctx.results.items(),
                                      key=lambda c: (c[0][0].label, c[0][0].preference, c[0][1])):
        spec = ctx.exp.spec(row, seed, ctx.budget)
        path = go2_policy_path(ctx, row, seed)
        expected.add(path)
        cell = {"table": ctx.exp.name, "task": ctx.exp.task_id, "preference": row.preference,
                "column": row.label, "algorithm": spec.algorithm, "seed": int(seed),
                "eps_star": None, "budget": ctx.budget.name, "protocol": ctx.budget.protocol}
        why = write_policy_file(spec.record_path(ctx.runs), result, path, cell, None)
        if why is None:
            written.append(path)
        else:
            skipped.append(f"{row.label} {row.preference} s{seed} ({why})")
    folder = os.path.join(ctx.out, "policies", ctx.exp.name)
    for old in glob.glob(os.path.join(glob.escape(folder), "*.npz")):
        if old not in expected:  # a run this table no longer has
            os.remove(old)
    return written, skipped


def write_videos(ctx, steps: int) -> tuple[list[str], list[str]]:
    """A GIF of the chosen policy of each finished PBMORL run (``reproduce.runs.watch``: the first
    ``steps`` steps of the evaluation protocol's first test episode), written to
    ``<out>/videos/<table>_<preference>_s<seed>.gif``; returns (paths written, runs skipped with
    the reason: neither a policies file nor a committed policy). Call after
    :func:`write_go2_policies`.

    Raises:
        RuntimeError: watch failed on a policy it had (its message is printed above)."""
    from reproduce.runs.watch import main as watch_main

    out = os.path.join(ctx.out, "videos")
    written, skipped = [], []
    for row, seed in sorted(ctx.results, key=lambda c: (c[0].label, c[0].preference, c[1])):
        if row.algorithm != "PBMORL":
            continue
        record = ctx.exp.spec(row, seed, ctx.budget).record_path(ctx.runs)
        in_record = os.path.exists(policies_path(record)) or (
            chosen_policy(ctx.results[(row, seed)]) is not None)
        source = record if in_record else go2_policy_path(ctx, row, seed)
        if not os.path.exists(source):
            skipped.append(f"{row.preference} s{seed} (no policies file beside {record} and no "
                           "committed policy: the run was made where its files are gone)")
            continue
        os.makedirs(out, exist_ok=True)
        path = os.path.join(out, f"{ctx.exp.name}_{row.preference}_s{seed}.gif")
        if watch_main([source, "--out", path, "--steps", str(steps)]) != 0:
            raise RuntimeError(f"{ctx.exp.name}: no video of {source}")
        written.append(path)
    return written, skipped
