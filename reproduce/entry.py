"""The shared entry point of the table and figure modules (issue 20, item 6).

Each ``reproduce/tableN.py`` and ``figN.py`` is one line over this module, and
``python -m reproduce.<name> [options]`` works as before (the options are
:mod:`reproduce.grid.cli`'s, or :mod:`reproduce.go2.go2_tables`' for the Go2). What a figure draws
and which grid's runs it uses is in :data:`FIGURES`; a figure with its own drawing code (Figs. 3,
11, 12) passes it in.

    EXPERIMENT, main = table("table6", __name__)       # reproduce/table6.py
    GRID, draw, main = figure("fig6", __name__)        # reproduce/fig6.py
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import matplotlib.pyplot as plt

from reproduce.go2.go2_experiments import GO2_EXPERIMENTS, Go2Experiment
from reproduce.go2.go2_tables import go2_fig_main, go2_table_main
from reproduce.grid.cli import Context
from reproduce.grid.experiments import EXPERIMENTS, Experiment
from reproduce.report.fig_common import fig_main
from reproduce.report.fig_metrics import metric_bars
from reproduce.report.figures import front_panels
from reproduce.report.table_files import table_main

__all__ = ["FigureFacts", "FIGURES", "Main", "as_script", "table", "figure", "go2_figure"]

Main = Callable[[Sequence[str] | None], int]  # a module's ``main(argv)``: the exit status
Draw = Callable[[Context], plt.Figure]


@dataclass(frozen=True)
class FigureFacts:
    """A figure's grid (the experiment whose runs it draws, shared with its table) and, where
    the figure has no drawing code of its own, how it draws (None: the module passes it)."""

    grid: str
    draw: Draw | None = None


FIGURES: dict[str, FigureFacts] = {
    "fig3": FigureFacts("table6"),
    "fig6": FigureFacts("table6", front_panels),
    "fig7": FigureFacts("table7", front_panels),
    "fig8": FigureFacts("table8", front_panels),
    "fig10": FigureFacts("table9", functools.partial(
        metric_bars, columns=["PBMORL(40 queries)", "PBMORL(20 queries)", "PBMORL(10 queries)"])),
    "fig11": FigureFacts("table6"),
    "fig12": FigureFacts("fig12"),
    "fig13": FigureFacts("table12", front_panels),
    "fig14": FigureFacts("fig14", metric_bars),
}


def as_script(module: str, main: Main) -> Main:
    """``main``; when ``module`` (the caller's ``__name__``) is ``"__main__"`` (``python -m``),
    it first runs ``main`` on the command line and exits with its status."""
    if module == "__main__":
        raise SystemExit(main(None))
    return main


def table(name: str, module: str) -> tuple[Experiment | Go2Experiment, Main]:
    """The experiment of table ``name`` (MuJoCo/MMSD or the Go2's) and its ``main``."""
    if name in GO2_EXPERIMENTS:
        go2 = GO2_EXPERIMENTS[name]
        return go2, as_script(module, functools.partial(go2_table_main, go2))
    exp = EXPERIMENTS[name]
    return exp, as_script(module, functools.partial(table_main, exp))


def figure(name: str, module: str, draw: Draw | None = None,
           tasks: Sequence[str] | None = None) -> tuple[str, Draw, Main]:
    """Figure ``name``'s grid (``GRID``: reproduce.all reads it), its drawing (``draw``, else
    :data:`FIGURES`' own) and its ``main`` (:func:`reproduce.report.fig_common.fig_main`; ``tasks``:
    the only tasks of the grid it draws)."""
    facts = FIGURES[name]
    drawing = draw or facts.draw
    if drawing is None:
        raise ValueError(f"{name} has no drawing in FIGURES; its module must pass draw")
    what = f"Figure {name.removeprefix('fig')}"
    main = functools.partial(_fig, name, facts.grid, what, drawing, tasks)
    return facts.grid, drawing, as_script(module, main)


def _fig(name: str, grid: str, what: str, draw: Draw, tasks: Sequence[str] | None,
         argv: Sequence[str] | None = None) -> int:
    return fig_main(name, grid, what, draw, argv, tasks=tasks)


def go2_figure(exp: Go2Experiment, draw: Callable[[Any], plt.Figure], module: str) -> Main:
    """The ``main`` of a Go2 figure module (:func:`reproduce.go2.go2_tables.go2_fig_main`)."""
    return as_script(module, functools.partial(go2_fig_main, exp, draw))
