"""Where the thesis disagrees with its own formulas: the notes of the static design check.

Each builder reads computed results (:mod:`sensgrip.report.design_results`) and returns
:class:`~sensgrip.report.design_results.Note` s naming the table or section, the value as
published and the correct value.  A value "agrees" within
:data:`~sensgrip.report.design_results.AGREEMENT_RTOL`; beyond it the note says by how much, and
whether the printed value is a slipped decimal or unit (a power of ten) or a Young's modulus
quoted as a strength.
"""

from __future__ import annotations

import math

from sensgrip.design.model import GripperDesign
from sensgrip.design.stage import FlexureStage
from sensgrip.report.design_results import (
    AGREEMENT_RTOL,
    GuideCheck,
    HingeCheck,
    Note,
    Table9Row,
    WireCheck,
    relative_error,
)
from sensgrip.units import DEG, GPA, MM, MPA, N_PER_MM

__all__ = ["guide_notes", "hinge_notes", "table9_notes", "wire_notes"]


def _decade(value: float, reference: float, rtol: float = AGREEMENT_RTOL) -> int:
    """k != 0 when ``value`` is ``reference * 10**k`` within ``rtol`` (a slipped decimal or unit), else 0."""
    ratio = value / reference
    if ratio <= 0:
        return 0
    k = round(math.log10(ratio))
    return k if k != 0 and abs(ratio / 10.0**k - 1.0) <= rtol else 0


def _is_modulus(strength: float, youngs_modulus: float, rtol: float = AGREEMENT_RTOL) -> bool:
    """True when a quoted strength equals E, or E in GPa read as MPa (ratio 1 or 1e-3)."""
    ratio = strength / youngs_modulus
    return any(abs(ratio / scale - 1.0) <= rtol for scale in (1.0, MPA / GPA))


def _mpa(value: float) -> str:
    return f"{value / MPA:.5g} MPa"


def _deg(value: float) -> str:
    return f"{value / DEG:.3g} deg"


def hinge_notes(design: GripperDesign, hinges: tuple[HingeCheck, ...]) -> tuple[Note, ...]:
    notes = []
    for h in hinges:
        if h.stiffness_error is not None and abs(h.stiffness_error) > AGREEMENT_RTOL:
            notes.append(Note(
                source=h.source or f"design {design.name!r}", quantity=f"{h.name} stiffness",
                published=h.published_stiffness, correct=h.stiffness, unit="N m/rad",
                text=(f"{h.name}: published K = {h.published_stiffness:.4g} N m/rad, eq 14 gives "
                      f"{h.stiffness:.4g} N m/rad ({h.stiffness_error:+.1%})")))
    failed = [h for h in hinges if h.ok is False]
    if failed:
        worst = max(failed, key=lambda h: h.stress)
        tightest = min(failed, key=lambda h: h.rotation_limit)
        notes.append(Note(
            source="6.4.1", quantity="hinge bending stress", published=None, correct=worst.stress, unit="Pa",
            text=(f"the thesis states the hinges endure +/-{_deg(worst.rotation)} below the yield strength; in design "
                  f"{design.name!r} hinges {', '.join(h.name for h in failed)} reach up to {_mpa(worst.stress)} "
                  f"({worst.name}) against {_mpa(worst.yield_strength)} ({design.material.name}): they do not "
                  f"endure +/-{_deg(worst.rotation)}; {tightest.name} yields at +/-{_deg(tightest.rotation_limit)}")))
    return tuple(notes)


def table9_notes(rows: tuple[Table9Row, ...]) -> tuple[Note, ...]:
    notes = []
    for row in rows:
        col, h, mat = row.published, row.hinge, row.material
        where = f"Table 9 ({col.label})"
        if abs(h.stiffness_error) > AGREEMENT_RTOL:
            k = _decade(h.stiffness, col.stiffness)
            slip = f": Table 9 is 10^{k} off" if k else ""
            notes.append(Note(where, "stiffness", col.stiffness, h.stiffness, "N m/rad",
                              f"K published {col.stiffness:.4g} N m/rad, eq 14 gives {h.stiffness:.4g} N m/rad{slip}"))
        if abs(row.stress_error) > AGREEMENT_RTOL:
            k = _decade(h.stress, col.stress)
            slip = f": Table 9 is {10**k:g}x too {'low' if k > 0 else 'high'}" if k else ""
            notes.append(Note(where, "bending stress", col.stress, h.stress, "Pa",
                              f"bending stress at psi = {_deg(col.rotation)} published {col.stress / MPA:.4g} N/mm^2, "
                              f"eq 15 gives {_mpa(h.stress)} (E {mat.youngs_modulus / GPA:.4g} GPa, "
                              f"t {col.thickness / MM:.3g} mm, L {col.length / MM:.3g} mm){slip}"))
        if _is_modulus(col.quoted_yield_strength, mat.youngs_modulus):
            notes.append(Note("6.4.1", f"yield strength ({col.label})", col.quoted_yield_strength,
                              mat.yield_strength, "Pa",
                              f"the quoted yield strength {_mpa(col.quoted_yield_strength)} of {mat.name} is its "
                              f"E = {mat.youngs_modulus / GPA:.4g} GPa read as a strength; the yield strength "
                              f"used here is {_mpa(mat.yield_strength)} ({mat.source})"))
        if not h.ok:
            quoted = ""
            if h.stress > col.quoted_yield_strength:
                quoted = f" (and even the quoted {_mpa(col.quoted_yield_strength)})"
            notes.append(Note("6.4.1", f"bending stress vs yield ({col.label})", None, h.stress, "Pa",
                              f"'in both cases the bending stress is below the maximum yield strength' does not hold "
                              f"for {col.label}: {_mpa(h.stress)} at +/-{_deg(col.rotation)} exceeds the "
                              f"{_mpa(mat.yield_strength)} yield strength of {mat.name}{quoted}, so the {col.label} "
                              f"hinges do not endure +/-{_deg(col.rotation)} in that material; this one yields at "
                              f"+/-{_deg(h.rotation_limit)} (+/-{_deg(col.rotation)} needs a stronger, e.g. "
                              "spring-hard, grade)"))
    return tuple(notes)


def wire_notes(w: WireCheck, stage: FlexureStage) -> tuple[Note, ...]:
    notes = []
    mat = stage.wire.material
    if w.published_axial_stiffness is not None and \
            abs(relative_error(w.axial_stiffness, w.published_axial_stiffness)) > AGREEMENT_RTOL:
        k = _decade(w.axial_stiffness, w.published_axial_stiffness)
        if k == 3:
            why = (f" = {w.axial_stiffness / N_PER_MM:.5g} N/mm: the number is right, the unit 'N/m' "
                   "must be N/mm")
        elif k:
            why = f": the printed value is 10^{k} off"
        else:
            why = ""
        notes.append(Note("Table 7", "wire axial stiffness C_x", w.published_axial_stiffness, w.axial_stiffness,
                          "N/m", f"C_x printed as {w.published_axial_stiffness:.5g} N/m, eq 8 gives "
                                 f"{w.axial_stiffness:.5g} N/m{why}"))
    if w.published_buckling_load is not None and \
            abs(relative_error(w.buckling_load, w.published_buckling_load)) > AGREEMENT_RTOL:
        notes.append(Note("Table 7", "wire buckling load F_b", w.published_buckling_load, w.buckling_load, "N",
                          f"F_b published {w.published_buckling_load:.4g} N, eq 9 gives {w.buckling_load:.4g} N"))
    if not w.buckling_ok:
        notes.append(Note("5.5.3", "wire buckling requirement", None, w.buckling_load, "N",
                          f"buckling load {w.buckling_load:.4g} N is below the required "
                          f"{w.required_buckling_load:.4g} N (5x the largest actuator force)"))
    if w.published_bending_stress is not None and \
            abs(relative_error(w.bending_stress, w.published_bending_stress)) > AGREEMENT_RTOL:
        notes.append(Note("5.5.3", "wire bending stress", w.published_bending_stress, w.bending_stress, "Pa",
                          f"bending stress at {w.lateral_offset / MM:.3g} mm published "
                          f"{_mpa(w.published_bending_stress)}, "
                          f"the clamped-guided wire gives {_mpa(w.bending_stress)}"))
    if w.published_yield_strength is not None and _is_modulus(w.published_yield_strength, w.youngs_modulus):
        notes.append(Note("5.5.3", "wire yield strength", w.published_yield_strength, w.yield_strength, "Pa",
                          f"'well below the yield strength of {w.published_yield_strength / MPA:.6g} MPa': that is "
                          f"E = {w.youngs_modulus / MPA:.6g} MPa, not a yield strength; the yield strength used here "
                          f"is {_mpa(w.yield_strength)} ({mat.source})"))
    if not w.stress_ok:
        notes.append(Note("5.5.3", "wire bending stress vs yield", None, w.bending_stress, "Pa",
                          f"the wire's {_mpa(w.bending_stress)} at the {w.lateral_offset / MM:.3g} mm offset "
                          f"({_mpa(w.stress_at_guide_shortening)} at the guide's actual "
                          f"{w.guide_shortening / MM:.4g} mm) exceeds the {_mpa(w.yield_strength)} of {mat.name}: "
                          "it is not 'well below the yield strength'; the wire must be spring-hard "
                          "(e.g. EN 10270-3 spring wire) or longer/thinner"))
    return tuple(notes)


def guide_notes(g: GuideCheck) -> tuple[Note, ...]:
    notes = [Note("5.5.1 eq 2", "unit of the second moment", None, g.second_moment, "m^4",
                  f"the text gives I in [mm^3]; a second moment of area is in mm^4 (here I = "
                  f"{g.second_moment / MM**4:.4g} mm^4 per leaf, eq 3)")]
    if abs(g.stiffness_error) > AGREEMENT_RTOL:
        notes.append(Note("5.5.5", "guide stiffness", g.measured_stiffness, g.stiffness, "N/m",
                          f"eqs 2-3 with the stage geometry give {g.stiffness / N_PER_MM:.4g} N/mm, the measured "
                          f"K is {g.measured_stiffness / N_PER_MM:.4g} N/mm ({g.stiffness_error:+.1%})"))
    if not g.shortening_ok:
        notes.append(Note("5.5.1 eq 1", "guide shortening", g.max_shortening, g.shortening, "m",
                          f"shortening {g.shortening / MM:.4g} mm at {g.stroke / MM:.3g} mm exceeds the "
                          f"{g.max_shortening / MM:.3g} mm allowance; leaves need l >= {g.min_length / MM:.4g} mm"))
    if not g.leaf_ok:
        notes.append(Note("5.5.1", "guide leaf stress", None, g.leaf_stress, "Pa",
                          f"the guide leaves reach {_mpa(g.leaf_stress)} at {g.stroke / MM:.3g} mm, above the "
                          f"{_mpa(g.yield_strength)} yield strength"))
    return tuple(notes)
