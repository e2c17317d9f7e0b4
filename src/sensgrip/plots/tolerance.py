"""Figures of a tolerance study: histograms of the outputs and a tornado chart of variance shares.

Every function takes an optional ``ax`` and returns a typed handle of what it drew; none calls
``plt.show()``.  Axes are in display units (mm, N/m); the data stay SI.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensgrip.studies.summary import Sensitivity
from sensgrip.units import MM

__all__ = ["HistogramHandle", "StudyFigure", "TornadoHandle", "plot_histograms", "plot_study", "plot_tornado"]

#: bins of a histogram
HIST_BINS = 40


@dataclass(frozen=True, slots=True)
class HistogramHandle:
    """Artists of :func:`plot_histograms`: the axes and one bar container per series."""

    ax: Any
    bars: tuple[Any, ...]
    labels: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class TornadoHandle:
    """Artists of :func:`plot_tornado`: the axes, the bars, the groups shown and their shares [-]."""

    ax: Any
    bars: Any
    groups: tuple[str, ...]
    shares: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class StudyFigure:
    """Artists of :func:`plot_study`."""

    figure: Any
    histograms: tuple[HistogramHandle, ...]
    tornados: tuple[TornadoHandle, ...]


def _axes(ax: Any) -> Any:
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots()
    return ax


def _scale(column: str) -> tuple[float, str]:
    if column.endswith("_n_per_m"):
        return 1.0, "N/m"
    if column.endswith("_m"):
        return 1.0 / MM, "mm"
    return 1.0, "-"


def plot_histograms(series: Mapping[str, np.ndarray], unit_column: str, title: str = "",
                    ax: Any = None, bins: int = HIST_BINS) -> HistogramHandle:
    """Overlaid histograms of ``series`` (label -> values in SI; NaN dropped), common bins.

    ``unit_column`` is a column name whose suffix gives the display unit (``_m`` -> mm).
    """
    ax = _axes(ax)
    scale, unit = _scale(unit_column)
    data = {k: np.asarray(v, dtype=float)[np.isfinite(v)] * scale for k, v in series.items()}
    allv = np.concatenate([v for v in data.values() if v.size] or [np.zeros(1)])
    # Rice's rule, 2 n^(1/3) bins, up to ``bins``: 40 bins for 20 samples would read 1.25 samples a tick
    per_series = max((v.size for v in data.values()), default=1)
    edges = np.histogram_bin_edges(allv, bins=min(bins, max(5, math.ceil(2.0 * per_series ** (1.0 / 3.0)))))
    bars = []
    for label, v in data.items():
        _, _, patches = ax.hist(v, bins=edges, alpha=0.55, label=f"{label} (n = {v.size})")
        bars.append(patches)
    ax.set_xlabel(f"{title} [{unit}]" if title else unit)
    ax.set_ylabel("samples")
    if len(data) > 1:
        ax.legend(fontsize="small")
    return HistogramHandle(ax, tuple(bars), tuple(data))


def plot_tornado(sensitivity: Sensitivity, ax: Any = None, top: int = 10, title: str = "") -> TornadoHandle:
    """Horizontal bars of the ``top`` largest variance shares (SRC^2 grouped per point / hinge), or
    of the standardized effects of a :attr:`~sensgrip.studies.summary.Sensitivity.selected` output."""
    ax = _axes(ax)
    grouped = list(sensitivity.grouped().items())[:top]
    groups = tuple(g for g, _ in grouped)[::-1]
    shares = tuple(s for _, s in grouped)[::-1]
    ax.set_yticks(np.arange(len(groups)), groups, fontsize="small")
    if sensitivity.selected:
        # a selected subset (the output exists on part of the samples): effects, never shares
        bars = ax.barh(np.arange(len(groups)), list(shares), color="tab:gray")
        ax.set_xlabel("standardized effect |SRC| [-] (a selected subset: not variance shares)")
    else:
        bars = ax.barh(np.arange(len(groups)), [100.0 * s for s in shares], color="tab:blue")
        ax.set_xlabel("share of variance [%] (SRC$^2$)")
    # two lines: a long output name and its fit statistics did not fit one column's width
    ax.set_title(f"{title or sensitivity.output}\n(R$^2$ = {sensitivity.r2:.2f}, adjusted {sensitivity.adjusted_r2:.2f}, "
                 f"n = {sensitivity.n})", fontsize="small")
    if not sensitivity.selected and sensitivity.shares_disagree:
        ax.text(0.98, 0.02, f"shares sum to {sensitivity.share_sum:.0%}, not R$^2$: rough", transform=ax.transAxes,
                ha="right", va="bottom", fontsize="x-small", color="tab:red")
    return TornadoHandle(ax, bars, groups, shares)


def plot_study(histograms: Sequence[tuple[str, Mapping[str, np.ndarray], str]],
               tornados: Sequence[tuple[str, Sensitivity]]) -> StudyFigure:
    """A study figure: one row of histograms (title, label -> values, unit column) and one row
    of tornado charts (title, sensitivity)."""
    import matplotlib.pyplot as plt

    ncol = max(len(histograms), len(tornados), 1)
    fig, axes = plt.subplots(2, ncol, figsize=(4.2 * ncol, 7.5), squeeze=False)
    hs = tuple(plot_histograms(series, unit, title, ax=axes[0, i]) for i, (title, series, unit) in enumerate(histograms))
    ts = tuple(plot_tornado(s, ax=axes[1, i], title=title) for i, (title, s) in enumerate(tornados))
    for ax in axes[0, len(hs):]:
        ax.set_visible(False)
    for ax in axes[1, len(ts):]:
        ax.set_visible(False)
    if not ts:
        # a row left blank says why (the summary's line: the regression needs parameters + 2 samples)
        note = axes[1, 0]
        note.set_visible(True)
        note.axis("off")
        note.text(0.0, 0.5, "no variance shares: too few samples (10 per varying input) or no scatter\n"
                  "(see the summary; run more --samples)", fontsize="small", va="center", transform=note.transAxes)
    fig.tight_layout()
    return StudyFigure(fig, hs, ts)
