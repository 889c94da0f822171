"""The README's verdict: which of the paper's claims hold on our numbers, written from the
committed CSVs, never by hand.

    python -m reproduce.verdict [--readme README.md] [--results results] [--check]

Each verdict block of the README sits between ``<!-- verdict:NAME -->`` and
``<!-- /verdict:NAME -->`` and is rewritten from its source CSVs; ``--check`` rewrites nothing
and exits 1 when a block differs from what the CSVs give (a test runs it on the committed
README). Blocks:

- ``replication``: PBMORL against each peer in Tables 6 and 7 at the ``small`` budget, under each
  protocol (``results/small{,-equal-compute}/table{6,7}_signs.csv``, from
  :func:`reproduce.report.tables.sign_checks`): rows won, lost and level, ours beside the paper's;
  a grid run for fewer seeds than the budget's (its ``partial/``) gets the same lines, labelled
  with its seeds, once every run of those seeds has finished, and before that its progress line
  with the counts so far as sub-items marked as not yet a verdict;
- ``go2``: Table 1's claims at the Go2 budget (``results/go2-4m/table1_claims.csv``, or the
  partial table's while the grid is unfinished), from :func:`reproduce.go2.go2_tables.claim_table`;
- ``paper_row``: the MO-Hopper-v2 f2 row at the paper's budget (issue 31,
  ``results/paper-hopper/table{6,7}.csv``, or their ``partial/`` copies while the row is under
  way): per column our ε* against the paper's (difference and ratio; ε* is smaller when better),
  and whether PBMORL's rank among the columns both have is the paper's.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from collections.abc import Callable, Sequence

import pandas as pd

from reproduce.grid.budgets import PROTOCOLS, folder_name, get_budget, protocol_summary
from reproduce.report.tables import sign_summary

__all__ = ["BLOCKS", "replication_block", "go2_block", "paper_row_block", "render", "main"]

GO2_BUDGET = "go2-4m"
GO2_ROWS = 13  # Table 1's rows: PBMORL's three profiles and ten scalarised-PPO policies


REPLICATION_BUDGET = "small"


def replication_block(results: str) -> list[str]:
    """Per protocol and table: PBMORL's wins, losses and level rows against each peer, ours and
    the paper's, from the ``_signs.csv`` files of the ``small`` budget's folders; one line
    naming the commands of those not run yet."""
    lines, missing, progress = [], [], []
    budget = get_budget(REPLICATION_BUDGET)
    for protocol in PROTOCOLS:
        folder = folder_name(budget.name, protocol)
        for table in ("table6", "table7"):
            path = os.path.join(results, folder, f"{table}_signs.csv")
            if not os.path.exists(path):
                flag = "" if protocol == "paper" else f" --protocol {protocol}"
                missing.append(f"`python -m reproduce.{table} --budget {budget.name}{flag}`")
                complete = _complete_partial(results, folder, table, protocol)
                if complete:
                    lines += complete
                    continue
                progress += _progress_line(results, folder, table, protocol)
                progress += _interim_lines(results, folder, table)
                continue
            signs = pd.read_csv(path)
            seeds = int(signs[["seeds_reference", "seeds_peer"]].min().min()) if len(
                signs) else 0
            rel = _link(results, os.path.join(results, folder, f"{table}.md"))
            lines += [f"**[Table {table[-1]}]({rel}), `{budget.name}` budget, "
                      f"{protocol_summary(protocol)}** (at least "
                      f"{seeds} seed(s) a cell; level: equal at the printed precision):", "",
                      *sign_summary(signs), ""]
    if missing:
        lines.append(f"**PBMORL against its peers (Tables 6 and 7, `{budget.name}` budget, "
                     f"{budget.seeds} seeds)**: not complete on the current code: "
                     f"{', '.join(missing)}.")
        if progress:
            lines += ["", *progress]
    return lines[:-1] if lines and lines[-1] == "" else lines


def _partial_files(results: str, folder: str, table: str
                   ) -> tuple[pd.Series | None, pd.DataFrame | None]:
    """A table's partial grid: its progress row and its ``_signs`` rows (None where absent)."""
    part = os.path.join(results, folder, "partial")
    prog, signs = (os.path.join(part, f"{table}{end}.csv") for end in ("_progress", "_signs"))
    p = pd.read_csv(prog, keep_default_na=False).iloc[0] if os.path.exists(prog) else None
    return p, (pd.read_csv(signs) if os.path.exists(signs) else None)


def _complete_partial(results: str, folder: str, table: str, protocol: str) -> list[str]:
    """The verdict of a partial grid whose every run of its seeds has finished (issue 32: the
    3-seed verdict before the budget's 5 seeds), labelled with those seeds; none otherwise."""
    p, signs = _partial_files(results, folder, table)
    if p is None or signs is None or int(p.runs_done) < int(p.runs_total):
        return []
    rel = _link(results, os.path.join(results, folder, "partial", f"{table}.md"))
    return [f"**[Table {table[5:]}]({rel}), `{p.budget}` budget, {protocol_summary(protocol)}** "
            f"(seeds {p.seeds} of every cell, {p.selection}: all {int(p.runs_total)} runs; "
            "level: equal at the printed precision):", "", *sign_summary(signs), ""]


def _interim_lines(results: str, folder: str, table: str) -> list[str]:
    """While a partial grid runs: its sign counts over the rows where both columns have a
    finished run so far, as sub-items marked as not yet a verdict; none without rows."""
    p, signs = _partial_files(results, folder, table)
    if p is None or signs is None or not len(signs):
        return []
    seeds = sorted({int(n) for n in signs[["seeds_reference", "seeds_peer"]].to_numpy().ravel()})
    head = (f"  - So far, not yet a verdict: the {len(signs)} (row, peer) pairs with finished runs "
            f"on both sides ({'–'.join(map(str, (seeds[0], seeds[-1])))} seed(s) a side):")
    return [head, *("    " + line for line in sign_summary(signs))]


def _progress_line(results: str, folder: str, table: str, protocol: str) -> list[str]:
    """The progress of a table's partial grid (``partial/<table>_progress.csv``, written by
    :func:`reproduce.report.table_files.write_progress`), as one list item; none where it has no
    partial table."""
    path = os.path.join(results, folder, "partial", f"{table}_progress.csv")
    if not os.path.exists(path):
        return []
    p = pd.read_csv(path, keep_default_na=False).iloc[0]
    rel = _link(results, os.path.join(results, folder, "partial", f"{table}.md"))
    what = f", {p.selection}" if p.selection else ""
    return [f"- Progress: [Table {table[5:]} at `{p.budget}`]({rel}), "
            f"{protocol_summary(protocol).split(':')[0]}: {int(p.runs_done)} of "
            f"{int(p.runs_total)} runs of seeds {p.seeds} finished{what}."]


def _go2_source(results: str) -> tuple[str, bool] | None:
    """(folder holding table1's outputs, partial?) or None when neither exists."""
    whole = os.path.join(results, GO2_BUDGET)
    for folder, partial in ((whole, False), (os.path.join(whole, "partial"), True)):
        if os.path.exists(os.path.join(folder, "table1_seeds.csv")):
            return folder, partial
    return None


def go2_block(results: str) -> list[str]:
    """The Go2 verdict lines from Table 1's outputs under ``results/go2-4m/``."""
    found = _go2_source(results)
    if found is None:
        return [f"Table 1 (the Go2) at `{GO2_BUDGET}` has no finished run yet: "
                f"`python -m reproduce.table1 --budget {GO2_BUDGET}`."]
    folder, partial = found
    seeds = pd.read_csv(os.path.join(folder, "table1_seeds.csv"))
    rel = _link(results, os.path.join(folder, "table1.md"))
    rows = seeds.groupby(["preference", "setting"], dropna=False).ngroups  # PPO: no preference
    what = (f"{rows} of its {GO2_ROWS} rows so far (partial)" if partial
            else f"all {GO2_ROWS} rows")
    steps = get_budget(GO2_BUDGET).steps("Go2-v0")
    lines = [f"**The Go2** ([Table 1]({rel}) at `{GO2_BUDGET}`, {steps:,} env steps per policy, "
             f"seed {', '.join(str(s) for s in sorted(set(seeds.seed)))}; {what}):", ""]
    claims_csv = os.path.join(folder, "table1_claims.csv")
    claims = pd.read_csv(claims_csv, keep_default_na=False) if os.path.exists(
        claims_csv) else pd.DataFrame(columns=["claim", "ours", "paper", "holds"])
    for r in claims.itertuples():
        lines.append(f"- {r.claim}: **{'holds' if r.holds == 'yes' else 'does not hold'}** "
                     f"(ours {r.ours}; paper {r.paper}).")
    if not len(claims):
        lines.append("- no claim of the paper can be checked on the rows finished so far.")
    pb = seeds[seeds.setting.str.startswith("PBMORL")]
    if len(pb):
        table = pd.read_csv(os.path.join(folder, "table1.csv"))
        paper = table[table.setting.str.startswith("PBMORL")
                      & (table.metric == "avg_speed_mps")].paper.max()
        fastest = pb.avg_speed_mps.max()
        lines.append(f"- PBMORL's chosen policies: fastest {fastest:.3f} m/s (paper: {paper}), "
                     f"lowest survived share of the test episodes {pb.survived.min():.2f}.")
    return lines


def _link(results: str, path: str) -> str:
    """``path`` relative to the folder above ``results`` (the README's), for a Markdown link."""
    return os.path.relpath(path, os.path.dirname(results) or ".")


PAPER_ROW = ("paper-hopper", "MO-Hopper-v2", "f2")  # folder under results/, task, preference
PAPER_ROW_COLUMNS = 7  # PBMORL, MORL-Adaptation, META-MORL, MOMPO, MORAL (Table 6), PGMORL, RA


def _paper_row_frame(results: str) -> tuple[pd.DataFrame, dict[str, str], bool]:
    """The row's ε* cells from Tables 6 and 7 (whole tables first, else the partial ones), one
    per algorithm (Table 6's PBMORL where both have it); the .md file of each table read (table
    name → path), and whether any came from partial/."""
    folder, task, pref = PAPER_ROW
    frames, partial, read = [], False, {}
    for table in ("table6", "table7"):
        for sub, is_partial in (("", False), ("partial", True)):
            path = os.path.join(results, folder, sub, f"{table}.csv")
            if os.path.exists(path):
                frames.append(pd.read_csv(path))
                partial |= is_partial
                read[table] = path[:-len(".csv")] + ".md"
                break
    if not frames:
        return pd.DataFrame(), {}, False
    cells = pd.concat(frames, ignore_index=True)
    cells = cells[(cells.task == task) & (cells.preferred_objective == pref)
                  & (cells.metric == "eps_star")]
    return cells.drop_duplicates("algorithm", keep="first").reset_index(drop=True), read, partial


def paper_row_block(results: str) -> list[str]:
    """The paper-budget row's verdict line (module docstring), from its CSVs."""
    folder, task, pref = PAPER_ROW
    cells, read, partial = _paper_row_frame(results)
    budget = get_budget("paper")
    head = (f"**The paper's budget on one row** ({task}, the DM preferring {pref}, "
            f"B = {budget.steps(task):,} env steps per policy, ε*, smaller is better")
    if cells.empty:
        return [f"{head}): no column finished yet: `python -m reproduce.table6 --budget paper "
                f"--only {task} --preferences {pref} --seeds 3`."]
    links = ", ".join(f"[Table {name[-1]}]({_link(results, md)})" for name, md in read.items())
    lines = [f"{head}; {len(cells)} of its {PAPER_ROW_COLUMNS} columns"
             f"{' so far' if partial else ''}: {links}):", ""]
    for r in cells.itertuples():
        seeds = int(r.seeds)
        lines.append(f"- {r.algorithm}: ours {r.mean:.3f} ({seeds} seed{'s' * (seeds != 1)}), "
                     f"paper {r.paper_mean:.3f}: difference {r.mean - r.paper_mean:+.3f}, "
                     f"ratio {r.mean / r.paper_mean:.3f}.")
    if "PBMORL" not in set(cells.algorithm):
        lines.append("- PBMORL's rank: not known yet (PBMORL's run has not finished).")
        return lines
    ours = int(cells["mean"].rank(method="min")[cells.algorithm == "PBMORL"].iloc[0])
    paper = int(cells["paper_mean"].rank(method="min")[cells.algorithm == "PBMORL"].iloc[0])
    same = "the paper's" if ours == paper else f"not the paper's ({paper} of {len(cells)})"
    lines.append(f"- PBMORL ranks {ours} of the {len(cells)} columns: {same}.")
    return lines


BLOCKS: dict[str, Callable[[str], list[str]]] = {"replication": replication_block,
                                                  "go2": go2_block, "paper_row": paper_row_block}


def _pattern(name: str) -> re.Pattern[str]:
    return re.compile(rf"(<!-- verdict:{name} -->\n)(.*?)(<!-- /verdict:{name} -->)", re.S)


def render(readme: str, results: str) -> str:
    """``readme`` with every verdict block rewritten from the CSVs under ``results``.

    Raises:
        ValueError: a block's markers are missing from ``readme``."""
    for name, block in BLOCKS.items():
        pat = _pattern(name)
        if not pat.search(readme):
            raise ValueError(f"the README has no '<!-- verdict:{name} -->' ... "
                             f"'<!-- /verdict:{name} -->' block")
        body = "\n".join(block(results)) + "\n"
        readme = pat.sub(lambda m, body=body: m.group(1) + body + m.group(3), readme)
    return readme


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m reproduce.verdict", description=__doc__.split(
        "\n\n")[0])
    ap.add_argument("--readme", default="README.md")
    ap.add_argument("--results", default="results")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if a block differs from the CSVs")
    args = ap.parse_args(argv)
    with open(args.readme) as fh:
        old = fh.read()
    try:
        new = render(old, args.results)
    except ValueError as e:
        print(f"verdict: {e}", file=sys.stderr)
        return 2
    if args.check:
        if new != old:
            print(f"verdict: {args.readme} differs from the CSVs under {args.results}/; run "
                  "python -m reproduce.verdict", file=sys.stderr)
            return 1
        print(f"verdict: {args.readme} matches the CSVs")
        return 0
    if new != old:
        with open(args.readme, "w") as fh:
            fh.write(new)
    print(f"verdict: {args.readme} {'rewritten' if new != old else 'unchanged'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
