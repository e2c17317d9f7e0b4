"""Static design check of a gripper and its flexure stage, against the thesis tables.

Pure functions compute frozen result types; rendering (text table, JSON) lives in
:mod:`sensgrip.cli.design_cmd`.  Every formula comes from :mod:`sensgrip.flexures`.

What is checked
---------------
* every hinge of a :class:`~sensgrip.design.model.GripperDesign`: stiffness (ch. 6 eq 14) against
  the published value (Table 3) and bending stress at the +/-30 deg the hinges must endure (eq 15,
  6.4.1) against the yield strength;
* Table 9 (one Nylon and one steel hinge, h 10 mm, L 13 mm, t 0.75 / 0.2 mm) reproduced;
* Table 7 and 5.5.3 (the wire flexure, eqs 8-9 and the bending stress at the shortening) reproduced;
* the parallel guide of the stage (5.5.1 eqs 1-3) against the measured stiffness (5.5.5) and the
  shortening allowance.

Each discrepancy with the thesis becomes a :class:`Note` naming the table or section, the value as
published and the correct value.  A failing check is a result, not an error: nothing here raises
because a hinge is overstressed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from sensgrip.design.loader import load_design
from sensgrip.design.model import CrossFlexure, GripperDesign, Hinge, Material
from sensgrip.design.stage import FlexureStage, ParallelGuide, load_stage
from sensgrip.errors import InputError
from sensgrip.flexures import (
    cross_flexure_bending_stress,
    cross_flexure_stiffness,
    guide_length_for_shortening,
    leaf_second_moment,
    parallel_guide_shortening,
    parallel_guide_stiffness,
    wire_axial_stiffness,
    wire_buckling_load,
    wire_bending_stress,
)
from sensgrip.units import DEG, GPA, MM, MPA, N_PER_MM

__all__ = [
    "AGREEMENT_RTOL",
    "HINGE_ROTATION",
    "TABLE9",
    "DesignCheck",
    "GuideCheck",
    "HingeCheck",
    "Note",
    "PublishedCrossFlexure",
    "Table9Row",
    "WireCheck",
    "check_design",
    "check_guide",
    "check_hinge",
    "check_wire",
    "relative_error",
    "reproduce_table9",
    "run_design_check",
]

#: Rotation the hinges must endure [rad]: 6.4.1 "endure the minimal deflection of approximate
#: +/- 30 degree", and Table 9 evaluates eq 15 at psi = pi/6.
HINGE_ROTATION = math.pi / 6.0

#: Relative difference below which a computed value "agrees" with a published one [-].  The thesis
#: prints 3-4 significant digits (Tables 3, 7, 9) and the Nylon E is back-calculated from one
#: rounded K (0.0406), so rounding alone moves values by up to ~0.3 %; 1 % separates rounding
#: from a real discrepancy.
AGREEMENT_RTOL = 0.01


# ------------------------------------------------------------------------------------ reference data

@dataclass(frozen=True, slots=True)
class PublishedCrossFlexure:
    """One column of thesis Table 9 ("Properties of triple cross flexure"), in SI, as printed.

    Parameters
    ----------
    label : str
        Column name.
    height, length, thickness : float
        h, L, t [m].
    rotation : float
        psi at which the stress is given [rad].
    stiffness : float
        Published K_rz [N m/rad].
    stress : float
        Published bending stress [Pa].
    quoted_yield_strength : float
        Yield strength the text (6.4.1) compares the stress with [Pa].
    source : str
        Where the numbers are printed.
    """

    label: str
    height: float
    length: float
    thickness: float
    rotation: float
    stiffness: float
    stress: float
    quoted_yield_strength: float
    source: str


#: Thesis Table 9 (h "width" 10 mm, L 13 mm, psi = pi/6) with the yield strengths quoted in 6.4.1.
TABLE9: tuple[PublishedCrossFlexure, PublishedCrossFlexure] = (
    PublishedCrossFlexure("Nylon", 10.0 * MM, 13.0 * MM, 0.75 * MM, math.pi / 6.0, 0.0406, 22.65 * MPA,
                          45.0 * MPA, "Table 9 Nylon column; yield 6.4.1 [13]"),
    PublishedCrossFlexure("steel", 10.0 * MM, 13.0 * MM, 0.2 * MM, math.pi / 6.0, 0.1, 78.54 * MPA,
                          195.0 * MPA, "Table 9 steel column; yield 6.4.1 [14]"),
)


# ------------------------------------------------------------------------------------ result types

@dataclass(frozen=True, slots=True)
class Note:
    """A discrepancy with the thesis (or a failed requirement the thesis claims is met).

    Parameters
    ----------
    source : str
        Table or section of the thesis, e.g. ``"Table 9 (steel)"``.
    quantity : str
        What the note is about.
    published : float or None
        The value as the thesis prints it, in SI (of the unit the thesis claims) [``unit``].
    correct : float or None
        The correct value [``unit``].
    unit : str
        SI unit of ``published`` and ``correct``.
    text : str
        The full explanation.
    """

    source: str
    quantity: str
    published: float | None
    correct: float | None
    unit: str
    text: str

    def __str__(self) -> str:
        return f"{self.source}: {self.text}"


@dataclass(frozen=True, slots=True)
class HingeCheck:
    """Stiffness and stress check of one flexure hinge.

    Geometry and stress are None for a hinge given by a direct stiffness (no leaf geometry).

    Parameters
    ----------
    name : str
        Hinge name.
    length, height, thickness : float or None
        Leaf length L, height h, thickness t [m].
    stiffness : float
        Rotational stiffness, eq 14 (or the direct value) [N m/rad].
    published_stiffness : float or None
        Published stiffness [N m/rad].
    stiffness_error : float or None
        ``stiffness / published_stiffness - 1`` [-].
    rotation : float
        Rotation the stress is evaluated at [rad].
    stress : float or None
        Leaf bending stress at ``rotation``, eq 15 [Pa].
    yield_strength : float
        Yield strength of the leaf material [Pa].
    utilisation : float or None
        ``stress / yield_strength`` [-].
    rotation_limit : float or None
        Rotation at which the stress reaches the yield strength [rad].
    ok : bool or None
        ``utilisation <= 1``; None when the stress is unknown.
    source : str
        Where the hinge data come from.
    """

    name: str
    length: float | None
    height: float | None
    thickness: float | None
    stiffness: float
    published_stiffness: float | None
    stiffness_error: float | None
    rotation: float
    stress: float | None
    yield_strength: float
    utilisation: float | None
    rotation_limit: float | None
    ok: bool | None
    source: str = ""


@dataclass(frozen=True, slots=True)
class Table9Row:
    """One column of Table 9 recomputed.

    Parameters
    ----------
    published : PublishedCrossFlexure
        The column as printed.
    material : Material
        Material used for the computation (E and the yield strength compared with).
    hinge : HingeCheck
        The computed stiffness and stress.
    stress_error : float
        ``hinge.stress / published.stress - 1`` [-].
    """

    published: PublishedCrossFlexure
    material: Material
    hinge: HingeCheck
    stress_error: float


@dataclass(frozen=True, slots=True)
class WireCheck:
    """Wire flexure check (5.5.3, eqs 8-9, Table 7).

    Parameters
    ----------
    diameter, length : float
        d and l [m].
    youngs_modulus : float
        E [Pa].
    axial_stiffness : float
        Eq 8 [N/m].
    published_axial_stiffness : float or None
        Table 7 value, in the unit Table 7 prints (N/m) [N/m].
    buckling_load : float
        Eq 9 [N].
    published_buckling_load : float or None
        Table 7 value [N].
    required_buckling_load : float
        Safety factor times the largest actuator force (5.5.3) [N].
    buckling_ok : bool
        ``buckling_load >= required_buckling_load``.
    lateral_offset : float
        Design lateral offset (the guide's shortening allowance) [m].
    bending_stress : float
        Stress at ``lateral_offset`` [Pa].
    published_bending_stress : float or None
        5.5.3 value [Pa].
    guide_shortening : float
        Shortening of the stage's guide at its stroke, magnitude [m].
    stress_at_guide_shortening : float
        Stress at ``guide_shortening`` [Pa].
    yield_strength : float
        Yield strength of the wire material [Pa].
    published_yield_strength : float or None
        The "yield strength" 5.5.3 compares with, as printed [Pa].
    utilisation : float
        Larger of the two stresses over the yield strength [-].
    stress_ok : bool
        ``utilisation <= 1``.
    """

    diameter: float
    length: float
    youngs_modulus: float
    axial_stiffness: float
    published_axial_stiffness: float | None
    buckling_load: float
    published_buckling_load: float | None
    required_buckling_load: float
    buckling_ok: bool
    lateral_offset: float
    bending_stress: float
    published_bending_stress: float | None
    guide_shortening: float
    stress_at_guide_shortening: float
    yield_strength: float
    published_yield_strength: float | None
    utilisation: float
    stress_ok: bool


@dataclass(frozen=True, slots=True)
class GuideCheck:
    """Parallel-guide check (5.5.1 eqs 1-3 against 5.5.5).

    Parameters
    ----------
    n_leaves : int
        Number of leaves.
    length, width, thickness : float
        l, b, t of one leaf [m].
    youngs_modulus : float
        E [Pa].
    second_moment : float
        I of one leaf, eq 3 [m^4].
    stiffness : float
        Drive stiffness, eq 2 [N/m].
    measured_stiffness : float
        Identified stiffness (5.5.5) [N/m].
    stiffness_error : float
        ``stiffness / measured_stiffness - 1`` [-].
    stroke : float
        Largest displacement from mid-stroke [m].
    shortening : float
        Shortening magnitude at the stroke, eq 1 [m].
    max_shortening : float
        Allowance [m].
    min_length : float
        Shortest leaf meeting the allowance at the stroke, eq 1 inverted [m].
    shortening_ok : bool
        ``shortening <= max_shortening``.
    leaf_stress : float
        Bending stress of a leaf (clamped-guided) at the stroke [Pa].
    yield_strength : float
        Yield strength of the leaf material [Pa].
    leaf_utilisation : float
        ``leaf_stress / yield_strength`` [-].
    leaf_ok : bool
        ``leaf_utilisation <= 1``.
    length_source, width_source : str
        How the leaf length and width were obtained.
    """

    n_leaves: int
    length: float
    width: float
    thickness: float
    youngs_modulus: float
    second_moment: float
    stiffness: float
    measured_stiffness: float
    stiffness_error: float
    stroke: float
    shortening: float
    max_shortening: float
    min_length: float
    shortening_ok: bool
    leaf_stress: float
    yield_strength: float
    leaf_utilisation: float
    leaf_ok: bool
    length_source: str
    width_source: str


@dataclass(frozen=True, slots=True)
class DesignCheck:
    """The complete static design check of a gripper design and its stage.

    Parameters
    ----------
    design : str
        Design name.
    description : str
        Design description.
    material : Material
        Hinge material.
    stage : str
        Stage name.
    rotation : float
        Rotation the hinge stresses are evaluated at [rad].
    hinges : tuple of HingeCheck
        One per hinge, in design order.
    table9 : tuple of Table9Row
        Table 9 reproduction (Nylon, steel).
    wire : WireCheck
        Wire flexure (Table 7).
    guide : GuideCheck
        Parallel guide.
    notes : tuple of Note
        Discrepancies with the thesis.
    """

    design: str
    description: str
    material: Material
    stage: str
    rotation: float
    hinges: tuple[HingeCheck, ...]
    table9: tuple[Table9Row, ...]
    wire: WireCheck
    guide: GuideCheck
    notes: tuple[Note, ...]

    @property
    def failed_hinges(self) -> tuple[str, ...]:
        """Names of the hinges whose stress exceeds the yield strength."""
        return tuple(h.name for h in self.hinges if h.ok is False)


# ------------------------------------------------------------------------------------ computations

def relative_error(value: float, reference: float) -> float:
    """``value / reference - 1`` [-]; ``reference`` must be non-zero and finite."""
    if not (math.isfinite(reference) and reference != 0.0):
        raise InputError(f"reference must be finite and non-zero, got {reference!r}")
    return value / reference - 1.0


def _cross_flexure_check(name: str, flexure: CrossFlexure, material: Material, rotation: float,
                         published_stiffness: float | None, source: str) -> HingeCheck:
    stiffness = cross_flexure_stiffness(material.youngs_modulus, flexure.height, flexure.thickness, flexure.length)
    stress = cross_flexure_bending_stress(rotation, material.youngs_modulus, flexure.thickness, flexure.length)
    utilisation = stress / material.yield_strength
    return HingeCheck(
        name=name, length=flexure.length, height=flexure.height, thickness=flexure.thickness,
        stiffness=stiffness, published_stiffness=published_stiffness,
        stiffness_error=None if published_stiffness is None else relative_error(stiffness, published_stiffness),
        rotation=abs(rotation), stress=stress, yield_strength=material.yield_strength, utilisation=utilisation,
        # eq 15 is linear in psi, so the stress reaches the yield strength at psi / utilisation
        rotation_limit=abs(rotation) / utilisation if utilisation > 0 else math.inf,
        ok=bool(utilisation <= 1.0), source=source,
    )


def check_hinge(hinge: Hinge, material: Material, rotation: float = HINGE_ROTATION) -> HingeCheck:
    """Check one hinge: eq 14 stiffness vs the published value, eq 15 stress at ``rotation`` vs yield.

    Parameters
    ----------
    hinge : Hinge
        The hinge; without leaf geometry only its direct stiffness is reported.
    material : Material
        Leaf material.
    rotation : float
        Hinge rotation the stress is evaluated at [rad] (default +/-30 deg, 6.4.1).

    Returns
    -------
    HingeCheck
    """
    if not math.isfinite(rotation):
        raise InputError(f"rotation must be finite [rad], got {rotation!r}")
    if hinge.flexure is not None:
        return _cross_flexure_check(hinge.name, hinge.flexure, material, rotation, hinge.published_stiffness,
                                    hinge.source)
    published = hinge.published_stiffness
    return HingeCheck(
        name=hinge.name, length=None, height=None, thickness=None, stiffness=hinge.stiffness,
        published_stiffness=published,
        stiffness_error=None if published is None else relative_error(hinge.stiffness, published),
        rotation=abs(rotation), stress=None, yield_strength=material.yield_strength, utilisation=None,
        rotation_limit=None, ok=None, source=hinge.source,
    )


def reproduce_table9(materials: Sequence[Material],
                     columns: Sequence[PublishedCrossFlexure] = TABLE9) -> tuple[Table9Row, ...]:
    """Recompute the columns of Table 9 with eqs 14-15.

    Parameters
    ----------
    materials : sequence of Material
        One material per column (Nylon, steel for :data:`TABLE9`).
    columns : sequence of PublishedCrossFlexure
        The published columns.

    Returns
    -------
    tuple of Table9Row
    """
    if len(materials) != len(columns):
        raise InputError(f"materials must give one material per Table 9 column ({len(columns)}), got {len(materials)}")
    rows = []
    for col, mat in zip(columns, materials):
        flexure = CrossFlexure(length=col.length, height=col.height, thickness=col.thickness)
        hinge = _cross_flexure_check(col.label, flexure, mat, col.rotation, col.stiffness, col.source)
        rows.append(Table9Row(published=col, material=mat, hinge=hinge,
                              stress_error=relative_error(hinge.stress, col.stress)))
    return tuple(rows)


def check_guide(guide: ParallelGuide) -> GuideCheck:
    """Check the parallel guide: eqs 2-3 stiffness vs the measured one, eq 1 shortening vs the allowance.

    The leaf stress at the stroke uses the clamped-guided beam stress of
    :func:`~sensgrip.flexures.wire_bending_stress`, ``3 E d delta / l^2``: it depends on
    the cross-section only through its depth d (``M (d/2) / I`` with ``M = 6 E I delta / l^2``), so
    with d = t it is the stress of a guide leaf in parallel bending.

    Parameters
    ----------
    guide : ParallelGuide

    Returns
    -------
    GuideCheck
    """
    e = guide.material.youngs_modulus
    second_moment = leaf_second_moment(guide.width, guide.thickness)
    stiffness = parallel_guide_stiffness(e, second_moment, guide.length, guide.n_leaves)
    shortening = abs(parallel_guide_shortening(guide.stroke, guide.length))
    leaf_stress = wire_bending_stress(e, guide.thickness, guide.length, guide.stroke)
    leaf_utilisation = leaf_stress / guide.material.yield_strength
    return GuideCheck(
        n_leaves=guide.n_leaves, length=guide.length, width=guide.width, thickness=guide.thickness,
        youngs_modulus=e, second_moment=second_moment, stiffness=stiffness,
        measured_stiffness=guide.measured_stiffness,
        stiffness_error=relative_error(stiffness, guide.measured_stiffness),
        stroke=guide.stroke, shortening=shortening, max_shortening=guide.max_shortening,
        min_length=guide_length_for_shortening(guide.stroke, guide.max_shortening),
        shortening_ok=bool(shortening <= guide.max_shortening),
        leaf_stress=leaf_stress, yield_strength=guide.material.yield_strength, leaf_utilisation=leaf_utilisation,
        leaf_ok=bool(leaf_utilisation <= 1.0), length_source=guide.length_source, width_source=guide.width_source,
    )


def check_wire(stage: FlexureStage) -> WireCheck:
    """Check the wire flexure: eqs 8-9 and the bending stress at the lateral offsets it absorbs.

    The stress is evaluated at the design offset (the guide's shortening allowance, which is how
    5.5.3 gets 438.8 MPa) and at the actual shortening of the stage's guide at its stroke.

    Parameters
    ----------
    stage : FlexureStage

    Returns
    -------
    WireCheck
    """
    w = stage.wire
    e = w.material.youngs_modulus
    buckling = wire_buckling_load(e, w.diameter, w.length)
    guide_shortening = abs(parallel_guide_shortening(stage.guide.stroke, stage.guide.length))
    stress = wire_bending_stress(e, w.diameter, w.length, w.lateral_offset)
    stress_actual = wire_bending_stress(e, w.diameter, w.length, guide_shortening)
    utilisation = max(stress, stress_actual) / w.material.yield_strength
    return WireCheck(
        diameter=w.diameter, length=w.length, youngs_modulus=e,
        axial_stiffness=wire_axial_stiffness(e, w.diameter, w.length),
        published_axial_stiffness=w.published_axial_stiffness,
        buckling_load=buckling, published_buckling_load=w.published_buckling_load,
        required_buckling_load=stage.required_buckling_load,
        buckling_ok=bool(buckling >= stage.required_buckling_load),
        lateral_offset=w.lateral_offset, bending_stress=stress, published_bending_stress=w.published_bending_stress,
        guide_shortening=guide_shortening, stress_at_guide_shortening=stress_actual,
        yield_strength=w.material.yield_strength, published_yield_strength=w.published_yield_strength,
        utilisation=utilisation, stress_ok=bool(utilisation <= 1.0),
    )


def check_design(design: GripperDesign, stage: FlexureStage, table9_materials: Sequence[Material],
                 rotation: float = HINGE_ROTATION) -> DesignCheck:
    """Run every check of a design and its stage and collect the notes.

    Parameters
    ----------
    design : GripperDesign
        The gripper design whose hinges are checked.
    stage : FlexureStage
        The flexure stage (guide and wire).
    table9_materials : sequence of Material
        Materials of the Table 9 columns (Nylon, steel), normally those of the design presets.
    rotation : float
        Rotation the hinge stresses are evaluated at [rad].

    Returns
    -------
    DesignCheck
    """
    hinges = tuple(check_hinge(h, design.material, rotation) for h in design.hinges)
    table9 = reproduce_table9(table9_materials)
    wire = check_wire(stage)
    guide = check_guide(stage.guide)
    notes = (_hinge_notes(design, hinges) + _table9_notes(table9) + _wire_notes(wire, stage)
             + _guide_notes(guide))
    return DesignCheck(design=design.name, description=design.description, material=design.material,
                       stage=stage.name, rotation=abs(rotation), hinges=hinges, table9=table9, wire=wire,
                       guide=guide, notes=notes)


# ------------------------------------------------------------------------------------ notes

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


def _hinge_notes(design: GripperDesign, hinges: tuple[HingeCheck, ...]) -> tuple[Note, ...]:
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


def _table9_notes(rows: tuple[Table9Row, ...]) -> tuple[Note, ...]:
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


def _wire_notes(w: WireCheck, stage: FlexureStage) -> tuple[Note, ...]:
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


def _guide_notes(g: GuideCheck) -> tuple[Note, ...]:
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


# ------------------------------------------------------------------------------------ wiring

def run_design_check(design: str | Path = "nylon", stage: str | Path = "stage",
                     rotation: float = HINGE_ROTATION) -> DesignCheck:
    """Load a design and a stage (preset names or paths) and check them.

    The only function of this module that reads files: the Table 9 columns use the materials of
    the ``nylon`` and ``steel`` presets.

    Parameters
    ----------
    design : str or Path
        Design preset name or file.
    stage : str or Path
        Stage preset name or file.
    rotation : float
        Rotation the hinge stresses are evaluated at [rad].

    Returns
    -------
    DesignCheck
    """
    gripper = load_design(design)
    flexure_stage = load_stage(stage)
    table9_materials = (load_design("nylon").material, load_design("steel").material)
    return check_design(gripper, flexure_stage, table9_materials, rotation)
