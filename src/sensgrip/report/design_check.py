"""Static design check of a gripper and its flexure stage, against the thesis tables.

Pure functions compute frozen result types (:mod:`sensgrip.report.design_results`); the notes on
the thesis's discrepancies are built in :mod:`sensgrip.report.design_notes` and rendering (text
tables, JSON) lives in :mod:`sensgrip.report.design_render`.  Every formula comes from
:mod:`sensgrip.flexures`.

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
from pathlib import Path
from typing import Sequence

from sensgrip.design.loader import load_design
from sensgrip.design.model import CrossFlexure, GripperDesign, Hinge, Material
from sensgrip.design.stage import FlexureStage, ParallelGuide, load_stage
from sensgrip.errors import DesignError, InputError
from sensgrip.flexures import (
    cross_flexure_bending_stress,
    cross_flexure_stiffness,
    guide_length_for_shortening,
    leaf_second_moment,
    parallel_guide_shortening,
    parallel_guide_stiffness,
    wire_axial_stiffness,
    wire_bending_stress,
    wire_buckling_load,
)
from sensgrip.report.design_notes import guide_notes, hinge_notes, table9_notes, wire_notes
from sensgrip.report.design_results import (
    AGREEMENT_RTOL,
    DesignCheck,
    GuideCheck,
    HingeCheck,
    Note,
    PublishedCrossFlexure,
    Table9Row,
    WireCheck,
    relative_error,
)
from sensgrip.units import MM, MPA
from sensgrip.validation import require_finite

# the result types are re-exported: callers import the whole check from this module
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


#: Thesis Table 9 (h "width" 10 mm, L 13 mm, psi = pi/6) with the yield strengths quoted in 6.4.1.
TABLE9: tuple[PublishedCrossFlexure, PublishedCrossFlexure] = (
    PublishedCrossFlexure("Nylon", 10.0 * MM, 13.0 * MM, 0.75 * MM, math.pi / 6.0, 0.0406, 22.65 * MPA,
                          45.0 * MPA, "Table 9 Nylon column; yield 6.4.1 [13]"),
    PublishedCrossFlexure("steel", 10.0 * MM, 13.0 * MM, 0.2 * MM, math.pi / 6.0, 0.1, 78.54 * MPA,
                          195.0 * MPA, "Table 9 steel column; yield 6.4.1 [14]"),
)


#: why the check refuses a design without ``[material]`` (the loader accepts one whose hinges all
#: give their stiffness directly)
_NEEDS_MATERIAL = ("the design check needs its [material]: the hinge stress figures and notes compare with its "
                   "yield strength, and the design file gives no [material]")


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
    rotation = require_finite("check_hinge", "rotation", rotation, "rad")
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
    if design.material is None:
        raise DesignError(f"design {design.name!r}: {_NEEDS_MATERIAL}")
    hinges = tuple(check_hinge(h, design.material, rotation) for h in design.hinges)
    table9 = reproduce_table9(table9_materials)
    wire = check_wire(stage)
    guide = check_guide(stage.guide)
    notes = (hinge_notes(design, hinges) + table9_notes(table9) + wire_notes(wire, stage)
             + guide_notes(guide))
    return DesignCheck(design=design.name, description=design.description, material=design.material,
                       stage=stage.name, rotation=abs(rotation), hinges=hinges, table9=table9, wire=wire,
                       guide=guide, notes=notes)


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
    if gripper.material is None:
        raise DesignError(f"{design}: design {gripper.name!r}: {_NEEDS_MATERIAL}")
    flexure_stage = load_stage(stage)
    table9_materials = (load_design("nylon").material, load_design("steel").material)
    return check_design(gripper, flexure_stage, table9_materials, rotation)
