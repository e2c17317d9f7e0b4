"""A report of one's own log: ``sensgrip analyze LOG ... --report R.html``.

One self-contained page (:mod:`sensgrip.report.html`: CSS inline, figures embedded, readable on a
phone) built from the same summary ``analyze --json`` prints (``analysis_summary`` /
``session_summary`` of :mod:`sensgrip.cli.estimate_cmd`), so the page and the JSON never disagree:
what the gripper held (diameter, contact forces, drive stiffness, each with its 1-sigma and the
method), the contact onsets and transition regions, the notes in full, the analysis figure, and
where every input came from (the log's and the calibration's SHA-256, the design, the options and
sensgrip's version), so that a figure in a paper can be traced back to its run.

Display units (mm, N, N/m, s) are converted here, at the edge; the summary is SI.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from sensgrip.report.html import EmbeddedFigure, Section, Table, cell, render_page
from sensgrip.units import MM

__all__ = ["ANALYSIS_FIGURE_CAPTION", "analysis_report", "session_report"]

#: what the analysis page (:func:`sensgrip.plots.estimation.plot_analysis`) shows, for its caption
ANALYSIS_FIGURE_CAPTION = "F\u0302(X) with the poses, the drive stiffness and, when estimated, the contact forces"

#: a session report draws each grasp's own page of figures up to this many grasps (each ~100 kB
#: of PNG); beyond it the session's overview figure stands for them
MAX_GRASP_FIGURES = 12

_METHOD_WORDS = {
    "regression": "regression on calibration disks (sensgrip fit-size), at their touches (its predictor and frame)",
    "model:proximal": "kinetostatic model's inverse at the half-contact onset",
    "model:distal": "kinetostatic model's inverse at the full-contact onset",
}


def _mm(value: float | None) -> float | None:
    return None if value is None else value / MM


def _result_rows(s: Mapping[str, Any]) -> tuple[tuple[str, ...], ...]:
    """Quantity | value +- 1 sigma | unit | how: what the gripper held."""
    rows = [(cell("contact"), cell("detected" if s["contact_detected"] else "not detected"), cell("-"),
             cell(s["pose_method"] + " pose method"))]
    d = s["object_diameter_m"]
    rows.append((cell("object diameter"),
                 cell(value=_mm(d), sigma=_mm(s["object_diameter_uncertainty_m"])) if d is not None
                 else cell("none" if s["contact_detected"] else "no contact"),
                 cell("mm"), cell(_METHOD_WORDS.get(s["object_diameter_method"] or "", s["object_diameter_method"] or "-"))))
    forces = s["contact_forces_n"]
    for phalanx in ("proximal", "distal"):
        rows.append((cell(f"{phalanx} contact force at the end of clamping"),
                     cell(value=forces[phalanx], sigma=forces[f"{phalanx}_sigma"]) if forces else cell("-"),
                     cell("N"), cell(f"the {forces['finger']} finger, kinetostatic model" if forces else
                                     "needs a diameter and the design")))
    for pose, k in s["drive_stiffness_n_per_m"].items():
        rows.append((cell(f"drive stiffness, {pose.replace('_', ' ')}"), cell(value=k) if k is not None else cell("-"),
                     cell("N/m"), cell(f"median of the local regression over {s['interval_m'] / MM:g} mm intervals")))
    return tuple(rows)


def _onset_rows(s: Mapping[str, Any]) -> tuple[tuple[str, ...], ...]:
    return tuple((cell(o["pose"].replace("_", " ")), cell(o["path"]), cell(value=o["x_act_m"] / MM, sigma=o["uncertainty_m"] / MM),
                  cell(value=o["t_s"]), cell(value=float(o["passes"])), cell(value=o["spread_m"] / MM))
                 for o in s["contact_onsets"])


def _mm_or_none(value: float | None) -> float | None:
    # summaries written before a field existed lack it: the cell then shows the value alone
    return None if value is None else value / MM


def _region_rows(s: Mapping[str, Any]) -> tuple[tuple[str, ...], ...]:
    return tuple((cell("I" if r["pose"] == "half_contact" else "II"), cell(r["path"]), cell(value=r["x_start_m"] / MM),
                  cell(value=r["x_end_m"] / MM, sigma=r["x_end_uncertainty_m"] / MM),
                  cell(value=r["width_m"] / MM, sigma=_mm_or_none(r.get("width_uncertainty_m"))))
                 for r in s["transition_regions"])


def _analysis_sections(s: Mapping[str, Any], key: str, title: str, figures: Sequence[EmbeddedFigure]) -> list[Section]:
    """The sections of one analysis (one log, or one grasp of a session)."""
    sections = [Section(f"{key}-result", title, "what the gripper held, each value +- its 1-sigma",
                        tables=(Table(f"{key}-result", ("quantity", "value", "unit", "how"), _result_rows(s)),))]
    if s["contact_onsets"]:
        sections.append(Section(
            f"{key}-onsets", "contact onsets and transition regions" if not title.startswith("grasp") else
            f"{title}: contact onsets", "slider position X at each onset (Table 5's transition regions below)",
            tables=(Table(f"{key}-onsets", ("pose", "path", "X [mm]", "t [s]", "passes", "spread [mm]"), _onset_rows(s)),)
            + ((Table(f"{key}-regions", ("region", "path", "from X [mm]", "to X [mm]", "width [mm]"), _region_rows(s)),)
               if s["transition_regions"] else ())))
    notes = tuple(s["notes"]) or ("none",)
    sections.append(Section(f"{key}-notes", "notes" if not title.startswith("grasp") else f"{title}: notes",
                            "why a figure is missing or less certain, in words", paragraphs=notes))
    if figures:
        sections.append(Section(f"{key}-figure", "figure" if not title.startswith("grasp") else f"{title}: figure",
                                "F\u0302 against X with the detected poses; the drive stiffness; the contact forces",
                                figures=tuple(figures)))
    return sections


def _inputs_section(provenance: Mapping[str, Any]) -> Section:
    rows = tuple((cell(k), cell(str(v))) for k, v in provenance.items())
    return Section("inputs", "inputs", "where every number on this page came from",
                   tables=(Table("inputs", ("input", "value"), rows),))


def analysis_report(summary: Mapping[str, Any], *, title: str, figure: EmbeddedFigure | None,
                    provenance: Mapping[str, Any]) -> str:
    """The HTML page of one log's analysis.

    Parameters
    ----------
    summary : mapping
        ``analyze --json``'s object (:func:`sensgrip.cli.estimate_cmd.analysis_summary`), SI.
    title : str
        Page title (the log's name).
    figure : EmbeddedFigure or None
        The analysis page (:func:`sensgrip.plots.estimation.plot_analysis`).
    provenance : mapping
        Input name -> value (the log and its SHA-256, the calibration, the design, the options).
    """
    sections = _analysis_sections(summary, "log", "result", [figure] if figure is not None else [])
    intro = [f"{summary['n_samples']} samples analysed from coil current and slider position alone."]
    return render_page(title, intro, [*sections, _inputs_section(provenance)],
                       footer=f"sensgrip {provenance.get('sensgrip', '')}")


def session_report(summary: Mapping[str, Any], *, title: str, overview: EmbeddedFigure | None,
                   grasp_figures: Mapping[int, EmbeddedFigure], provenance: Mapping[str, Any]) -> str:
    """The HTML page of a session log analysed grasp by grasp (``analyze --per-grasp``).

    Parameters
    ----------
    summary : mapping
        ``analyze --per-grasp --json``'s object (:func:`sensgrip.cli.estimate_cmd.session_summary`), SI.
    title : str
        Page title.
    overview : EmbeddedFigure or None
        The session's figure (:func:`sensgrip.plots.estimation.plot_session`).
    grasp_figures : mapping
        Grasp number -> its analysis page (up to :data:`MAX_GRASP_FIGURES` of them).
    provenance : mapping
        As :func:`analysis_report`.
    """
    rows = []
    for g in summary["grasps"]:
        forces = g.get("contact_forces_n")
        d = g.get("object_diameter_m")
        rows.append((cell(value=float(g["grasp"])), cell(value=g["t_start_s"]), cell(value=g["t_stop_s"]),
                     cell(value=_mm(d), sigma=_mm(g.get("object_diameter_uncertainty_m"))) if d is not None
                     else cell(g["error"] or ("no contact" if not g.get("contact_detected") else "none")),
                     cell(g.get("object_diameter_method") or "-"),
                     cell(value=forces["proximal"], sigma=forces["proximal_sigma"]) if forces else cell("-"),
                     cell(value=forces["distal"], sigma=forces["distal_sigma"]) if forces else cell("-"),
                     cell(value=float(len(g.get("notes", ())))) if g["error"] is None else cell("-")))
    overview_section = Section(
        "session", f"{summary['n_grasps']} grasp(s)", "each grasp analysed on its own samples (analyze --per-grasp)",
        paragraphs=tuple(summary["session_notes"]),
        figures=(overview,) if overview is not None else (),
        tables=(Table("session", ("grasp", "from t [s]", "to t [s]", "diameter [mm]", "method", "proximal [N]",
                                  "distal [N]", "notes"), tuple(rows)),))
    sections = [overview_section]
    for g in summary["grasps"]:
        key, name = f"grasp-{g['grasp']}", f"grasp {g['grasp']}"
        if g["error"] is not None:
            sections.append(Section(key, name, "not analysed", paragraphs=(g["error"],)))
            continue
        fig = grasp_figures.get(g["grasp"])
        sections += _analysis_sections(g, key, name, [fig] if fig is not None else [])
    return render_page(title, [f"A session log cut into {summary['n_grasps']} grasp(s), each analysed from coil "
                               "current and slider position alone."],
                       [*sections, _inputs_section(provenance)], footer=f"sensgrip {provenance.get('sensgrip', '')}")
