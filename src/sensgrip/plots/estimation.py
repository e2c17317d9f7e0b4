"""Figures of the estimation chain: F^(X) with the poses, the drive stiffness by eq 21 and by local
regression, and the contact forces: one page per analysed log (``sensgrip analyze --plot``).

Functions take the data and an optional axes, draw, and return the artists; they never show.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sensgrip.estimation.analyze import AnalysisResult
from sensgrip.estimation.pose import Path, Pose
from sensgrip.estimation.stiffness import BranchDirection, drive_stiffness

__all__ = ["mark_onsets", "plot_analysis", "plot_drive_stiffness", "plot_force_position", "plot_session"]

#: most points drawn per path in F^(X): a 1e7-sample log would take minutes to render and a
#: screen shows ~1e3 distinct x positions; every k-th sample keeps the shape (k from the path's length)
MAX_PLOTTED_POINTS = 20_000

_PATH_STYLE = {Path.CLAMPING: ("clamping", "-"), Path.RELEASING: ("releasing", "--")}
_POSE_COLOUR = {Pose.HALF_CONTACT: "#fdf0d5", Pose.FULL_CONTACT: "#fbd5d5"}


def mark_onsets(ax: Any, result: AnalysisResult, path: Path | None = None) -> list[Any]:
    """Each onset (of ``path``, or all) as its 1-sigma span and a line at its X [mm] (half contact
    green, full contact orange; clamping solid, releasing dashed): span, line, span, line, ..."""
    marks = []
    for o in result.onsets:
        if path is not None and o.path != path:
            continue
        colour = "C2" if o.pose == Pose.HALF_CONTACT else "C1"
        marks.append(ax.axvspan((o.x - o.uncertainty) * 1e3, (o.x + o.uncertainty) * 1e3, color=colour, alpha=0.25))
        marks.append(ax.axvline(o.x * 1e3, color=colour, lw=0.8, ls=_PATH_STYLE[o.path][1]))
    return marks


#: legend and hatch of a span of X the analysis did not read as logged, per kind (encoder_faults.SPAN_KINDS)
_SPAN_LABELS = {"frozen": "encoder frozen (X filled)", "glitch": "encoder glitch (X filled)",
                "gap": "samples missing (log gap)"}
_SPAN_HATCHES = {"frozen": "//", "glitch": "\\\\", "gap": ".."}


def mark_frozen(ax: Any, result: AnalysisResult) -> list[Any]:
    """Each freeze of the encoder (``result.frozen_readings``) as a hatched span over the X it hid [mm]:
    the analysis read the straight line in time there (sensgrip.estimation.encoder_faults)."""
    marks = []
    labelled: set[str] = set()
    for f in result.frozen_readings:
        lo, hi = sorted((f.position, f.position + f.jump))
        label = _SPAN_LABELS[f.kind]
        marks.append(ax.axvspan(lo * 1e3, hi * 1e3, facecolor="none", edgecolor="0.4", hatch=_SPAN_HATCHES[f.kind],
                                lw=0.0, label=None if label in labelled else label))
        labelled.add(label)
    return marks


def plot_drive_stiffness(result: AnalysisResult, ax: Any = None, *, path: Path | None = None) -> dict[str, Any]:
    """Eq 21 and the local-regression drive stiffness against X on one axes, onsets marked.

    Parameters
    ----------
    result : AnalysisResult
        From :func:`sensgrip.estimation.analyze`.
    ax : matplotlib Axes, optional
        Where to draw; a new figure when omitted.
    path : Path, optional
        Draw only this path; default both.

    Returns
    -------
    dict
        ``figure``, ``ax``, ``eq21`` and ``local`` (lists of Line2D), ``onsets`` (list of artists).
    """
    if ax is None:
        from sensgrip.plots.experiments import _new

        fig, ax = _new(None, figsize=(8.0, 4.5))  # a Figure, not pyplot: no GUI backend on a headless rig PC
    else:
        fig = ax.figure
    mm = 1e3
    eq21_lines, local_lines = [], []
    codes = result.pose.path
    cut = np.flatnonzero(np.diff(codes)) + 1
    for a, b in zip(np.r_[0, cut], np.r_[cut, codes.size], strict=True):
        code = int(codes[a])
        p = Path.CLAMPING if code > 0 else Path.RELEASING
        if (path is not None and p != path) or b - a < 3 or np.ptp(result.position[a:b]) < 2 * result.interval:
            continue
        label, style = _PATH_STYLE[p]
        eq = drive_stiffness(result.force.force[a:b], result.position[a:b], result.interval,
                             direction=BranchDirection(code))
        (line,) = ax.plot(eq.x_centre * mm, eq.k, style, color="0.65", lw=0.7,
                          label=f"eq 21, {label}" if not any(label in str(h.get_label()) for h in eq21_lines) else None)
        eq21_lines.append(line)
    for res in result.stiffness:
        p = Path.CLAMPING if res.direction == BranchDirection.CLAMPING else Path.RELEASING
        if path is not None and p != path:
            continue
        label, style = _PATH_STYLE[p]
        (line,) = ax.plot(res.x * mm, res.k, style, color="C0" if p == Path.CLAMPING else "C3", lw=1.4,
                          label=f"local regression, {label}"
                          if not any(label in str(h.get_label()) for h in local_lines) else None)
        local_lines.append(line)
    marks = mark_onsets(ax, result, path) + mark_frozen(ax, result)
    ax.set_xlabel("slider position X [mm]")
    ax.set_ylabel("drive stiffness [N/m]")
    ax.set_title(f"drive stiffness over {result.interval * mm:g} mm; onsets ({result.pose.method}) +- 1 sigma")
    finite = np.concatenate([r.k for r in result.stiffness]) if result.stiffness else np.zeros(0)
    if finite.size:
        hi = float(np.percentile(finite, 99.5))
        lo = min(0.0, float(np.percentile(finite, 0.5)))
        free = result.stiffness_median.get(Pose.NO_CONTACT)
        if free is not None and free > 0.0 and hi > 10.0 * free:
            # a locked grasp is ~50x stiffer than the free gripper: on a linear axis the free and
            # half-contact levels (Table 5's regions) would be a flat line at the bottom; linear below
            # the free level, logarithmic above it
            ax.set_yscale("symlog", linthresh=free, linscale=0.5)
        ax.set_ylim(lo, max(hi * 1.2, 1.0))
    ax.legend(loc="upper left", fontsize=8)
    return {"figure": fig, "ax": ax, "eq21": eq21_lines, "local": local_lines, "onsets": marks}


def plot_force_position(result: AnalysisResult, ax: Any = None) -> dict[str, Any]:
    """F^ against X per path (clamping blue, releasing red), poses and onsets marked.

    The estimated poses of the clamping path are shaded behind the curves
    (:func:`sensgrip.plots.experiments.shade_estimated_poses`); each onset is a vertical line at
    its X with its 1-sigma span.

    Parameters
    ----------
    result : AnalysisResult
        From :func:`sensgrip.estimation.analyze`.
    ax : matplotlib Axes, optional
        Where to draw; a new figure when omitted.

    Returns
    -------
    dict
        ``figure``, ``ax``, ``lines`` (path -> Line2D of points), ``poses`` (shaded patches), ``onsets``.
    """
    from sensgrip.plots.experiments import _new, shade_estimated_poses

    fig, ax = _new(ax, figsize=(8.0, 4.5))
    mm = 1e3
    lines = {}
    for p, code in ((Path.CLAMPING, 1), (Path.RELEASING, -1)):
        idx = np.flatnonzero(result.pose.path == code)
        if idx.size == 0:
            continue
        idx = idx[::max(1, idx.size // MAX_PLOTTED_POINTS)]
        label, style = _PATH_STYLE[p]
        colour = "C0" if p == Path.CLAMPING else "C3"
        # points, not one curve: a log holds several passes of each path.  F^'s sigma (a few mN,
        # analysis_summary and the JSON) would be thinner than the points at this scale
        lines[p] = ax.plot(result.position[idx] * mm, result.force.force[idx], ls="none", marker=".", ms=1.0,
                           color=colour, label=f"F^, {label}")[0]
    poses = shade_estimated_poses(ax, result, Path.CLAMPING)
    marks = mark_onsets(ax, result) + mark_frozen(ax, result)
    ax.set_xlabel("slider position X [mm]")
    ax.set_ylabel("actuator force F^ [N]")
    ax.set_title("actuator force F^ against X; onsets +- 1 sigma; clamping poses shaded")
    ax.legend(loc="upper left", fontsize=7, markerscale=8)
    ax.grid(True, lw=0.3)
    return {"figure": fig, "ax": ax, "lines": lines, "poses": poses, "onsets": marks}


def plot_analysis(result: AnalysisResult, *, title: str = "") -> dict[str, Any]:
    """One page per log: F^(X) with the poses, the drive stiffness and, when estimated, the contact forces.

    Parameters
    ----------
    result : AnalysisResult
        From :func:`sensgrip.estimation.analyze`.
    title : str
        Page title (e.g. the log's name); the diameter estimate is appended when there is one.

    Returns
    -------
    dict
        ``figure`` and ``axes`` (tuple), and the artists of each panel under ``force``,
        ``stiffness`` and ``contact`` (None without contact forces).
    """
    from matplotlib.figure import Figure

    from sensgrip.plots.experiments import plot_contact_forces

    panels = 3 if result.contact_forces is not None else 2
    fig = Figure(figsize=(8.0, 4.0 * panels), layout="constrained")
    axes = tuple(np.atleast_1d(fig.subplots(panels, 1)))
    force = plot_force_position(result, ax=axes[0])
    stiffness = plot_drive_stiffness(result, ax=axes[1])
    axes[1].sharex(axes[0])
    contact = plot_contact_forces(result, ax=axes[2]) if panels == 3 else None
    d = result.diameter
    words = [title] if title else []
    if d is not None and d.diameter is not None:
        words.append(f"object diameter {d.diameter * 1e3:.3f} +- {d.uncertainty * 1e3:.3f} mm ({d.label})")
    elif not result.onsets:
        words.append("no contact detected")
    if words:
        fig.suptitle("; ".join(words), fontsize=10)
    return {"figure": fig, "axes": axes, "force": force, "stiffness": stiffness, "contact": contact}


def plot_session(grasps: Any, *, title: str = "") -> dict[str, Any]:
    """A session log's grasps on one page (``sensgrip analyze --per-grasp --plot``).

    Top: X over time [mm], each grasp shaded and labelled with its diameter; middle: F^ over time
    [N] with its onsets; bottom: each grasp's diameter with its 2-sigma bar [mm].

    Parameters
    ----------
    grasps : sequence of GraspAnalysis
        From :func:`sensgrip.estimation.session.analyze_grasps`.
    title : str
        Page title (e.g. the log's name).

    Returns
    -------
    dict
        ``figure`` and ``axes`` (tuple of 3).
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 9.0), layout="constrained")
    ax_x, ax_f, ax_d = fig.subplots(3, 1)
    ax_f.sharex(ax_x)
    found: list[tuple[int, float, float]] = []
    for g in grasps:
        span, res = g.span, g.result
        ax_x.axvspan(span.t_start, span.t_stop, color="#eef3fb" if span.index % 2 else "#fbf7ee", lw=0)
        if res is None:
            label = "not analysed"
        else:
            step = max(1, res.t.size // MAX_PLOTTED_POINTS)
            ax_x.plot(res.t[::step], res.position[::step] * 1e3, color="C0", lw=0.8)
            ax_f.plot(res.t[::step], res.force.force[::step], color="C1", lw=0.8)
            for o in res.onsets:
                ax_f.axvline(o.t, color="k" if o.pose == Pose.HALF_CONTACT else "C3", lw=0.6, ls=":")
            d = res.diameter
            if d is not None and d.diameter is not None:
                label = f"{d.diameter * 1e3:.2f} mm"
                found.append((span.index, d.diameter, d.uncertainty or 0.0))
            else:
                label = "no contact" if not res.onsets else "no diameter"
        ax_x.text(0.5 * (span.t_start + span.t_stop), 0.97, f"{span.index}: {label}", ha="center", va="top",
                  fontsize=8, transform=ax_x.get_xaxis_transform())
    ax_x.set_ylabel("slider position X [mm]")
    ax_x.set_xlabel("time [s]")
    # the onsets' line styles, once (the lines above carry no labels: one per onset)
    ax_f.plot([], [], color="k", lw=0.6, ls=":", label="half-contact onset")
    ax_f.plot([], [], color="C3", lw=0.6, ls=":", label="full-contact onset")
    ax_f.legend(loc="upper right", fontsize="small")
    ax_f.set_ylabel("actuator force F\u0302 [N]")
    ax_f.set_xlabel("time [s]")
    if found:
        k, dm, sd = (np.array(v, dtype=float) for v in zip(*found))
        ax_d.errorbar(k, dm * 1e3, yerr=2.0 * sd * 1e3, fmt="o", capsize=3, label="diameter \u00b1 2\u03c3")
        ax_d.legend(loc="best", fontsize="small")
        # every bar whole inside the axes (matplotlib's margins follow the points, not their bars)
        lo, hi = float(np.min(dm - 2.0 * sd)) * 1e3, float(np.max(dm + 2.0 * sd)) * 1e3
        pad = 0.08 * max(hi - lo, 0.1)
        ax_d.set_ylim(lo - pad, hi + pad)
    else:
        ax_d.text(0.5, 0.5, "no grasp gave a diameter", ha="center", va="center", transform=ax_d.transAxes)
    ax_d.set_xlabel("grasp")
    ax_d.set_ylabel("object diameter [mm]")
    ax_d.set_xticks([g.span.index for g in grasps])
    for ax in (ax_x, ax_f, ax_d):
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    return {"figure": fig, "axes": (ax_x, ax_f, ax_d)}
