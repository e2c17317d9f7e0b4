"""Design and stage loaders: shipped presets load in SI; malformed files fail with messages that
name the key and the value.  Malformed files are small edits of the shipped preset text."""

from __future__ import annotations

import math
from importlib import resources

import pytest

from sensgrip.design.loader import list_presets, load_design
from sensgrip.design.stage import FlexureStage, list_stage_presets, load_stage
from sensgrip.errors import DesignError, UnknownPresetError
from sensgrip.units import GPA, MM, MPA, N_PER_MM


def _preset_text(name: str) -> str:
    return (resources.files("sensgrip.design") / "data" / f"{name}.toml").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def nylon_text() -> str:
    return _preset_text("nylon")


@pytest.fixture(scope="module")
def stage_text() -> str:
    return _preset_text("stage")


def _edit(text: str, old: str, new: str) -> str:
    assert old in text, f"fixture edit target {old!r} not in the preset text"
    return text.replace(old, new, 1)


def _write(tmp_path, text: str, name: str = "design.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------------------------ design presets

def test_presets_are_listed_without_the_stage():
    """Every listed preset loads as a design; the stage preset is not a design and is refused."""
    names = list_presets()
    assert {"nylon", "steel"} <= set(names) and "stage" not in names
    assert [load_design(name).name for name in names] == names
    with pytest.raises(UnknownPresetError, match="unknown design 'stage'"):
        load_design("stage")
    stages = list_stage_presets()
    assert "stage" in stages and not set(stages) & set(names)
    assert all(isinstance(load_stage(name), FlexureStage) for name in stages)


@pytest.mark.parametrize(("name", "e_gpa", "yield_mpa", "t_mm"), [("nylon", 1.5013, 45.0, 0.75),
                                                                  ("steel", 195.0, 250.0, 0.2)])
def test_design_presets_load_in_si(name, e_gpa, yield_mpa, t_mm):
    design = load_design(name)
    assert design.name == name
    assert design.material.youngs_modulus == pytest.approx(e_gpa * GPA, rel=1e-12)  # unit conversion only
    assert design.material.yield_strength == pytest.approx(yield_mpa * MPA, rel=1e-12)
    assert [h.name for h in design.hinges] == [f"H{i}" for i in range(1, 8)]
    assert all(h.flexure.thickness == pytest.approx(t_mm * MM, rel=1e-12) for h in design.hinges)
    assert design.palm_half_width == pytest.approx(32 * MM, rel=1e-12)  # Table 1 L0
    assert design.slider.stroke == pytest.approx(10 * MM, rel=1e-12)


def test_nylon_preset_stiffness_matches_table3():
    """The loader computes K from eq 14; Table 3 gives it to 3 significant digits."""
    for hinge in load_design("nylon").hinges:
        # 3 significant digits plus E back-calculated from row 1: 1 % (see test_flexures)
        assert hinge.stiffness == pytest.approx(hinge.published_stiffness, rel=0.01), hinge.name


def test_design_loads_from_a_path(tmp_path, nylon_text):
    design = load_design(_write(tmp_path, _edit(nylon_text, 'name = "nylon"', 'name = "copy"')))
    assert design.name == "copy"
    assert len(design.hinges) == 7


# ------------------------------------------------------------------------------------ malformed designs

def test_unknown_preset_names_it():
    with pytest.raises(UnknownPresetError, match=r"unknown design 'titanium'.*\['nylon', 'steel'\]"):
        load_design("titanium")


def test_missing_design_file_names_it(tmp_path):
    with pytest.raises(UnknownPresetError, match=r"design file '.*absent\.toml' does not exist"):
        load_design(tmp_path / "absent.toml")


def test_unknown_top_level_key(tmp_path, nylon_text):
    text = _edit(nylon_text, "palm_half_width_mm = 32.0", 'palm_half_width_mm = 32.0\ncolour = "red"')
    with pytest.raises(DesignError, match=r"top level: unknown key\(s\) \['colour'\]"):
        load_design(_write(tmp_path, text))


def test_unknown_hinge_key(tmp_path, nylon_text):
    text = _edit(nylon_text, "length_mm = 13\n", "length_mm = 13\nwidth_mm = 3\n")
    with pytest.raises(DesignError, match=r"hinges\[0\]: unknown key\(s\) \['width_mm'\]"):
        load_design(_write(tmp_path, text))


def test_missing_key(tmp_path, nylon_text):
    text = _edit(nylon_text, "yield_strength_mpa = 45.0", "")
    with pytest.raises(DesignError, match=r"material\.yield_strength_mpa: missing"):
        load_design(_write(tmp_path, text))


def test_non_numeric_value(tmp_path, nylon_text):
    text = _edit(nylon_text, "youngs_modulus_gpa = 1.5013", 'youngs_modulus_gpa = "1.5 GPa"')
    with pytest.raises(DesignError, match=r"material\.youngs_modulus_gpa: expected a finite number, got '1\.5 GPa'"):
        load_design(_write(tmp_path, text))


def test_non_positive_hinge_length(tmp_path, nylon_text):
    text = _edit(nylon_text, "length_mm = 13\n", "length_mm = -13\n")
    with pytest.raises(DesignError, match=r"hinges\[0\]\.flexure: .*length must be a positive finite number.*-0\.013"):
        load_design(_write(tmp_path, text))


def test_unknown_body(tmp_path, nylon_text):
    text = _edit(nylon_text, 'bodies = ["ground", "proximal"]', 'bodies = ["ground", "palm"]')
    # the loader's message is about the body's point list, but it names the key and the bad body
    with pytest.raises(DesignError, match=r"hinges\[0\]\.bodies: .*'palm'"):
        load_design(_write(tmp_path, text))


def test_unknown_point(tmp_path, nylon_text):
    text = _edit(nylon_text, 'proximal = { body = "proximal", from = "H1"',
                 'proximal = { body = "proximal", from = "H9"')
    with pytest.raises(DesignError, match=r"phalanges\.proximal\.from: unknown point 'H9'"):
        load_design(_write(tmp_path, text))


def test_bad_toml(tmp_path, nylon_text):
    text = _edit(nylon_text, "palm_half_width_mm = 32.0", "palm_half_width_mm = = 32.0")
    with pytest.raises(DesignError, match=r"design\.toml: not valid TOML"):
        load_design(_write(tmp_path, text))


def test_length_check_failure(tmp_path, nylon_text):
    text = _edit(nylon_text, 'L1 = { between = ["H1", "H5"], value = 60.2 }',
                 'L1 = { between = ["H1", "H5"], value = 61.0 }')
    with pytest.raises(DesignError, match=r"checks\.lengths_mm\.L1: \|H1H5\| = 60\.200 mm but the design declares "
                                          r"61\.000 mm"):
        load_design(_write(tmp_path, text))


# ------------------------------------------------------------------------------------ contact roles

def test_presets_declare_contact_roles():
    """The shipped presets declare one proximal and one distal contact, each on its phalanx's body."""
    for name in list_presets():
        design = load_design(name)
        assert [c.role for c in design.contacts] == ["proximal", "distal"]
        assert all(c.body == design.phalanx(c.role).body for c in design.contacts)


def test_contact_role_defaults_to_the_phalanx_on_its_body(tmp_path, nylon_text):
    """Without ``role`` the contact takes the one [phalanges] entry on its body."""
    text = _edit(nylon_text, 'name = "distal"\nrole = "distal"\n', 'name = "tip"\n')
    design = load_design(_write(tmp_path, text))
    assert [(c.name, c.role) for c in design.contacts] == [("proximal", "proximal"), ("tip", "distal")]


def test_contact_role_must_be_a_phalanx(tmp_path, nylon_text):
    text = _edit(nylon_text, 'role = "distal"', 'role = "medial"')
    with pytest.raises(DesignError, match=r"contacts\[1\]\.role: expected one of \['distal', 'proximal'\].*'medial'"):
        load_design(_write(tmp_path, text))


def test_contact_role_must_match_its_body(tmp_path, nylon_text):
    text = _edit(nylon_text, 'role = "distal"', 'role = "proximal"')
    with pytest.raises(DesignError, match=r"contact 'distal' has role 'proximal' but lies on body 'distal'"):
        load_design(_write(tmp_path, text))


def test_contact_role_needed_when_both_phalanges_share_a_body(tmp_path, nylon_text):
    """A one-link finger (both phalanges on one body) must say which phalanx a contact is."""
    text = _edit(nylon_text, 'distal = { body = "distal", from = "H5", to = "tip" }',
                 'distal = { body = "proximal", from = "H1", to = "H5" }')
    text = _edit(text, 'role = "proximal"\n', '')
    with pytest.raises(DesignError, match=r"contacts\[0\]\.role: missing: body 'proximal' carries 2 of the "
                                          r"\[phalanges\]"):
        load_design(_write(tmp_path, text))


# ------------------------------------------------------------------------------------ stage

def test_stage_preset_loads_in_si():
    stage = load_stage()
    assert isinstance(stage, FlexureStage)
    g, w = stage.guide, stage.wire
    # unit conversions only: exact up to float rounding
    assert g.n_leaves == 2
    assert g.thickness == pytest.approx(0.2 * MM, rel=1e-12)
    assert g.length == pytest.approx(60 * MM, rel=1e-12)
    assert g.width == pytest.approx(42.66 * MM, rel=1e-12)
    assert g.stroke == pytest.approx(7.5 * MM, rel=1e-12)
    assert g.max_shortening == pytest.approx(0.6 * MM, rel=1e-12)
    assert g.coil_magnet_gap == pytest.approx(0.8 * MM, rel=1e-12)
    assert g.measured_stiffness == pytest.approx(0.6162 * N_PER_MM, rel=1e-12)
    assert g.material.youngs_modulus == pytest.approx(195 * GPA, rel=1e-12)
    assert g.material.yield_strength == pytest.approx(250 * MPA, rel=1e-12)
    assert "back-calculated, not measured" in g.width_source
    assert "56.25" in g.length_source
    assert w.diameter == pytest.approx(0.5 * MM, rel=1e-12)
    assert w.length == pytest.approx(20 * MM, rel=1e-12)
    assert w.lateral_offset == pytest.approx(0.6 * MM, rel=1e-12)
    assert w.published_axial_stiffness == pytest.approx(1914.4, rel=1e-12)  # as printed, "N/m"
    assert w.published_yield_strength == pytest.approx(195000 * MPA, rel=1e-12)
    assert stage.required_buckling_load == pytest.approx(50.0, rel=1e-12)  # 5 x 10 N, 5.5.3


def test_unknown_stage_preset_names_it():
    with pytest.raises(UnknownPresetError, match=r"unknown stage 'bench'.*\['stage'\]"):
        load_stage("bench")


def test_stage_unknown_key(tmp_path, stage_text):
    text = _edit(stage_text, "n_leaves = 2", "n_leaves = 2\ncolour = 1")
    with pytest.raises(DesignError, match=r"guide: unknown key\(s\) \['colour'\]"):
        load_stage(_write(tmp_path, text, "stage.toml"))


def test_stage_missing_key(tmp_path, stage_text):
    text = _edit(stage_text, "diameter_mm = 0.5", "")
    with pytest.raises(DesignError, match=r"wire\.diameter_mm: missing"):
        load_stage(_write(tmp_path, text, "stage.toml"))


def test_stage_non_numeric_value(tmp_path, stage_text):
    text = _edit(stage_text, "width_mm = 42.66", 'width_mm = "wide"')
    with pytest.raises(DesignError, match=r"guide\.width_mm: expected a finite number, got 'wide'"):
        load_stage(_write(tmp_path, text, "stage.toml"))


@pytest.mark.parametrize("bad", ["2.0", "0", "true"])
def test_stage_leaf_count_must_be_integer(tmp_path, stage_text, bad):
    text = _edit(stage_text, "n_leaves = 2", f"n_leaves = {bad}")
    with pytest.raises(DesignError, match=r"guide\.n_leaves: expected a positive integer, got"):
        load_stage(_write(tmp_path, text, "stage.toml"))


def test_stage_bad_toml(tmp_path, stage_text):
    text = _edit(stage_text, "[wire]", "[wire")
    with pytest.raises(DesignError, match=r"stage\.toml: not valid TOML"):
        load_stage(_write(tmp_path, text, "stage.toml"))


def test_stage_allowance_must_be_inside_the_gap(tmp_path, stage_text):
    text = _edit(stage_text, "max_shortening_mm = 0.6 ", "max_shortening_mm = 0.9 ")
    with pytest.raises(DesignError, match=r"stage\.toml: parallel guide: max_shortening 0\.9 mm must be smaller than "
                                          r"the coil_magnet_gap 0\.8 mm"):
        load_stage(_write(tmp_path, text, "stage.toml"))


def test_stage_wire_must_absorb_the_allowance(tmp_path, stage_text):
    text = _edit(stage_text, "lateral_offset_mm = 0.6", "lateral_offset_mm = 0.4")
    with pytest.raises(DesignError, match=r"wire lateral_offset 0\.4 mm is smaller than the guide's max_shortening "
                                          r"0\.6 mm"):
        load_stage(_write(tmp_path, text, "stage.toml"))


def test_stage_non_positive_value(tmp_path, stage_text):
    text = _edit(stage_text, "length_mm = 20.0", "length_mm = 0.0")
    with pytest.raises(DesignError, match=r"wire flexure: length must be a positive finite number \[m\], got 0\.0"):
        load_stage(_write(tmp_path, text, "stage.toml"))


def test_stage_optional_published_values(tmp_path, stage_text):
    """A stage file without the thesis's published wire values loads; they are None."""
    text = stage_text
    for key in ("published_axial_stiffness_n_per_m", "published_buckling_load_n", "published_bending_stress_mpa",
                "published_yield_strength_mpa"):
        line = next(ln for ln in text.splitlines() if ln.startswith(key))
        text = _edit(text, line + "\n", "")
    wire = load_stage(_write(tmp_path, text, "stage.toml")).wire
    assert wire.published_axial_stiffness is None and wire.published_yield_strength is None
    assert math.isclose(wire.diameter, 0.5 * MM)


# ------------------------------------------------------------------------------------ format limits (issue 8)

_H1_LEAF = 'name = "H1"\nbodies = ["ground", "proximal"]\nlength_mm = 13\nheight_mm = 10\n'


def test_stiffness_beside_leaf_geometry_must_agree(tmp_path, nylon_text):
    """Before: a stiffness given beside the leaf geometry silently overrode it.  Now the file is
    refused unless both agree (eq 14 gives 0.04043 N m/rad for H1)."""
    text = _edit(nylon_text, _H1_LEAF, _H1_LEAF + "stiffness_nm_per_rad = 0.08\n")
    with pytest.raises(DesignError, match=r"hinges\[0\]\.stiffness_nm_per_rad: 0\.08 N m/rad given beside leaf "
                                          r"geometry \(height_mm, length_mm\) that gives 0\.040\d* N m/rad by eq 14"):
        load_design(_write(tmp_path, text))


def test_stiffness_beside_leaf_geometry_kept_when_consistent(tmp_path, nylon_text):
    """Both agreeing within 1e-3: the given stiffness is used and the geometry kept."""
    k = load_design("nylon").hinge("H1").stiffness
    text = _edit(nylon_text, _H1_LEAF, _H1_LEAF + f"stiffness_nm_per_rad = {k * (1 + 4e-4)!r}\n")
    h1 = load_design(_write(tmp_path, text)).hinge("H1")
    assert h1.stiffness == pytest.approx(k * (1 + 4e-4), rel=1e-15) and h1.flexure is not None


def test_free_pin_is_accepted(tmp_path, nylon_text):
    """Before: stiffness 0 was refused as not positive.  A free pin is a valid hinge."""
    text = _edit(nylon_text, _H1_LEAF + "published_stiffness_nm_per_rad = 0.0406\n",
                 'name = "H1"\nbodies = ["ground", "proximal"]\nstiffness_nm_per_rad = 0.0\n')
    assert load_design(_write(tmp_path, text)).hinge("H1").stiffness == 0.0


def test_negative_stiffness_is_refused(tmp_path, nylon_text):
    text = _edit(nylon_text, _H1_LEAF + "published_stiffness_nm_per_rad = 0.0406\n",
                 'name = "H1"\nbodies = ["ground", "proximal"]\nstiffness_nm_per_rad = -0.01\n')
    with pytest.raises(DesignError, match=r"hinge 'H1': stiffness must be a finite number >= 0 \[N m/rad\] "
                                          r"\(0 for a free pin\), got -0\.01"):
        load_design(_write(tmp_path, text))


def test_distal_phalanx_may_be_omitted(tmp_path, nylon_text):
    """Before: [phalanges].distal was required even for a finger without a distal contact.  A
    one-phalanx finger's distal axis is its proximal axis (theta_d = 0); a distal contact is
    then refused with the reason."""
    no_distal = _edit(nylon_text, 'distal = { body = "distal", from = "H5", to = "tip" }\n', "")
    start = no_distal.index('[[contacts]]\nname = "distal"')
    one_phalanx = no_distal[:start] + no_distal[no_distal.index("\n[phalanges]\n") + 1:]
    design = load_design(_write(tmp_path, one_phalanx))
    assert design.distal == design.proximal and [c.role for c in design.contacts] == ["proximal"]
    with pytest.raises(DesignError, match=r"contacts\[1\]\.role: expected one of \['proximal'\].*has no distal entry"):
        load_design(_write(tmp_path, no_distal, "both.toml"))
