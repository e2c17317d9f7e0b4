"""Result types of the static design check (:mod:`sensgrip.report.design_check`).

Frozen records of what was computed, in SI; no computation beyond the relative error and no
rendering (text and JSON: :mod:`sensgrip.report.design_render`).  Shared by the check, which
fills them, the notes (:mod:`sensgrip.report.design_notes`), which read them, and the renderers.
"""

from __future__ import annotations

from dataclasses import dataclass

from sensgrip.design.model import Material
from sensgrip.errors import InputError
from sensgrip.validation import require_finite

__all__ = [
    "AGREEMENT_RTOL",
    "DesignCheck",
    "GuideCheck",
    "HingeCheck",
    "Note",
    "PublishedCrossFlexure",
    "Table9Row",
    "WireCheck",
    "relative_error",
]

#: Relative difference below which a computed value "agrees" with a published one [-].  The thesis
#: prints 3-4 significant digits (Tables 3, 7, 9) and the Nylon E is back-calculated from one
#: rounded K (0.0406), so rounding alone moves values by up to ~0.3 %; 1 % separates rounding
#: from a real discrepancy.
AGREEMENT_RTOL = 0.01


def relative_error(value: float, reference: float) -> float:
    """``value / reference - 1`` [-]; ``reference`` must be a finite, non-zero number."""
    ref = require_finite("relative_error", "reference", reference, "")
    if ref == 0.0:
        raise InputError(f"relative_error: reference must be non-zero (it divides), got {reference!r}")
    return value / ref - 1.0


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
