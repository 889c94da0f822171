"""The paper's numbers as tidy CSV under ``results/paper/`` (``python -m reproduce.paper``).

Source: the transcribed tables in ``../shared/paper/tables/*.csv`` (relative to the repository
root; see their README for how they were parsed). One CSV per table, laid out as :data:`LAYOUT`
says; :func:`paper_values` loads one of them for the table modules.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

import pandas as pd

import envs

__all__ = ["SOURCE", "OUT", "LAYOUT", "NOTES", "METRIC_TABLES", "GO2_TABLES", "task_id", "tidy",
           "generate", "paper_values", "main"]

_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # the suite
SOURCE = os.path.join(_ROOT, "..", "shared", "paper", "tables")
OUT = os.path.join(_ROOT, "results", "paper")
METRIC_TABLES = (2, 6, 7, 8, 9, 10, 11, 12)
GO2_TABLES = (1, 5, 13, 14, 15)
METRIC_COLUMNS = ["table", "task", "preferred_objective", "algorithm", "metric", "mean", "std",
                  "raw"]
GO2_COLUMNS = ["table", "task", "preference", "setting", "metric", "value", "raw"]
_GO2_METRICS = ("avg_speed_mps", "avg_torque_nm")

LAYOUT = """\
- **Metric tables** (2, 6, 7, 8, 9, 10, 11, 12): columns `table, task, preferred_objective,
  algorithm, metric, mean, std, raw`. `task` is the suite's task id (`Ant-v2` -> `MO-Ant-v2`,
  `MMSD` -> `MMSD-v1`); `metric` is `eps_star` or `eps_bar` (ε as printed: |g − f| / 1000 for
  MuJoCo, unscaled for MMSD, i.e. the tasks' `eps_scale`); `mean` and `std` keep the printed
  digits (`std` empty where the paper prints none: Table 9); `raw` is the printed cell.
  `algorithm` is the label as printed: registry names where they are one (`PBMORL`, `MOMPO`,
  ...), else the paper's (`PDMORL` for the registry's `PD-MORL`; variants such as `PBMORL-TCH`,
  `PBMORL(20 queries)`, `RSMORL`, `kappa1=80%,kappa2=20%`).
- **Go2 tables** (1, 5, 13, 14, 15): columns `table, task, preference, setting, metric, value,
  raw` plus the table's own (`policy`, `reward_vector`, `param`, `param_value`); metrics
  `avg_speed_mps` (m/s) and `avg_torque_nm` (N·m); `task` is `Go2` as printed (the registry's
  `Go2-5obj-v0` for Table 5, `Go2-v0` for the others).
- **Table 4** (hyperparameters) is copied as it is.
"""

NOTES = """\
- Means and stds keep the printed digits (`E` lowercased in stds); `raw` is the printed cell.
  A cell empty in the paper has no row.
- Table 2 prints Humanoid-v2 and MMSD only; the other six tasks are in Table 6 (Table 2 = Table 6
  on its rows).
- Table 7: MOIA appears on MMSD only, PGMORL and RA on the MuJoCo tasks only.
- Table 8 (PBMORL vs PD-MORL, printed `PDMORL`; the header's `PB MORL` is `PBMORL`): six MuJoCo
  tasks; Hopper-v3 and MMSD are absent (not clear whether the table leaves Hopper-v3 out or the
  extraction dropped it).
- Table 9 has **means only** (`std` empty, `raw` = mean); its caption does not name the metric, but
  every cell matching Table 6 is its eps_star, so `metric` = `eps_star`.
  `PBMORL(40 queries)` is the main setting (= PBMORL in Table 6).
- Table 11: settings `kappa1=...,kappa2=...` (printed `κ_2 = 0` recorded as `kappa2=0%`); the
  default is `kappa1=80%,kappa2=20%` (= PBMORL elsewhere).
- Table 12 prints PBMORL-TCH before PBMORL.
- Printed values breaking the 3-decimal convention, kept as printed: 4.69 and 2.48 (MMSD f1
  eps_star, MORL-Adaptation and MORAL, Tables 2, 6, 9); 5.06 (PGMORL) and 4.67 (RA), Humanoid-v2
  f2 eps_bar, Table 7; 7.56 (PGMORL Hopper-v3 f1 eps_bar, Table 7); 7.87 (PBMORL-TCH Ant-v2 f2
  eps_bar, Table 12).
- Cross-table disagreements, kept as printed: PBMORL HalfCheetah-v2 f2 eps_bar std is 1.17e-8 in
  Table 11 but 1.17e-4 in Tables 7, 8, 10, 12; PBMORL Humanoid-v2 f1 eps_bar std is 8.31e-1 in
  Table 10 but 1.49e-1 in Tables 7, 8, 12. Everything else shared between tables agrees.
- Probable typos, kept: Table 10 WLMORL Hopper-v2 f2 has eps_star 9.922 > eps_bar 9.730 (impossible
  by definition); Table 9 PBMORL(20 queries) HalfCheetah-v2 f2 = 7.498, the only value below the
  7.500 that nearly every method scores on that row.
- Go2 tables (1, 5, 13-15): task `Go2` (no registry id yet). Table 1's PPO rows carry their weight
  vector in `setting` and an empty `preference`. Tables 13-15 at the defaults (α=1.0, β=0.1,
  η=0.2) repeat Table 1's PBMORL rows rounded to 3 decimals.
- Table 4: the seeding budget is 4×10^5 of 8×10^6 steps (5%) for MuJoCo but 4×10^4 of 4×10^6 (1%)
  for the microgrid, although §3.1 says 5%; the main experiments use 40 DM queries (§4.3,
  Table 4), though App. D.1 says 20.
"""


def task_id(env: str) -> str:
    """The suite's task id of a printed env name (``Ant-v2`` -> ``MO-Ant-v2``, ``MMSD`` ->
    ``MMSD-v1``).

    Raises:
        KeyError: a name with no registered task.
    """
    tid = "MMSD-v1" if env == "MMSD" else f"MO-{env}"
    if tid not in envs.TASKS:
        raise KeyError(f"paper env {env!r} maps to {tid!r}, which is not a registered task")
    return tid


def _source(table: int, source: str) -> str:
    path = os.path.join(source, f"table{table:02d}.csv")
    if not os.path.isdir(source):
        raise FileNotFoundError(f"the paper's tables are not at {os.path.abspath(source)} "
                                "(expected ../shared/paper/tables beside the repository)")
    if not os.path.exists(path):
        raise FileNotFoundError(f"no {path}")
    return path


def tidy(table: int, source: str = SOURCE) -> pd.DataFrame:
    """Table ``table`` of the paper as a tidy frame of strings (printed digits kept)."""
    raw = pd.read_csv(_source(table, source), dtype=str, keep_default_na=False)
    if int(raw["table"].iloc[0]) != table:
        raise ValueError(f"table{table:02d}.csv holds table {raw['table'].iloc[0]}")
    if table in METRIC_TABLES:
        out = raw.assign(task=raw["env"].map(task_id))
        return out[METRIC_COLUMNS].reset_index(drop=True)
    if table in GO2_TABLES:
        extra = [c for c in raw.columns if c not in ("table", "preference", "setting",
                                                      *_GO2_METRICS)]
        rows = []
        for _, r in raw.iterrows():
            for metric in _GO2_METRICS:
                rows.append({"table": r["table"], "task": "Go2", "preference": r["preference"],
                             "setting": r["setting"], "metric": metric, "value": r[metric],
                             "raw": r[metric], **{c: r[c] for c in extra}})
        return pd.DataFrame(rows, columns=GO2_COLUMNS + extra)
    return raw


def generate(source: str = SOURCE, out: str = OUT, command: str = "python -m reproduce.paper"
             ) -> list[str]:
    """Write every table's CSV and the README under ``out``; return the paths written."""
    tables = sorted(int(f[5:7]) for f in os.listdir(source) if f.startswith("table")
                    and f.endswith(".csv")) if os.path.isdir(source) else []
    if not tables:
        _source(METRIC_TABLES[0], source)  # raises with the path
    os.makedirs(out, exist_ok=True)
    written, lines = [], []
    for n in tables:
        frame = tidy(n, source)
        path = os.path.join(out, f"table{n:02d}.csv")
        frame.to_csv(path, index=False)
        written.append(path)
        kind = ("metric" if n in METRIC_TABLES else "Go2" if n in GO2_TABLES else "as is")
        lines.append(f"| {n} | `{os.path.basename(path)}` | {kind} | {len(frame)} |")
    readme = os.path.join(out, "README.md")
    with open(readme, "w") as fh:
        src = os.path.relpath(source, _ROOT)
        fh.write(f"# The paper's numbers\n\nGenerated by `{command}` from `{src}/*.csv` "
                 f"(transcription notes: `{src}/README.md`); do not edit by hand.\n\n"
                 f"{LAYOUT}\n"
                 "| table | file | kind | rows |\n|---|---|---|---|\n" + "\n".join(lines)
                 + "\n\nLoad one with `reproduce.paper.paper_values(table)`.\n\n"
                 "## Transcription notes that matter\n\n" + NOTES)
    return [*written, readme]


def paper_values(table: int, folder: str = OUT) -> pd.DataFrame:
    """The tidy CSV of Table ``table`` from ``results/paper/``: ``mean``/``std``/``value`` as
    floats (``std`` NaN where the paper prints none), the printed text in ``raw``.

    Raises:
        FileNotFoundError: the table was not generated (run ``python -m reproduce.paper``).
    """
    path = os.path.join(folder, f"table{table:02d}.csv")
    if not os.path.exists(path):
        raise FileNotFoundError(f"no {path}; run `python -m reproduce.paper`")
    numeric = {"mean", "std", "value"}
    head = pd.read_csv(path, nrows=0).columns
    frame = pd.read_csv(path, dtype={c: str for c in head if c not in numeric},
                        keep_default_na=False, na_values={c: [""] for c in numeric})
    for c in numeric & set(frame.columns):
        frame[c] = frame[c].astype(float)
    if "table" in frame:
        frame["table"] = frame["table"].astype(int)
    return frame


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.paper", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--source", default=SOURCE, help="the transcribed tables")
    parser.add_argument("--out", default=OUT)
    args = parser.parse_args(argv)
    command = ("python -m reproduce.paper " + " ".join(
        sys.argv[1:] if argv is None else list(argv))).strip()
    for path in generate(args.source, args.out, command):
        print(os.path.relpath(path))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
