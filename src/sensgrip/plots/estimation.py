"""Figures of the estimation chain: drive stiffness by eq 21 and by local regression, poses shaded.

Functions take the data and an optional axes, draw, and return the artists; they never show.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sensgrip.estimation.analyze import AnalysisResult
from sensgrip.estimation.pose import Path, Pose
from sensgrip.estimation.stiffness import BranchDirection, drive_stiffness

__all__ = ["plot_drive_stiffness"]

_PATH_STYLE = {Path.CLAMPING: ("clamping", "-"), Path.RELEASING: ("releasing", "--")}
_POSE_COLOUR = {Pose.HALF_CONTACT: "#fdf0d5", Pose.FULL_CONTACT: "#fbd5d5"}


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
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 4.5))
    else:
        fig = ax.figure
    mm = 1e3
    eq21_lines, local_lines, marks = [], [], []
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
    for o in result.onsets:
        if path is not None and o.path != path:
            continue
        colour = "C2" if o.pose == Pose.HALF_CONTACT else "C1"
        marks.append(ax.axvspan((o.x - o.uncertainty) * mm, (o.x + o.uncertainty) * mm, color=colour, alpha=0.25))
        marks.append(ax.axvline(o.x * mm, color=colour, lw=0.8,
                                ls=_PATH_STYLE[o.path][1]))
    ax.set_xlabel("slider position X [mm]")
    ax.set_ylabel("drive stiffness [N/m]")
    ax.set_title(f"drive stiffness over {result.interval * mm:g} mm; onsets ({result.pose.method}) +- 1 sigma")
    finite = np.concatenate([r.k for r in result.stiffness]) if result.stiffness else np.zeros(0)
    if finite.size:
        hi = float(np.percentile(finite, 99.5))
        ax.set_ylim(min(0.0, float(np.percentile(finite, 0.5))), max(hi * 1.2, 1.0))
    ax.legend(loc="upper left", fontsize=8)
    return {"figure": fig, "ax": ax, "eq21": eq21_lines, "local": local_lines, "onsets": marks}
