"""The study's plots as PNG: figure against parameter, histograms, stability maps.

Uses matplotlib's Agg backend (headless). One function per plot kind, and
:func:`draw_plots` drawing every plot the study lists.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)
import numpy as np  # noqa: E402

from .engine import STATUS_OK  # noqa: E402
from .report import agreement_share, numeric  # noqa: E402
from .study import Plot, Study  # noqa: E402


def _ok(records: list[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    return [r for r in records if r["status"] == STATUS_OK]


LOG_AXIS_SPAN = 30.0   # a positive axis spanning this ratio or more is drawn logarithmic


def scale_axis(ax: Any, axis: str, values: np.ndarray) -> None:
    """Logarithmic ``axis`` ("x" or "y") when ``values`` are positive over a wide span."""
    if values.size and values.min() > 0 and values.max() / values.min() >= LOG_AXIS_SPAN:
        (ax.set_xscale if axis == "x" else ax.set_yscale)("log")


def draw_histogram(ax: Any, records: list[Mapping[str, Any]], plot: Plot) -> None:
    values = numeric(r[plot.figure] for r in _ok(records))
    ax.hist(values, bins=max(5, int(np.sqrt(values.size))), color="tab:blue", alpha=0.8)
    ax.set_xlabel(plot.figure)
    ax.set_ylabel("runs")
    ax.set_title(f"{plot.figure}: {values.size} runs, {len(records) - len(_ok(records))} failed")


def draw_scatter(ax: Any, records: list[Mapping[str, Any]], plot: Plot) -> None:
    ok = [r for r in _ok(records) if numeric([r[plot.x], r[plot.figure]]).size == 2]
    x = np.array([float(r[plot.x]) for r in ok])
    ax.plot(x, [float(r[plot.figure]) for r in ok], "o", markersize=3, alpha=0.7)
    scale_axis(ax, "x", x)
    ax.set_xlabel(plot.x)
    ax.set_ylabel(plot.figure)
    ax.set_title(f"{plot.figure} against {plot.x}")


def draw_stability(ax: Any, records: list[Mapping[str, Any]], plot: Plot,
                   prediction: str) -> None:
    """Simulated stable/unstable points over the predicted boundary (the 0.5 contour of the
    predicted outcome on the grid), with the share of points where the two agree."""
    ok = _ok(records)
    x = np.array([float(r[plot.x]) for r in ok])
    y = np.array([float(r[plot.y]) for r in ok])
    predicted = np.array([float(bool(r[prediction])) for r in ok])
    simulated = np.array([bool(r[plot.figure]) for r in ok])
    if len(np.unique(x)) > 1 and len(np.unique(y)) > 1 and 0 < predicted.sum() < predicted.size:
        ax.tricontourf(x, y, predicted, levels=[-0.5, 0.5, 1.5], colors=["#f6d0d0", "#d0f0d0"])
        ax.tricontour(x, y, predicted, levels=[0.5], colors="k", linewidths=1.5)
    ax.plot(x[simulated], y[simulated], "o", color="tab:green", label="simulated stable")
    ax.plot(x[~simulated], y[~simulated], "x", color="tab:red", label="simulated unstable")
    scale_axis(ax, "x", x)
    scale_axis(ax, "y", y)
    ax.margins(0.05)
    share, count = agreement_share(records, plot.figure, prediction)
    ax.set_xlabel(plot.x)
    ax.set_ylabel(plot.y)
    ax.set_title(f"{plot.figure}: agrees with the prediction at {100 * share:.1f} % "
                 f"of {count} points\n(shaded: predicted stable; line: predicted boundary)")
    ax.legend(loc="best", fontsize="small")


def draw_plots(study: Study, records: list[Mapping[str, Any]], out_dir: Path) -> list[Path]:
    """Draw every plot of the study into ``out_dir``; returns the PNG paths."""
    paths = []
    for index, plot in enumerate(study.plots):
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        if plot.kind == "histogram":
            draw_histogram(ax, records, plot)
        elif plot.kind == "scatter":
            draw_scatter(ax, records, plot)
        else:
            draw_stability(ax, records, plot, study.prediction)
        axes = "_".join(a for a in (plot.figure, plot.x, plot.y) if a)
        path = out_dir / f"{index:02d}_{plot.kind}_{axes}.png"
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths
