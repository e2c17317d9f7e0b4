"""Static design check (sensgrip.report.design_check): the numbers, the pass/fail verdicts and the notes."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensgrip.design.loader import load_design
from sensgrip.design.model import Hinge, Material
from sensgrip.design.stage import load_stage
from sensgrip.errors import InputError
from sensgrip.report.design_check import (
    AGREEMENT_RTOL,
    HINGE_ROTATION,
    TABLE9,
    check_design,
    check_guide,
    check_hinge,
    check_wire,
    relative_error,
    reproduce_table9,
    run_design_check,
)
from sensgrip.report.design_notes import table9_notes  # the note builder, checked directly
from sensgrip.units import DEG, MM, MPA, N_PER_MM


@pytest.fixture(scope="module")
def nylon():
    return load_design("nylon")


@pytest.fixture(scope="module")
def steel():
    return load_design("steel")


@pytest.fixture(scope="module")
def stage():
    return load_stage()


@pytest.fixture(scope="module")
def nylon_check():
    return run_design_check("nylon")


@pytest.fixture(scope="module")
def steel_check():
    return run_design_check("steel")


def _notes(result, source_fragment: str) -> list[str]:
    return [str(n) for n in result.notes if source_fragment in n.source]


# ------------------------------------------------------------------------------------ hinges

def test_hinge_rotation_is_30_degrees():
    """6.4.1 / Table 9: psi = pi/6."""
    assert HINGE_ROTATION == pytest.approx(30 * DEG, rel=1e-15)


def test_nylon_hinges_match_table3_and_endure_30_degrees(nylon_check):
    assert [h.name for h in nylon_check.hinges] == [f"H{i}" for i in range(1, 8)]
    for h in nylon_check.hinges:
        # Table 3 gives 3 significant digits; see AGREEMENT_RTOL
        assert abs(h.stiffness_error) < AGREEMENT_RTOL, h.name
        assert h.ok is True and h.stress < h.yield_strength
    assert nylon_check.failed_hinges == ()
    assert _notes(nylon_check, "Table 3") == []  # every hinge agrees: no note


def test_nylon_shortest_hinge_stress(nylon_check):
    """H4 (L 10 mm, t 0.75 mm): sigma = pi/6 * 1501.3 * 0.75 / 20 = 29.48 MPa < 45 MPa."""
    h4 = next(h for h in nylon_check.hinges if h.name == "H4")
    assert h4.stress == pytest.approx(math.pi / 6 * 1501.3 * 0.75 / 20 * MPA, rel=1e-12)  # closed form
    assert h4.utilisation == pytest.approx(h4.stress / (45 * MPA), rel=1e-12)


def test_steel_hinges_fail_at_30_degrees(steel_check):
    """Steel t 0.2 mm: 785-1021 MPa against 250 MPa (annealed 1.4310): every hinge fails."""
    assert steel_check.failed_hinges == tuple(f"H{i}" for i in range(1, 8))
    h1 = steel_check.hinges[0]
    assert h1.stress == pytest.approx(250 * math.pi * MPA, rel=1e-12)  # pi/6 * 195000 * 0.2 / 26 = 250 pi
    assert h1.published_stiffness == pytest.approx(0.1) and h1.stiffness_error == pytest.approx(0, abs=1e-12)
    # rotation limit: psi * yield / stress = pi/6 * 250 / (250 pi) = 1/6 rad = 9.55 deg
    assert h1.rotation_limit == pytest.approx(1 / 6, rel=1e-12)
    assert steel_check.hinges[1].published_stiffness is None and steel_check.hinges[1].stiffness_error is None
    note = _notes(steel_check, "6.4.1")[0]
    assert "do not endure" in note and "H4" in note and "1021" in note


def test_check_hinge_direct_stiffness_has_no_stress(nylon):
    """A hinge given by a direct stiffness has no leaf geometry: stress and verdict are unknown."""
    h = Hinge(name="Hx", bodies=("ground", "proximal"), position=(0.0, 0.0), stiffness=0.05,
              published_stiffness=0.04)
    result = check_hinge(h, nylon.material)
    assert result.stiffness == 0.05
    assert result.stiffness_error == pytest.approx(0.25, rel=1e-12)
    assert result.stress is None and result.ok is None and result.rotation_limit is None


def test_check_hinge_rejects_non_finite_rotation(nylon):
    with pytest.raises(InputError, match=r"check_hinge: rotation must be a finite number \[rad\], got nan"):
        check_hinge(nylon.hinges[0], nylon.material, math.nan)


@settings(max_examples=30, deadline=None)
@given(rotation_deg=st.floats(0.5, 60.0))
def test_rotation_limit_is_where_utilisation_reaches_one(rotation_deg):
    """Invariant: eq 15 is linear in psi, so re-checking at the reported limit gives utilisation 1,
    whatever rotation the first check used."""
    design = load_design("nylon")
    first = check_hinge(design.hinges[3], design.material, rotation_deg * DEG)
    again = check_hinge(design.hinges[3], design.material, first.rotation_limit)
    assert again.utilisation == pytest.approx(1.0, rel=1e-12)  # two float divisions


def test_check_hinge_sign_of_rotation_does_not_matter(nylon):
    plus = check_hinge(nylon.hinges[0], nylon.material, HINGE_ROTATION)
    minus = check_hinge(nylon.hinges[0], nylon.material, -HINGE_ROTATION)
    assert plus == minus


# ------------------------------------------------------------------------------------ Table 9

def test_table9_reproduction(nylon, steel):
    nylon_row, steel_row = reproduce_table9((nylon.material, steel.material))
    # Nylon: K by construction of E (back-calculated from it); stress 22.675 vs 22.65 (Table 9 used E = 1.5 GPa)
    assert nylon_row.hinge.stiffness == pytest.approx(0.0406, rel=1e-4)
    assert nylon_row.hinge.stress == pytest.approx(22.65 * MPA, rel=0.002)  # E rounding, see test_flexures
    assert nylon_row.hinge.ok is True
    # steel: K 0.1 exactly; stress 785.4 MPa, ten times the printed 78.54
    assert steel_row.hinge.stiffness == pytest.approx(0.1, rel=1e-12)
    assert steel_row.hinge.stress == pytest.approx(785.398 * MPA, rel=1e-6)  # 250 pi MPa to 6 digits
    assert steel_row.stress_error == pytest.approx(9.0, rel=1e-4)  # 785.398 / 78.54 - 1
    assert steel_row.hinge.ok is False
    assert steel_row.published.quoted_yield_strength == 195 * MPA


def test_table9_needs_one_material_per_column(nylon):
    with pytest.raises(InputError, match=r"one material per Table 9 column \(2\), got 1"):
        reproduce_table9((nylon.material,))


def testtable9_notes(nylon_check):
    notes = _notes(nylon_check, "Table 9")
    assert len(notes) == 1  # only the steel stress; the Nylon column agrees
    assert "78.54" in notes[0] and "785.4" in notes[0] and "10x too low" in notes[0]
    e_notes = [str(n) for n in nylon_check.notes if n.quantity == "yield strength (steel)"]
    assert len(e_notes) == 1 and "195 GPa read as a strength" in e_notes[0] and "250 MPa" in e_notes[0]
    fail = [str(n) for n in nylon_check.notes if n.quantity == "bending stress vs yield (steel)"]
    assert len(fail) == 1 and "do not endure +/-30 deg" in fail[0] and "even the quoted 195 MPa" in fail[0]


def test_no_yield_note_when_the_quoted_strength_is_plausible(nylon, steel):
    """A quoted yield that is not E in disguise produces no note (the detector is not a constant)."""
    plausible = dataclasses.replace(TABLE9[1], quoted_yield_strength=250 * MPA)
    rows = reproduce_table9((nylon.material, steel.material), (TABLE9[0], plausible))
    assert rows[1].published.quoted_yield_strength == 250 * MPA
    assert not [n for n in table9_notes(rows) if n.quantity.startswith("yield strength")]


# ------------------------------------------------------------------------------------ wire, Table 7

def test_wire_reproduces_table7(stage):
    w = check_wire(stage)
    assert w.axial_stiffness / N_PER_MM == pytest.approx(1914.4, rel=1e-4)  # Table 7, 5 significant digits
    assert w.buckling_load == pytest.approx(59.05, rel=2e-4)  # Table 7, 4 significant digits
    assert w.buckling_ok and w.required_buckling_load == pytest.approx(50.0)
    assert w.bending_stress == pytest.approx(438.8 * MPA, rel=2e-4)  # 5.5.3, 4 significant digits
    # at the guide's actual shortening 0.5625 mm: 3 * 195000 * 0.5 * 0.5625 / 400 = 411.33 MPa
    assert w.guide_shortening == pytest.approx(0.5625 * MM, rel=1e-12)
    assert w.stress_at_guide_shortening == pytest.approx(411.328125 * MPA, rel=1e-12)
    # annealed 1.4310: 438.75 / 250 = 1.755 -> fails
    assert w.utilisation == pytest.approx(1.755, rel=1e-12)
    assert w.stress_ok is False


def test_wire_notes(nylon_check):
    notes = _notes(nylon_check, "Table 7")
    assert len(notes) == 1 and "1914.4 N/m" in notes[0] and "must be N/mm" in notes[0]
    sec = _notes(nylon_check, "5.5.3")
    assert any("195000 MPa" in n and "not a yield strength" in n for n in sec)
    assert any("exceeds the 250 MPa" in n and "spring-hard" in n for n in sec)


# ------------------------------------------------------------------------------------ guide

def test_guide_check(stage):
    g = check_guide(stage.guide)
    # I = 42.66 * 0.2^3 / 12 = 0.02844 mm^4
    assert g.second_moment == pytest.approx(0.02844 * MM**4, rel=1e-12)
    # width back-calculated from K: agreement by construction, up to float rounding
    assert g.stiffness == pytest.approx(0.6162 * N_PER_MM, rel=1e-9)
    assert abs(g.stiffness_error) < 1e-9
    # eq 1: 0.6 * 7.5^2 / 60 = 0.5625 mm <= 0.6 mm; l_min = 56.25 mm
    assert g.shortening == pytest.approx(0.5625 * MM, rel=1e-12)
    assert g.shortening_ok
    assert g.min_length == pytest.approx(56.25 * MM, rel=1e-12)
    # leaf stress 3 * 195000 * 0.2 * 7.5 / 3600 = 243.75 MPa against 250 MPa
    assert g.leaf_stress == pytest.approx(243.75 * MPA, rel=1e-12)
    assert g.leaf_ok and g.leaf_utilisation == pytest.approx(0.975, rel=1e-12)


def test_short_guide_fails_the_allowance(nylon, steel, stage):
    """A 50 mm leaf shortens 0.675 mm at 7.5 mm: more than the 0.6 mm allowance -> FAIL and a note."""
    short = dataclasses.replace(stage, guide=dataclasses.replace(stage.guide, length=50 * MM))
    result = check_design(nylon, short, (nylon.material, steel.material))
    g = result.guide
    assert g.shortening == pytest.approx(0.675 * MM, rel=1e-12)
    assert not g.shortening_ok
    # the width was fitted to 60 mm: a 50 mm leaf is (60/50)^3 = 1.728x stiffer than measured
    assert g.stiffness_error == pytest.approx(1.728 - 1, rel=1e-9)
    sources = [n.source for n in result.notes]
    assert "5.5.1 eq 1" in sources and "5.5.5" in sources


def test_second_moment_unit_note(nylon_check):
    notes = _notes(nylon_check, "5.5.1 eq 2")
    assert len(notes) == 1 and "mm^3" in notes[0] and "mm^4" in notes[0]


# ------------------------------------------------------------------------------------ whole check

def test_check_design_is_pure_and_matches_the_runner(nylon, steel, stage, nylon_check):
    direct = check_design(nylon, stage, (nylon.material, steel.material))
    assert direct == nylon_check
    assert check_design(nylon, stage, (nylon.material, steel.material)) == direct


def test_every_note_names_its_source_and_values(steel_check):
    for note in steel_check.notes:
        assert note.source and note.text and note.quantity
        assert str(note).startswith(note.source)


def test_notes_carry_published_and_correct_values(nylon_check):
    stress = next(n for n in nylon_check.notes if n.source == "Table 9 (steel)")
    assert stress.published == pytest.approx(78.54 * MPA) and stress.correct == pytest.approx(250 * math.pi * MPA)
    cx = next(n for n in nylon_check.notes if n.source == "Table 7")
    assert cx.correct / cx.published == pytest.approx(1000, rel=1e-4)  # the N/m vs N/mm slip


def test_relative_error():
    assert relative_error(1.1, 1.0) == pytest.approx(0.1, rel=1e-12)
    with pytest.raises(InputError, match=r"relative_error: reference must be non-zero \(it divides\), got 0\.0"):
        relative_error(1.0, 0.0)
    with pytest.raises(InputError, match=r"relative_error: reference must be a finite number, got nan"):
        relative_error(1.0, math.nan)


def test_material_strength_drives_the_verdict(nylon, stage):
    """A material twice as strong halves the utilisation: the verdict comes from the data."""
    strong = Material("strong Nylon", nylon.material.youngs_modulus, 2 * nylon.material.yield_strength)
    base = check_hinge(nylon.hinges[0], nylon.material)
    assert check_hinge(nylon.hinges[0], strong).utilisation == pytest.approx(base.utilisation / 2, rel=1e-12)


def test_a_design_whose_hinges_are_all_direct_stiffnesses_is_not_called_ok():
    """"=> all hinges OK" was printed over rows that all read n/a (every hinge a direct stiffness, no
    stress to check; user walkthrough): the verdict now says the stress was not checked."""
    from pathlib import Path

    from sensgrip.report.design_check import run_design_check
    from sensgrip.report.design_render import format_check

    uneven = Path(__file__).resolve().parents[1] / "data" / "nylon_uneven_hinges.toml"
    text = format_check(run_design_check(str(uneven), "stage"))
    assert "all hinges OK" not in text and "stress not checked" in text
    assert "all hinges OK" in format_check(run_design_check("nylon", "stage"))
