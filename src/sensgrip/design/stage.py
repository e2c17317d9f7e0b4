"""Static design of the flexure stage that drives the gripper slider (thesis ch. 5).

The stage is a parallel leaf-spring guide (5.5.1, eqs 1-3) carrying the voice-coil motor, and a
wire flexure (5.5.3, eqs 8-9) that couples it to the gripper slider while absorbing the guide's
shortening.  The types here are frozen and validate themselves; all values are SI.  Files hold
millimetres, GPa and MPa (``data/stage.toml`` documents every key and its source) and
:func:`load_stage` converts them.

The thesis gives neither the length nor the width of the guide leaves: the preset chooses the
length from eq 1 and back-calculates the width from the measured stiffness (5.5.5); the
``length_source`` / ``width_source`` fields say so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from sensgrip.design.loader import TomlReader as _Reader  # typed TOML access naming file and key
from sensgrip.design.loader import read_toml_source
from sensgrip.design.model import Material, require_positive
from sensgrip.errors import DesignError
from sensgrip.units import GPA, MM, MPA, N_PER_MM
from sensgrip.validation import require_integer

__all__ = [
    "FlexureStage",
    "ParallelGuide",
    "WireFlexure",
    "list_stage_presets",
    "load_stage",
    "parse_stage",
]


def _require_optional_positive(owner: str, name: str, value: float | None, unit: str) -> None:
    if value is not None:
        require_positive(owner, name, value, unit)


@dataclass(frozen=True, slots=True)
class ParallelGuide:
    """Parallel leaf-spring guide of the stage (5.5.1, eqs 1-3).

    Parameters
    ----------
    material : Material
        Leaf material.
    n_leaves : int
        Number of parallel leaves (the factor 2 of eq 2).
    length : float
        Free leaf length l [m].
    width : float
        Leaf width b [m].
    thickness : float
        Leaf thickness t (eq 3 calls it h) [m].
    stroke : float
        Largest drive displacement from mid-stroke, either way [m].
    max_shortening : float
        Admissible shortening magnitude at the stroke [m].
    coil_magnet_gap : float
        Radial free space between coil and magnet that the allowance protects [m].
    measured_stiffness : float
        Drive-direction stiffness identified on the built stage [N/m].
    length_source, width_source : str
        How the leaf length and width were obtained (the thesis gives neither).
    source : str
        Where the other numbers come from.
    """

    material: Material
    n_leaves: int
    length: float
    width: float
    thickness: float
    stroke: float
    max_shortening: float
    coil_magnet_gap: float
    measured_stiffness: float
    length_source: str = ""
    width_source: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        owner = "parallel guide"
        require_integer(owner, "n_leaves", self.n_leaves, low=1, error=DesignError)
        for name, unit in (("length", "m"), ("width", "m"), ("thickness", "m"), ("stroke", "m"),
                           ("max_shortening", "m"), ("coil_magnet_gap", "m"), ("measured_stiffness", "N/m")):
            require_positive(owner, name, getattr(self, name), unit)
        if self.max_shortening >= self.coil_magnet_gap:
            raise DesignError(
                f"{owner}: max_shortening {self.max_shortening / MM:.4g} mm must be smaller than the "
                f"coil_magnet_gap {self.coil_magnet_gap / MM:.4g} mm it protects"
            )


@dataclass(frozen=True, slots=True)
class WireFlexure:
    """Round wire flexure coupling the stage to the slider (5.5.3, eqs 8-9, Table 7).

    Parameters
    ----------
    material : Material
        Wire material.
    diameter : float
        Wire diameter d [m].
    length : float
        Free wire length l [m].
    lateral_offset : float
        Lateral end displacement the wire is designed to absorb (the guide shortening) [m].
    buckling_safety_factor : float
        Required buckling load as a multiple of the largest actuator force [-].
    published_axial_stiffness : float or None
        Axial stiffness as the source prints it, in the unit it prints [N/m].
    published_buckling_load : float or None
        Buckling load the source publishes [N].
    published_bending_stress : float or None
        Bending stress the source publishes at ``lateral_offset`` [Pa].
    published_yield_strength : float or None
        Yield strength the source compares that stress with, as printed [Pa].
    source : str
        Where the numbers come from.
    """

    material: Material
    diameter: float
    length: float
    lateral_offset: float
    buckling_safety_factor: float = 1.0
    published_axial_stiffness: float | None = None
    published_buckling_load: float | None = None
    published_bending_stress: float | None = None
    published_yield_strength: float | None = None
    source: str = ""

    def __post_init__(self) -> None:
        owner = "wire flexure"
        for name, unit in (("diameter", "m"), ("length", "m"), ("lateral_offset", "m"),
                           ("buckling_safety_factor", "-")):
            require_positive(owner, name, getattr(self, name), unit)
        for name, unit in (("published_axial_stiffness", "N/m"), ("published_buckling_load", "N"),
                           ("published_bending_stress", "Pa"), ("published_yield_strength", "Pa")):
            _require_optional_positive(owner, name, getattr(self, name), unit)


@dataclass(frozen=True, slots=True)
class FlexureStage:
    """The stage: parallel guide, wire coupling and actuator limit.

    Parameters
    ----------
    name : str
        Preset or file name.
    description : str
        One line.
    guide : ParallelGuide
        The parallel leaf-spring guide.
    wire : WireFlexure
        The wire flexure to the slider.
    max_actuator_force : float
        Largest force of the voice-coil motor [N].
    sources : dict of str to str
        Provenance notes.
    """

    name: str
    description: str
    guide: ParallelGuide
    wire: WireFlexure
    max_actuator_force: float
    sources: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        owner = f"stage {self.name!r}"
        require_positive(owner, "max_actuator_force", self.max_actuator_force, "N")
        if self.wire.lateral_offset < self.guide.max_shortening:
            raise DesignError(
                f"{owner}: wire lateral_offset {self.wire.lateral_offset / MM:.4g} mm is smaller than the guide's "
                f"max_shortening {self.guide.max_shortening / MM:.4g} mm; the wire must absorb the full shortening"
            )

    @property
    def required_buckling_load(self) -> float:
        """Buckling load the wire must exceed: safety factor times the largest actuator force [N]."""
        return self.wire.buckling_safety_factor * self.max_actuator_force


# --------------------------------------------------------------------------------------- loading

_TOP_KEYS = {"name", "description", "max_actuator_force_n", "guide", "wire", "sources"}
_GUIDE_KEYS = {"material", "n_leaves", "length_mm", "width_mm", "thickness_mm", "stroke_mm", "max_shortening_mm",
               "coil_magnet_gap_mm", "measured_stiffness_n_per_mm", "length_source", "width_source", "source"}
_WIRE_KEYS = {"material", "diameter_mm", "length_mm", "lateral_offset_mm", "buckling_safety_factor",
              "published_axial_stiffness_n_per_m", "published_buckling_load_n", "published_bending_stress_mpa",
              "published_yield_strength_mpa", "source"}
_MATERIAL_KEYS = {"name", "youngs_modulus_gpa", "yield_strength_mpa", "source"}


def list_stage_presets() -> list[str]:
    """Names of the shipped stage presets (``data/stage*.toml``)."""
    data = resources.files("sensgrip.design") / "data"
    return sorted(p.name[:-5] for p in data.iterdir() if p.name.endswith(".toml") and p.name.startswith("stage"))


def load_stage(name_or_path: str | Path = "stage") -> FlexureStage:
    """Load a stage preset by name or a stage file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A preset name (``"stage"``) or the path of a ``.toml`` stage file.

    Returns
    -------
    FlexureStage
        The validated stage, in SI units.

    Raises
    ------
    UnknownPresetError
        The name is neither a preset nor an existing file.
    DesignError
        The file is malformed or describes an impossible stage.
    """
    raw, origin = read_toml_source(name_or_path, kind="stage", presets=list_stage_presets())
    return parse_stage(raw, origin)


def parse_stage(raw: dict[str, Any], origin: str = "<stage>") -> FlexureStage:
    """Build a :class:`FlexureStage` from a parsed TOML document (see :func:`load_stage`)."""
    top = _Reader(origin, raw, "")
    top.only(_TOP_KEYS)

    g = _Reader(origin, _table(top, "guide"), "guide")
    g.only(_GUIDE_KEYS)
    n_leaves = g.get("n_leaves")
    if isinstance(n_leaves, bool) or not isinstance(n_leaves, int) or n_leaves < 1:
        raise g.fail("n_leaves", f"expected a positive integer, got {n_leaves!r}")
    try:
        guide = ParallelGuide(
            material=_material(_Reader(origin, _table(g, "material"), "guide.material")),
            n_leaves=n_leaves,
            length=g.number("length_mm") * MM,
            width=g.number("width_mm") * MM,
            thickness=g.number("thickness_mm") * MM,
            stroke=g.number("stroke_mm") * MM,
            max_shortening=g.number("max_shortening_mm") * MM,
            coil_magnet_gap=g.number("coil_magnet_gap_mm") * MM,
            measured_stiffness=g.number("measured_stiffness_n_per_mm") * N_PER_MM,
            length_source=g.text("length_source", ""),
            width_source=g.text("width_source", ""),
            source=g.text("source", ""),
        )
    except DesignError as exc:
        raise _in_file(origin, exc) from None

    w = _Reader(origin, _table(top, "wire"), "wire")
    w.only(_WIRE_KEYS)

    def optional(key: str, scale: float) -> float | None:
        return w.number(key) * scale if key in w.table else None

    try:
        wire = WireFlexure(
            material=_material(_Reader(origin, _table(w, "material"), "wire.material")),
            diameter=w.number("diameter_mm") * MM,
            length=w.number("length_mm") * MM,
            lateral_offset=w.number("lateral_offset_mm") * MM,
            buckling_safety_factor=w.number("buckling_safety_factor", 1.0),
            published_axial_stiffness=optional("published_axial_stiffness_n_per_m", 1.0),
            published_buckling_load=optional("published_buckling_load_n", 1.0),
            published_bending_stress=optional("published_bending_stress_mpa", MPA),
            published_yield_strength=optional("published_yield_strength_mpa", MPA),
            source=w.text("source", ""),
        )
    except DesignError as exc:
        raise _in_file(origin, exc) from None

    sources = raw.get("sources", {})
    if not isinstance(sources, dict):
        raise top.fail("sources", f"expected a table, got {type(sources).__name__}")
    try:
        return FlexureStage(
            name=top.text("name"),
            description=top.text("description", ""),
            guide=guide,
            wire=wire,
            max_actuator_force=top.number("max_actuator_force_n"),
            sources={str(k): str(v) for k, v in sources.items()},
        )
    except DesignError as exc:
        raise _in_file(origin, exc) from None


def _material(reader: _Reader) -> Material:
    reader.only(_MATERIAL_KEYS)
    return Material(
        name=reader.text("name"),
        youngs_modulus=reader.number("youngs_modulus_gpa") * GPA,
        yield_strength=reader.number("yield_strength_mpa") * MPA,
        source=reader.text("source", ""),
    )


def _in_file(origin: str, exc: DesignError) -> DesignError:
    """Prefix a validation error with the file it came from (reader errors already carry it)."""
    msg = str(exc)
    return exc if msg.startswith(f"{origin}:") else DesignError(f"{origin}: {msg}")


def _table(reader: _Reader, key: str) -> dict[str, Any]:
    v = reader.get(key)
    if not isinstance(v, dict):
        raise reader.fail(key, f"expected a table, got {type(v).__name__}")
    return v
