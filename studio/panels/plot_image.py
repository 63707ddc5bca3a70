"""The sweep plot as a PNG, for a report or a slide: the points the studio's chart shows, drawn by
matplotlib's Agg backend (no display needed), with the same axis titles."""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np

__all__ = ["plot_png"]

PLOT_SIZE_IN = (6.4, 4.0)
PLOT_DPI = 150


def plot_png(xs: Sequence[float], ys: Sequence[float], *, x_label: str, y_label: str, title: str) -> bytes:
    """A line through one point per body, as the panel's chart draws it."""
    from matplotlib.figure import Figure  # a Figure alone: pyplot's global state is not thread-safe

    figure = Figure(figsize=PLOT_SIZE_IN, dpi=PLOT_DPI, layout="constrained")
    axes = figure.add_subplot()
    axes.plot(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float), marker="o", color="#2a6f97", linewidth=2)
    axes.set_xlabel(x_label)
    axes.set_ylabel(y_label)
    axes.set_title(title, fontsize=10)
    axes.grid(alpha=0.3)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()
