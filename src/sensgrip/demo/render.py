"""Rendering of the demo: figures from a :class:`~sensgrip.demo.results.DemoAnalysis`, tables
from its rows, the page through :mod:`sensgrip.report.html`, and the same table as plain text for
the terminal.

Nothing here computes a reported number: the tables print the rows (of ``results.json`` when
the report is regenerated) and the figures draw the estimator results the analysis holds.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from sensgrip.estimation.local_stiffness import local_drive_stiffness
from sensgrip.estimation.pose import Path, Pose
from sensgrip.estimation.stiffness import BranchDirection
from sensgrip.plots.experiments import (
    plot_calibration_residual,
    plot_contact_forces,
    plot_diameters,
    plot_hysteresis,
    plot_pose_stiffness,
    plot_repeatability,
    plot_stiffness_intervals,
)
from sensgrip.plots.stage import plot_frf, plot_voltage_step
from sensgrip.plots.sweep import draw_linkage, plot_sweep
from sensgrip.reference import THESIS
from sensgrip.demo.results import (
    FIG13_DISK_MM,
    FORCE_DISK_MM,
    SECTIONS,
    THESIS_STEP_PEAK_A,
    DemoAnalysis,
    ResultRow,
    calibration_residuals,
    demo_protocols,
    fig13_window,
)
from sensgrip.report.html import EmbeddedFigure, Section, Table, cell, figure_png, format_number, render_page

__all__ = ["TABLE_HEADER", "demo_figures", "format_text_table", "render_demo_report", "row_cells"]

TABLE_HEADER = ("quantity", "thesis", "sensgrip", "twin truth", "sensgrip vs thesis")

INTRO = (
    "sensgrip estimates what a flexure-based, underactuated two-finger gripper is holding from the two "
    "signals inside its actuator: the voice-coil current and the slider position. This report runs the "
    "programme of the MSc thesis 'Minimal sensing approach of an underactuated flexure based gripper for "
    "agri-food applications' (2021) on sensgrip's digital twin of the rig, and compares three numbers "
    "wherever it can: the thesis's published result, sensgrip's estimate (computed only from what a rig "
    "measures: time, coil current, slider position and, for the calibration, the hung weight) and the "
    "twin's ground truth, which a real rig would not know.",
    "The twin includes the departures from the model the thesis reports: hinges 20 % stiffer than "
    "designed, fingers that touch 0.78 mm of slider travel apart, creep of the printed hinges, disks that "
    "are not perfectly round, encoder noise and offsets, and the amplifier's gain scatter. Each section "
    "shows its figures (poses shaded; clamping solid, releasing dashed; the thesis's value in red, dashed) "
    "and a table; '+-' is sensgrip's 1-sigma uncertainty where the estimator gives one.",
)

SECTION_TEXT: dict[str, tuple[str, ...]] = {
    "model": ("The kinetostatic model closes the gripper on a rigid 92 mm disk: the actuator force and the "
              "drive stiffness dF/dX against the slider position, with the three gripping poses shaded, and the "
              "linkage at the open and the closed end of the sweep. The estimators below use this model for "
              "the diameter and the contact forces.",),
    "stage": ("A chirp on the bare stage gives its frequency response and the eigenfrequency of the flexure "
              "guide (thesis Fig. 22); a 10.7 V step in voltage mode shows the coil warming over half an hour "
              "(Figs. 7-8).",),
    "calibration": ("Experiment 1: the stage stands vertical, weights of 0, 50 and 100 g are hung on it and the "
                    "current is stepped through Table 8's values. Eq 20 is fitted to the settled rows by least "
                    "squares; the residual is the hung weight minus the estimated actuator force.",),
    "repeatability": ("Experiment 2 on the 94 mm disk, repeated: the slider position against the commanded "
                      "current for every run, and the run-to-run spread.",),
    "stiffness": ("The drive stiffness is the slope of the estimated actuator force over the slider position. "
                  "Eq 21 takes a finite difference over a fixed interval; sensgrip's local regression fits a "
                  "line to every sample in the window. The thesis's bands are for eq 21 on the 90 mm disk before "
                  "any contact.",),
    "poses": ("The pose (no contact, half contact: the proximal phalanges touch, full contact: the distal "
              "ones too) is estimated from breakpoints of the force against the slider position. Transition "
              "region I is the slider travel between the first and the second finger touching (Table 5).",),
    "size": ("The diameter follows from the slider position at the first proximal contact: by a straight "
             "line fitted over the disks (the thesis's way, written to size.toml) or by inverting the "
             "kinetostatic model, which needs no calibration disks.",),
    "contact": ("The contact forces of one finger follow from the estimated actuator force and the model, "
                "with the hinge stiffness scaled from the force at the distal contact.",),
    "natural": ("The thesis's natural grasp lets the object slide towards the palm; the twin holds its disk "
                "fixed, so this experiment is not reproduced.",),
    "hysteresis": ("The same 92 mm grasp, clamping against releasing: the printed hinges creep, and the "
                   "releasing path passes the contact boundaries at larger slider positions.",),
}


def row_cells(row: ResultRow) -> tuple[str, ...]:
    """The five HTML cells of one result row (numbers in display units)."""
    s = row.scale
    note = row.note
    quantity = cell(row.quantity, small=f"{row.source} [{row.unit}]" + (f" - {note}" if note else ""))
    thesis = cell(value=None if row.thesis is None else row.thesis / s,
                  small=row.thesis_text if row.thesis is not None else "",
                  text="" if row.thesis is not None else (row.thesis_text or "-"),
                  cls="num", key=row.key, column="thesis")
    sens = cell(value=None if row.sensgrip is None else row.sensgrip / s,
                sigma=None if row.sigma is None else row.sigma / s,
                text="" if row.sensgrip is not None else "not estimated", cls="num", key=row.key, column="sensgrip")
    truth = cell(value=None if row.truth is None else row.truth / s, cls="num", key=row.key, column="truth")
    beat = row.beats_thesis_by
    versus = cell(f"{beat:.2g}x smaller" if beat is not None else "", cls="better" if beat is not None else "")
    return (quantity, thesis, sens, truth, versus)


def _table(key: str, rows: Sequence[ResultRow]) -> Table:
    return Table(key, TABLE_HEADER, tuple(row_cells(r) for r in rows))


def _fig(key: str, fig: Any, caption: str, alt: str) -> EmbeddedFigure:
    png = figure_png(fig)
    fig.clear()
    return EmbeddedFigure(key, png, caption, alt)


def _new_figure(figsize: tuple[float, float]) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


# -- figures per section ---------------------------------------------------------------------------

def _model_figures(a: DemoAnalysis) -> list[EmbeddedFigure]:
    fig = _new_figure((7.0, 8.5))
    grid = fig.add_gridspec(3, 1)
    ax_f = fig.add_subplot(grid[0])
    ax_k = fig.add_subplot(grid[1], sharex=ax_f)
    ax_c = fig.add_subplot(grid[2])
    plot_sweep(a.sweep, ax=(ax_f, ax_k, ax_c))
    out = [_fig("model-sweep", fig, "The model's closing sweep on a rigid 92 mm disk: actuator force and drive "
                "stiffness against the slider position, poses shaded; the contact forces against the actuator force.",
                "model sweep: force and stiffness against slider position")]
    fig = _new_figure((6.0, 5.5))
    draw_linkage(a.sweep, rows=(0, -1), ax=fig.subplots())
    out.append(_fig("model-linkage", fig, "The linkage at the first (grey) and the last (blue) slider position of "
                    "the sweep, with the disk.", "drawing of the gripper linkage and the disk"))
    return out


def _stage_figures(a: DemoAnalysis) -> list[EmbeddedFigure]:
    fig = _new_figure((7.0, 5.0))
    protocol = demo_protocols(a.settings)["chirp"]
    plot_frf(a.frf, a.frf_fit, ax=tuple(fig.subplots(2, 1, sharex=True)),
             thesis_hz=float(THESIS["stage_eigenfrequency"].value),
             f_range=(protocol.f_start, protocol.f_stop))  # type: ignore[union-attr]
    out = [_fig("stage-frf", fig, "Frequency response of the bare stage from the chirp (Fig. 22): H1 estimate "
                "over the chirp's sweep where the coherence exceeds 0.5, the fitted mass-spring-damper and the thesis's 9.5 Hz.",
                "stage frequency response magnitude and phase")]
    fig = _new_figure((7.0, 3.6))
    plot_voltage_step(a.voltage_step, ax=fig.subplots(), thesis_peak=THESIS_STEP_PEAK_A)
    out.append(_fig("stage-step", fig, "The 10.7 V step (Figs. 7-8): measured coil current and the coil's true "
                    "temperature rise.", "voltage step current and temperature over time"))
    return out


def _calibration_figures(a: DemoAnalysis) -> list[EmbeddedFigure]:
    log = a.calibration_log
    x, m = log.channel("x_act_m"), log.channel("load_mass_kg")
    residual = calibration_residuals(a.calibration, log)
    fig = _new_figure((7.0, 3.6))
    plot_calibration_residual(x, residual, m, ax=fig.subplots(), thesis_band=float(THESIS["force_residual_band"].value))
    return [_fig("calibration-residual", fig, "Residual of the calibration for each hung weight against the slider "
                 "position (Fig. 12; each row predicted from the other rows), with the thesis's +-0.08 N band.", "calibration residual against position")]


def _repeatability_figures(a: DemoAnalysis) -> list[EmbeddedFigure]:
    fig = _new_figure((7.0, 6.0))
    plot_repeatability(a.repeatability, ax=tuple(fig.subplots(2, 1, sharex=True)),
                       thesis_spread=float(THESIS["repeat_spread_x"].value))
    return [_fig("repeatability", fig, "Every run's slider position against the commanded current (Fig. 11a) and "
                 "the spread over the runs (Fig. 11b).", "repeated runs and their spread")]


def _stiffness_figures(a: DemoAnalysis) -> list[EmbeddedFigure]:
    res = a.analyses[FIG13_DISK_MM]
    idx, x_end = fig13_window(res)
    f, x = res.force.force[idx], res.position[idx]
    intervals = tuple(float(v) for v in THESIS["fig13_intervals"].value)  # type: ignore[union-attr]
    local = {}
    for iv in intervals:
        r = local_drive_stiffness(f, x, iv, direction=BranchDirection.CLAMPING)
        local[iv] = (r.x, r.k)
    fig = _new_figure((7.0, 4.0))
    plot_stiffness_intervals(f, x, x_end, intervals, local, ax=fig.subplots())
    return [_fig("stiffness-intervals", fig, "Drive stiffness on the 90 mm disk before contact for the thesis's three "
                 "intervals (Fig. 13): eq 21 (thin) and sensgrip's local regression (bold, dash-dot).",
                 "drive stiffness for three intervals")]


def _pose_figures(a: DemoAnalysis) -> list[EmbeddedFigure]:
    n = len(a.analyses)
    fig = _new_figure((7.0, 1.9 * n + 0.6))
    plot_pose_stiffness(a.analyses, ax=tuple(np.atleast_1d(fig.subplots(n, 1, sharex=True))))
    return [_fig("poses", fig, "Drive stiffness while clamping each disk, the estimated poses shaded and the "
                 "detected onsets dotted (Fig. 14).", "drive stiffness and poses for each disk")]


def _size_figures(a: DemoAnalysis) -> list[EmbeddedFigure]:
    onsets, truth = {}, {}
    estimates: dict[str, dict[float, tuple[float, float]]] = {"regression": {}, "model": {}}
    for d, res in a.analyses.items():
        truth[d] = float(a.grasps[d].ground_truth_metadata()["disk"]["effective_diameter_m"])  # type: ignore[index]
        o = res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
        if o is not None:
            onsets[d] = (o.x, o.uncertainty)
        for method in ("regression", "model"):
            row = a.row(f"diameter_{method}_{d:.0f}")
            if row.sensgrip is not None:
                estimates[method][d] = (row.sensgrip, row.sigma or 0.0)
    fig = _new_figure((7.0, 6.0))
    plot_diameters(onsets, truth, estimates, a.size_model, ax=tuple(fig.subplots(2, 1)),
                   thesis_error=float(THESIS["diameter_error_max"].value))
    return [_fig("size", fig, "Proximal onset against the disk diameter with the regression line (Fig. 15a) and "
                 "the error of both methods against the twin's true diameter (Fig. 15b).",
                 "diameter regression and errors")]


def _contact_figures(a: DemoAnalysis) -> list[EmbeddedFigure]:
    res = a.analyses.get(FORCE_DISK_MM)
    if res is None or res.contact_forces is None:
        return []
    log = a.grasps[FORCE_DISK_MM]
    truth = {"proximal": log.ground_truth("true_f_proximal_n"), "distal": log.ground_truth("true_f_distal_n")}
    thesis = {"proximal": float(THESIS["contact_force_proximal_92"].value),
              "distal": float(THESIS["contact_force_distal_92"].value)}
    fig = _new_figure((7.0, 4.0))
    plot_contact_forces(res, ax=fig.subplots(), truth=truth, thesis=thesis)
    return [_fig("contact-forces", fig, "Actuator force and the estimated proximal and distal contact forces (+-1 "
                 "sigma shaded) while clamping the 92 mm disk (Fig. 16), the twin's true forces dotted.",
                 "contact forces over time")]


def _hysteresis_figures(a: DemoAnalysis) -> list[EmbeddedFigure]:
    res = a.analyses.get(FORCE_DISK_MM)
    if res is None:
        return []
    fig = _new_figure((7.0, 4.0))
    plot_hysteresis(res, ax=fig.subplots())
    return [_fig("hysteresis", fig, "Drive stiffness on the 92 mm disk, clamping (solid) and releasing (dashed), with "
                 "each path's detected onsets (Fig. 18); shading: the poses while clamping.",
                 "clamping against releasing drive stiffness")]


FIGURES: dict[str, Callable[[DemoAnalysis], list[EmbeddedFigure]]] = {
    "model": _model_figures,
    "stage": _stage_figures,
    "calibration": _calibration_figures,
    "repeatability": _repeatability_figures,
    "stiffness": _stiffness_figures,
    "poses": _pose_figures,
    "size": _size_figures,
    "contact": _contact_figures,
    "natural": lambda a: [],
    "hysteresis": _hysteresis_figures,
}


#: the analysis the forked figure workers draw (set only while a pool runs, read by _draw_section)
_SHARED: dict[str, DemoAnalysis] = {}


def _draw_section(key: str) -> tuple[str, list[EmbeddedFigure]]:
    return key, FIGURES[key](_SHARED["analysis"])


def demo_figures(analysis: DemoAnalysis, *, jobs: int | None = None) -> dict[str, list[EmbeddedFigure]]:
    """Section -> its embedded figures, drawn by ``jobs`` processes (default: the cores).

    The sections are independent, so on a machine that can fork (Linux) they are drawn in worker
    processes that inherit the analysis (nothing large is pickled; only the PNG bytes come back);
    elsewhere, or with ``jobs=1``, in this process.
    """
    import multiprocessing
    import os

    jobs = (os.cpu_count() or 1) if jobs is None else jobs
    if jobs <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return {key: FIGURES[key](analysis) for key in SECTIONS}
    from concurrent.futures import ProcessPoolExecutor

    # the costliest sections first, so the workers finish together
    order = sorted(SECTIONS, key=lambda k: -_FIGURE_COST.get(k, 1))
    _SHARED["analysis"] = analysis
    try:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("fork")) as pool:
            drawn = dict(pool.map(_draw_section, order))
    finally:
        _SHARED.clear()
    return {key: drawn[key] for key in SECTIONS}


#: relative drawing time of each section's figures (measured once, for the work order only)
_FIGURE_COST = {"model": 5, "stage": 4, "poses": 3, "repeatability": 2, "size": 2, "hysteresis": 1, "contact": 1,
                "stiffness": 1, "calibration": 1, "natural": 0}


def render_demo_report(analysis: DemoAnalysis, doc: Mapping[str, Any], *, jobs: int | None = None) -> str:
    """The report page: the introduction, then one section per experiment with figures and a table."""
    figures = demo_figures(analysis, jobs=jobs)
    sections = []
    for key, (title, source) in SECTIONS.items():
        rows = [r for r in analysis.rows if r.section == key]
        sections.append(Section(key, title, source, SECTION_TEXT.get(key, ()), tuple(figures[key]),
                                (_table(key, rows),) if rows else ()))
    settings = doc.get("settings", {})
    timings = doc.get("timings_s", {})
    footer = (f"sensgrip {doc.get('sensgrip_version', '?')}; twin seed {settings.get('seed')}; "
              f"{'quick' if settings.get('quick') else 'full'} run"
              + (f"; {timings['total']:.1f} s" if "total" in timings else "")
              + ". Files: " + ", ".join(sorted(set(doc.get("files", {}).values()))) + ".")
    title = "sensgrip demo: the thesis's programme on the digital twin"
    return render_page(title, INTRO, sections, footer)


#: characters of a row's note the terminal table shows beside a blank estimate [-]
NOTE_WIDTH = 60


def format_text_table(rows: Sequence[ResultRow], width: int = 44) -> str:
    """The result table as plain text for a terminal (display units)."""
    def num(v: float | None, s: float, sig: float | None = None) -> str:
        if v is None:
            return "-"
        text = format_number(v / s)
        return text + (f" +-{format_number(sig / s, 2)}" if sig is not None else "")

    head = f"{'quantity':{width}}  {'unit':>10}  {'thesis':>10}  {'sensgrip':>18}  {'truth':>10}  vs thesis"
    lines = [head, "-" * len(head)]
    section = None
    for r in rows:
        if r.section != section:
            section = r.section
            lines.append(f"[{SECTIONS[section][0]}]")
        q = r.quantity if len(r.quantity) <= width else r.quantity[: width - 3] + "..."
        beat = r.beats_thesis_by
        tail = "" if beat is None else f"{beat:.2g}x smaller"
        if r.sensgrip is None and r.note:
            # a blank estimate says why (the report's note, shortened for a terminal line)
            tail = r.note if len(r.note) <= NOTE_WIDTH else r.note[: NOTE_WIDTH - 3] + "..."
        lines.append(f"{q:{width}}  {r.unit:>10}  {num(r.thesis, r.scale):>10}  "
                     f"{num(r.sensgrip, r.scale, r.sigma):>18}  {num(r.truth, r.scale):>10}  {tail}")
    return "\n".join(lines)
