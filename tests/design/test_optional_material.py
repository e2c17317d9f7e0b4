"""``[material]`` is optional where nothing reads it (issue 8, section 3).

A design whose hinges all give their stiffness directly never needs the leaf material: the
sweep reads only stiffnesses.  Leaf geometry (eq 14 needs E) and the design check (its stress
figures need the yield strength) do need it, and say so naming the file.
"""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.design.model import CrossFlexure
from sensgrip.design.stage import load_stage
from sensgrip.errors import DesignError
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.sweep import GripperModel
from sensgrip.report.design_check import check_design, run_design_check
from sensgrip.units import MM

# the four-bar family's text (tests/fourbar_design.py), loaded by path: importlib mode, no sys.path
_spec = importlib.util.spec_from_file_location("fourbar_design", Path(__file__).parents[1] / "fourbar_design.py")
fourbar_design = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fourbar_design)

#: a four-bar finger (the family of tests/mechanics/test_mech_random_linkages.py), every hinge
#: with a direct stiffness and no [material]
FOURBAR = fourbar_design.fourbar_text("fourbar_no_material", dict.fromkeys(("H1", "H5", "D", "S"), 0.03))

#: the same design with leaf geometry on H1 instead of a direct stiffness
LEAFY = FOURBAR.replace('bodies = ["ground", "proximal"]\nstiffness_nm_per_rad = 0.03',
                        'bodies = ["ground", "proximal"]\nlength_mm = 13.0\nheight_mm = 10.0\nthickness_mm = 0.75')


def _write(tmp_path, text: str):
    path = tmp_path / "fourbar.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_design_without_material_loads_and_sweeps(tmp_path):
    """No hinge needs E: the file loads with material None and the sweep runs (it reads only
    stiffnesses), touching a disk it reaches."""
    design = load_design(_write(tmp_path, FOURBAR))
    assert design.material is None
    res = GripperModel(design).sweep(np.linspace(0.0, 8 * MM, 81), Disk(40 * MM))
    assert [e.contact for e in res.events if e.finger == "r" and e.kind == "touch"]  # it grasps


def test_leaf_geometry_without_material_is_refused_naming_the_file_and_hinge(tmp_path):
    path = _write(tmp_path, LEAFY)
    assert LEAFY != FOURBAR  # the fixture edit took
    with pytest.raises(DesignError, match=rf"{path.name}: hinges\[0\]\.height_mm: leaf geometry gives the stiffness "
                                          r"by eq 14 from the Young's modulus of \[material\], and the file has no "
                                          r"\[material\]"):
        load_design(path)


def test_design_check_needs_the_material_and_names_the_file(tmp_path):
    path = _write(tmp_path, FOURBAR)
    with pytest.raises(DesignError, match=rf"{path.name}: design 'fourbar_no_material': the design check needs its "
                                          r"\[material\]: the hinge stress figures"):
        run_design_check(path)
    design = load_design(path)
    nylon = load_design("nylon")
    with pytest.raises(DesignError, match=r"design 'fourbar_no_material': the design check needs its \[material\]"):
        check_design(design, load_stage("stage"), (nylon.material, nylon.material))


def test_a_design_object_with_leaf_geometry_needs_a_material():
    """The dataclass holds the rule too, not only the loader."""
    nylon = load_design("nylon")
    leafy = [h.name for h in nylon.hinges if isinstance(h.flexure, CrossFlexure)]
    assert leafy  # the preset has leaf geometry
    with pytest.raises(DesignError, match=rf"hinges \[{leafy[0]!r}.*have leaf geometry, whose stiffness \(eq 14\) "
                                          r"needs the Young's modulus of a \[material\]"):
        dataclasses.replace(nylon, material=None)
    with pytest.raises(DesignError, match=r"material must be a Material or None, got str"):
        dataclasses.replace(nylon, material="nylon")
