"""Figures of the thesis's experiments on estimated data: Figs. 11-16 and 18.

Each function takes the estimator results it shows and an optional axes, draws, and returns a
dict of the artists (``figure`` and ``ax`` / ``axes`` always); none calls ``plt.show()``.  Axes are
in display units (mm, N, N/m); the data stay SI.  Clamping is drawn solid and releasing dashed;
the estimated poses are shaded with the colours of :data:`sensgrip.plots.sweep.POSE_STYLE`; a
thesis value is drawn in red, dashed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from sensgrip.estimation.analyze import AnalysisResult
from sensgrip.estimation.hysteresis import Repeatability
from sensgrip.estimation.pose import Path, Pose, path_runs
from sensgrip.estimation.size import SizeModel
from sensgrip.estimation.stiffness import BranchDirection, drive_stiffness
from sensgrip.plots.sweep import POSE_STYLE
from sensgrip.units import MM

__all__ = [
    "THESIS_STYLE",
    "plot_calibration_residual",
    "plot_contact_forces",
    "plot_diameters",
    "plot_hysteresis",
    "plot_pose_stiffness",
    "plot_repeatability",
    "plot_stiffness_intervals",
    "shade_estimated_poses",
]

#: how a thesis value is drawn
THESIS_STYLE = {"color": "tab:red", "ls": "--", "lw": 1.0}
_PATH_LINE = {Path.CLAMPING: "-", Path.RELEASING: "--"}
#: samples of the running mean of the repeatability spread (0.2 s at 1 kHz)
SPREAD_WINDOW = 201


def _new(ax: Any, n: int = 1, figsize: tuple[float, float] = (7.0, 4.0), sharex: bool = False) -> tuple[Any, Any]:
    if ax is not None:
        axes = tuple(ax) if isinstance(ax, (list, tuple, np.ndarray)) else ax
        first = axes[0] if isinstance(axes, tuple) else axes
        return first.figure, axes
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(n, 1, sharex=sharex) if n > 1 else fig.subplots()
    return fig, tuple(axes) if n > 1 else axes


def shade_estimated_poses(ax: Any, result: AnalysisResult, path: Path = Path.CLAMPING) -> list[Any]:
    """Shade the X ranges of the estimated poses of one path on ``ax`` (poses from the onsets)."""
    onsets = sorted((o for o in result.onsets if o.path == path), key=lambda o: o.x)
    x = result.position[result.pose.path == (1 if path == Path.CLAMPING else -1)]
    if x.size == 0:
        return []
    edges = [float(np.min(x))] + [o.x for o in onsets] + [float(np.max(x))]
    poses = [Pose.NO_CONTACT] + [o.pose for o in onsets]
    patches, seen = [], set()
    for p, a, b in zip(poses, edges[:-1], edges[1:], strict=True):
        if b <= a:
            continue
        label, colour = POSE_STYLE[p]
        patches.append(ax.axvspan(a / MM, b / MM, color=colour, zorder=0,
                                  label=None if p in seen else f"{label} (estimated)"))
        seen.add(p)
    return patches


def _stiffness_top(result: AnalysisResult) -> float:
    """Upper y-limit of a stiffness plot: the no- and half-contact values, not the locked full contact
    (whose stiffness is the disk's and the wire's, tens of times larger, and would flatten the rest)."""
    full = [o.x for o in result.onsets if o.pose == Pose.FULL_CONTACT]
    limit = min(full) if full else np.inf
    parts = [s.k[s.x < limit - result.interval] for s in result.stiffness]  # windows clear of the lock
    ks = np.concatenate(parts) if parts else np.zeros(0)
    ks = ks[np.isfinite(ks)]
    return max(float(np.percentile(ks, 99.5)) * 1.25, 1.0) if ks.size else 1.0


def _mark_off_scale(ax: Any, result: AnalysisResult) -> list[Any]:
    full = [o.x for o in result.onsets if o.pose == Pose.FULL_CONTACT and o.path == Path.CLAMPING]
    if not full:
        return []
    return [ax.annotate("full contact: k off the scale (locked)", xy=(full[0] / MM, ax.get_ylim()[1]),
                        xytext=(-4, -4), textcoords="offset points", ha="right", va="top", fontsize=7, color="0.25")]


def plot_calibration_residual(position: np.ndarray, residual: np.ndarray, mass: np.ndarray, ax: Any = None, *,
                              thesis_band: float | None = None) -> dict[str, Any]:
    """Fig. 12: calibration residual (true - estimated force) against X, one marker per hung weight.

    Parameters
    ----------
    position, residual, mass : arrays
        Settled rows: X [m], residual [N], hung mass [kg].
    ax : Axes, optional
    thesis_band : float, optional
        The thesis's +- band [N].
    """
    fig, ax = _new(ax, figsize=(7.0, 3.6))
    points = []
    for k, m in enumerate(np.unique(mass)):
        sel = mass == m
        points.append(ax.plot(position[sel] / MM, residual[sel], "o-", ms=4, lw=0.8, color=f"C{k}",
                              label=f"{m * 1e3:g} g")[0])
    band = []
    if thesis_band is not None:
        band = [ax.axhline(s * thesis_band, **THESIS_STYLE, label=f"thesis +-{thesis_band:g} N" if s > 0 else None)
                for s in (1, -1)]
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel("slider position X [mm]")
    ax.set_ylabel("true - estimated force [N]")
    ax.set_title("Experiment 1: residual of the eq 20 calibration")
    ax.legend(loc="upper right", fontsize=8, ncol=4)
    ax.grid(True, lw=0.3)
    return {"figure": fig, "ax": ax, "points": points, "thesis": band}


def plot_repeatability(result: Repeatability, ax: Any = None, *, thesis_spread: float | None = None) -> dict[str, Any]:
    """Fig. 11: (a) X against the commanded current for every run, (b) the run-to-run spread.

    Parameters
    ----------
    result : Repeatability
        From :func:`sensgrip.estimation.hysteresis.repeatability`.
    ax : two Axes, optional
    thesis_spread : float, optional
        The thesis's largest spread [m].
    """
    fig, (ax_a, ax_b) = _new(ax, 2, (7.0, 6.0), sharex=True)
    cmd = result.command
    rising = np.r_[np.diff(cmd) >= 0.0, True]
    runs = []
    for k in range(result.position.shape[0]):
        for sel, style in ((rising, "-"), (~rising, "--")):
            xs = np.where(sel, result.position[k], np.nan)
            runs.append(ax_a.plot(cmd, xs / MM, style, lw=0.7, color="tab:blue", alpha=0.5)[0])
    ax_a.plot([], [], "-", color="tab:blue", label="clamping (current rising)")
    ax_a.plot([], [], "--", color="tab:blue", label="releasing")
    ax_a.set_ylabel("slider position X [mm]")
    ax_a.set_title(f"{result.position.shape[0]} runs on the 94 mm disk")
    ax_a.legend(loc="upper left", fontsize=8)
    # the spread jumps between encoder steps (1 um) from sample to sample: draw its running mean
    # (and the running min - max as a band) over a window of SPREAD_WINDOW samples
    spread = []
    for sel, style, label in ((rising, "-", "clamping"), (~rising, "--", "releasing")):
        idx = np.flatnonzero(sel)
        w = min(SPREAD_WINDOW, idx.size)
        if w < 1:
            continue
        windows = np.lib.stride_tricks.sliding_window_view(result.position_spread[idx] / 1e-6, w)
        centre = cmd[idx][w // 2: w // 2 + windows.shape[0]]
        spread.append(ax_b.plot(centre, windows.mean(axis=1), style, lw=1.2, color="k",
                                label=f"{label}: mean over {w} samples")[0])
        ax_b.fill_between(centre, windows.min(axis=1), windows.max(axis=1), color="0.6", alpha=0.25, lw=0)
    top = float(np.max(result.position_spread)) / 1e-6
    ax_b.set_ylim(0.0, 1.4 * max(top, (thesis_spread or 0.0) / 1e-6, 1e-3))
    mark = []
    if thesis_spread is not None:
        mark = [ax_b.axhline(thesis_spread / 1e-6, **THESIS_STYLE, label=f"thesis +-{thesis_spread / 1e-6:g} um")]
    ax_b.set_xlabel("commanded current [A]")
    ax_b.set_ylabel("spread (max - min) / 2 [um]")
    ax_b.legend(loc="lower right", fontsize=8)
    for a in (ax_a, ax_b):
        a.grid(True, lw=0.3)
    return {"figure": fig, "axes": (ax_a, ax_b), "runs": runs, "spread": spread, "thesis": mark}


def plot_stiffness_intervals(force: np.ndarray, position: np.ndarray, x_end: float,
                             intervals: Sequence[float], local: Mapping[float, tuple[np.ndarray, np.ndarray]],
                             ax: Any = None) -> dict[str, Any]:
    """Fig. 13: eq 21 drive stiffness at several intervals on one no-contact clamping stretch.

    Parameters
    ----------
    force, position : arrays
        F^ [N] and X [m] of the clamping stretch.
    x_end : float
        End of the no-contact window [m].
    intervals : sequence of float
        Eq 21 intervals [m].
    local : mapping
        Interval [m] -> (X [m], k [N/m]) of the local regression, drawn bold.
    ax : Axes, optional
    """
    fig, ax = _new(ax, figsize=(7.0, 4.0))
    lines, bold = [], []
    for n, interval in enumerate(intervals):
        res = drive_stiffness(force, position, interval, direction=BranchDirection.CLAMPING)
        keep = (position[res.index_a] >= 0.0) & (position[res.index_b] <= x_end)
        lines.append(ax.plot(res.x_centre[keep] / MM, res.k[keep], lw=0.6, alpha=0.7, color=f"C{n}",
                             label=f"eq 21, {interval / MM:g} mm")[0])
    for n, (interval, (x, k)) in enumerate(local.items()):
        inside = (x - 0.5 * interval >= 0.0) & (x + 0.5 * interval <= x_end)
        bold.append(ax.plot(x[inside] / MM, k[inside], lw=2.0, color=f"C{n}", ls="-.",
                            label=f"local regression, {interval / MM:g} mm")[0])
    ax.set_xlabel("slider position X [mm]")
    ax.set_ylabel("drive stiffness [N/m]")
    ax.set_title("90 mm disk, clamping, before any contact")
    ax.legend(loc="upper right", fontsize=7, ncol=2)
    ax.grid(True, lw=0.3)
    return {"figure": fig, "ax": ax, "eq21": lines, "local": bold}


def plot_pose_stiffness(results: Mapping[float, AnalysisResult], ax: Any = None) -> dict[str, Any]:
    """Fig. 14: the clamping drive stiffness of every disk, its estimated poses shaded, onsets marked.

    Parameters
    ----------
    results : mapping
        Disk diameter [mm] -> :class:`AnalysisResult`.
    ax : sequence of Axes, optional
        One per disk.
    """
    n = len(results)
    fig, axes = _new(ax, n, (7.0, 1.9 * n + 0.6), sharex=True)
    axes = axes if isinstance(axes, tuple) else (axes,)
    lines, patches, marks = [], [], []
    for a, (d, res) in zip(axes, results.items(), strict=True):
        patches += shade_estimated_poses(a, res, Path.CLAMPING)
        for s in res.stiffness:
            if s.direction == BranchDirection.CLAMPING:
                lines.append(a.plot(s.x / MM, s.k, color="tab:blue", lw=1.3)[0])
        for o in res.onsets:
            if o.path == Path.CLAMPING:
                marks.append(a.axvline(o.x / MM, color="0.3", lw=0.7, ls=":"))
        a.set_ylim(0.0, _stiffness_top(res))
        marks += _mark_off_scale(a, res)
        a.set_ylabel("k [N/m]")
        a.text(0.01, 0.92, f"{d:g} mm", transform=a.transAxes, va="top", fontsize=9, weight="bold")
        a.grid(True, lw=0.3)
    axes[0].legend(loc="upper right", fontsize=7, ncol=3)
    axes[0].set_title("drive stiffness while clamping (local regression, 0.2 mm), poses estimated")
    axes[-1].set_xlabel("slider position X [mm]")
    return {"figure": fig, "axes": axes, "stiffness": lines, "poses": patches, "onsets": marks}


def plot_diameters(onsets: Mapping[float, tuple[float, float]], truth: Mapping[float, float],
                   estimates: Mapping[str, Mapping[float, tuple[float, float]]], size_model: SizeModel | None,
                   ax: Any = None, *, thesis_error: float | None = None) -> dict[str, Any]:
    """Fig. 15: (a) proximal onset against diameter with the regression line, (b) diameter errors.

    Parameters
    ----------
    onsets : mapping
        Nominal diameter [mm] -> (onset X [m], 1-sigma [m]).
    truth : mapping
        Nominal diameter [mm] -> the twin's true diameter [m].
    estimates : mapping
        Method -> nominal diameter [mm] -> (estimate [m], 1-sigma [m]).
    size_model : SizeModel, optional
        Drawn as the line of (a).
    ax : two Axes, optional
    thesis_error : float, optional
        The thesis's largest error [m], shaded in (b).
    """
    fig, (ax_a, ax_b) = _new(ax, 2, (7.0, 6.0))
    ds = np.array(sorted(onsets))
    xo = np.array([onsets[d][0] for d in ds])
    so = np.array([onsets[d][1] for d in ds])
    pts = ax_a.errorbar(xo / MM, ds, xerr=2 * so / MM, fmt="o", color="k", ms=4, capsize=3,
                        label="detected proximal onset (+- 2 sigma)")
    line = None
    if size_model is not None and xo.size:
        grid = np.linspace(xo.min() - 0.2 * MM, xo.max() + 0.2 * MM, 50)
        (line,) = ax_a.plot(grid / MM, size_model.predict(grid) / MM, color="tab:blue", label="regression line")
    ax_a.set_xlabel("proximal onset X [mm]")
    ax_a.set_ylabel("disk diameter [mm]")
    ax_a.set_title("diameter against the slider position at first contact")
    ax_a.legend(loc="upper right", fontsize=8)
    bars = []
    width = 0.35
    for n, (method, est) in enumerate(estimates.items()):
        keys = [d for d in ds if d in est]
        err = np.array([(est[d][0] - truth[d]) / MM for d in keys])
        sig = np.array([2 * est[d][1] / MM for d in keys])
        bars.append(ax_b.errorbar(np.array(keys) + (n - 0.5) * width, err, yerr=sig, fmt="s", ms=5, capsize=3,
                                  color=f"C{n}", label=f"{method} (+- 2 sigma)"))
    band = None
    if thesis_error is not None:
        band = ax_b.axhspan(-thesis_error / MM, thesis_error / MM, color="tab:red", alpha=0.12,
                            label=f"thesis: largest error {thesis_error / MM:g} mm")
    ax_b.axhline(0.0, color="0.5", lw=0.6)
    ax_b.set_xlabel("nominal disk diameter [mm]")
    ax_b.set_ylabel("estimate - true [mm]")
    ax_b.legend(loc="lower left", fontsize=8)
    for a in (ax_a, ax_b):
        a.grid(True, lw=0.3)
    return {"figure": fig, "axes": (ax_a, ax_b), "onsets": pts, "line": line, "errors": bars, "thesis": band}


def plot_contact_forces(result: AnalysisResult, ax: Any = None, *, truth: Mapping[str, np.ndarray] | None = None,
                        thesis: Mapping[str, float] | None = None) -> dict[str, Any]:
    """Fig. 16: actuator force and the contact forces over the clamping pass, +- 1 sigma shaded.

    The pass is the clamping run that ends at the result's end of clamping (its largest X), from
    the run's first sample: one contiguous pass, never two clamping passes of a longer log joined
    across the releasing path between them.

    Parameters
    ----------
    result : AnalysisResult
        With contact forces (a design and a diameter were given).
    ax : Axes, optional
    truth : mapping, optional
        ``proximal`` / ``distal`` -> the twin's true contact force per sample [N] (dotted).
    thesis : mapping, optional
        ``proximal`` / ``distal`` -> the thesis's value [N] (red, dashed).
    """
    fig, ax = _new(ax, figsize=(7.0, 4.0))
    clamp = _clamping_pass(result)
    t = result.t[clamp] - result.t[clamp[0]] if clamp.size else np.zeros(0)
    lines = {}
    fa = result.force
    lines["actuator"] = ax.plot(t, fa.force[clamp], color="k", lw=1.2, label="actuator force F^")[0]
    cf = result.contact_forces
    colours = {"proximal": "tab:orange", "distal": "tab:green"}
    if cf is not None:
        for name, val, sig in (("proximal", cf.proximal, cf.proximal_sigma), ("distal", cf.distal, cf.distal_sigma)):
            lines[name] = ax.plot(t, val[clamp], color=colours[name], lw=1.5,
                                  label=f"{name} (estimated, \u00b11\u03c3 shaded)")[0]
            ax.fill_between(t, (val - sig)[clamp], (val + sig)[clamp], color=colours[name], alpha=0.2, lw=0)
    if truth:
        for name, val in truth.items():
            lines[f"{name}_truth"] = ax.plot(t, val[clamp], color=colours[name], lw=1.0, ls=":",
                                             label=f"{name} (twin truth)")[0]
    marks = []
    if thesis:
        for name, val in thesis.items():
            marks.append(ax.axhline(val, **{**THESIS_STYLE, "color": colours[name]},
                                    label=f"thesis {name} ~{val:g} N"))
    ax.set_xlabel("time from the open gripper [s]")
    ax.set_ylabel("force [N]")
    d = result.diameter
    disk = f" ({d.diameter / MM:.2f} mm disk)" if d is not None and d.diameter is not None else ""
    ax.set_title(f"clamping{disk}: the leading finger's contact forces")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    ax.grid(True, lw=0.3)
    return {"figure": fig, "ax": ax, "lines": lines, "thesis": marks}


def _clamping_pass(result: AnalysisResult) -> np.ndarray:
    """Sample indices of the clamping run that holds the end of clamping, up to it (empty without one)."""
    stop = result.end_of_clamping  # None exactly when the log has no clamping run
    if stop is not None:
        for a, b, code in path_runs(result.pose.path):
            if code > 0 and a <= stop < b:
                return np.arange(a, stop + 1)
    return np.zeros(0, dtype=np.int64)


def plot_hysteresis(result: AnalysisResult, ax: Any = None) -> dict[str, Any]:
    """Fig. 18: drive stiffness while clamping (solid) and releasing (dashed), onsets of both paths.

    Parameters
    ----------
    result : AnalysisResult
    ax : Axes, optional
    """
    fig, ax = _new(ax, figsize=(7.0, 4.0))
    patches = shade_estimated_poses(ax, result, Path.CLAMPING)
    lines, marks = [], []
    for s in result.stiffness:
        p = Path.CLAMPING if s.direction == BranchDirection.CLAMPING else Path.RELEASING
        colour = "tab:blue" if p == Path.CLAMPING else "tab:purple"
        lines.append(ax.plot(s.x / MM, s.k, _PATH_LINE[p], color=colour, lw=1.4, label=p.value)[0])
    for o in result.onsets:
        colour = "tab:blue" if o.path == Path.CLAMPING else "tab:purple"
        marks.append(ax.axvline(o.x / MM, color=colour, lw=0.9, ls=_PATH_LINE[o.path]))
    ax.set_ylim(0.0, _stiffness_top(result))
    marks += _mark_off_scale(ax, result)
    ax.set_xlabel("slider position X [mm]")
    ax.set_ylabel("drive stiffness [N/m]")
    ax.set_title("92 mm: releasing passes the contacts at larger X than clamping")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(True, lw=0.3)
    return {"figure": fig, "ax": ax, "stiffness": lines, "onsets": marks, "poses": patches}
