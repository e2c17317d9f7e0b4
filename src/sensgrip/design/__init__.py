"""sensgrip.design: frozen design parameter types, the TOML loader and the presets.

A design is data: ``load_design("nylon")`` reads ``data/nylon.toml`` (millimetres, every
number with its source) into a validated, SI :class:`GripperDesign`.  The static design check
of a design against the thesis tables is :mod:`sensgrip.report.design_check`.
"""

from __future__ import annotations

from sensgrip.design.loader import list_presets, load_design, parse_design
from sensgrip.design.model import (
    GROUND,
    SLIDER,
    ContactSegment,
    CrossFlexure,
    GripperDesign,
    Hinge,
    Material,
    Phalanx,
    Slider,
)
from sensgrip.design.stage import FlexureStage, ParallelGuide, WireFlexure, list_stage_presets, load_stage

__all__ = [
    "GROUND",
    "SLIDER",
    "ContactSegment",
    "CrossFlexure",
    "FlexureStage",
    "GripperDesign",
    "Hinge",
    "Material",
    "ParallelGuide",
    "Phalanx",
    "Slider",
    "WireFlexure",
    "list_presets",
    "list_stage_presets",
    "load_design",
    "load_stage",
    "parse_design",
]
