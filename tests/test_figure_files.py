"""Figures are written as the same bytes on every rerun (no time stamp in the PDF)."""

from __future__ import annotations

import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from reproduce.report.figures import save  # noqa: E402


def _figure() -> plt.Figure:
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1, 2], [2, 0, 1])
    return fig


def test_the_same_figure_saved_twice_is_the_same_bytes(tmp_path):
    first = save(_figure(), str(tmp_path / "a"), "f")
    time.sleep(1.1)  # a PDF creation date has one-second resolution
    second = save(_figure(), str(tmp_path / "b"), "f")
    for p, q in zip(first, second, strict=True):
        with open(p, "rb") as fa, open(q, "rb") as fb:
            assert fa.read() == fb.read(), p
    with open(first[1], "rb") as fh:
        assert b"CreationDate" not in fh.read()
