"""Plot the Pareto fronts (output sets) of stored run records:

    python -m reproduce.plot_front RUN.json [RUN.json ...] [--out FILE.png] [--all-points]

One panel per task; each record's EP is one labelled set ("algorithm pref seed"), and with
``--all-points`` every evaluated policy is drawn faintly behind it. Writes FILE.png and FILE.pdf.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

import envs
from pbmorl.interface import RunResult
from reproduce.figures import plot_front_sets, save

__all__ = ["main"]


def _label(r: RunResult) -> str:
    spec = r.extra.get("run_spec", {})
    pref = spec.get("preference", "")
    return f"{r.algorithm} {pref} seed {r.seed}".replace("  ", " ")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.plot_front", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="run records (JSON) to plot")
    parser.add_argument("--out", default="fronts.png", help="output file (.png; a .pdf too)")
    parser.add_argument("--all-points", action="store_true",
                        help="also draw every evaluated policy of each run")
    args = parser.parse_args(argv)
    records: dict[str, list[RunResult]] = {}
    for path in args.runs:
        try:
            r = RunResult.load(path)
        except (OSError, ValueError, KeyError, TypeError) as err:
            parser.error(f"{path}: not a readable run record ({err})")
        records.setdefault(r.task_id, []).append(r)
    fig = plt.figure(figsize=(4.0 * len(records), 3.4))
    for i, (task, runs) in enumerate(records.items()):
        spec = envs.task_spec(task)
        ax = fig.add_subplot(1, len(records), i + 1,
                             projection="3d" if spec.n_obj == 3 else None)
        if args.all_points:
            for r in runs:
                P = np.array([p.objectives for p in r.points])
                if len(P):
                    ax.scatter(*P.T, s=4, alpha=0.15, color="0.5")
        plot_front_sets(ax, [(_label(r), r.ep_objectives) for r in runs], spec.objective_names,
                        task)
        ax.legend(fontsize=6)
    fig.tight_layout()
    out, _ = os.path.splitext(args.out)
    save(fig, os.path.dirname(out) or ".", os.path.basename(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
