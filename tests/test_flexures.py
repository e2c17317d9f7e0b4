"""Flexure formulas (sensgrip.flexures) against hand calculations and the thesis tables.

Hand calculations are written out in mm / N / MPa in the docstrings and converted once.
Thesis values: Table 3 (seven Nylon hinges), Table 9 (one Nylon and one steel hinge),
Table 7 and 5.5.3 (the wire flexure), 5.5.1 (the parallel guide).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensgrip.errors import InputError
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
    wire_second_moment,
)
from sensgrip.units import GPA, MM, MPA, N_PER_MM

#: Nylon E back-calculated from Table 3 row 1 with eq 14 (nylon.toml): 12 L K / (h t^3) [Pa]
E_NYLON = 1.5013 * GPA
#: Stainless steel 1.4310, Table 7 / Table 9 [Pa]
E_STEEL = 195.0 * GPA
#: Table 9 evaluates eq 15 at psi = pi/6 [rad]
PSI = math.pi / 6.0

#: Table 3: (L mm, h mm, published K N m/rad), t = 0.75 mm for every hinge
TABLE3 = [
    ("H1", 13, 10, 0.0406),
    ("H2", 12, 10, 0.0439),
    ("H3", 13, 8, 0.0325),
    ("H4", 10, 8, 0.0422),
    ("H5", 11, 10, 0.0479),
    ("H6", 10, 6, 0.0316),
    ("H7", 11, 7, 0.0336),
]


# ------------------------------------------------------------------------------------ eq 14

def test_cross_flexure_stiffness_hand_calculation():
    """E 1000 MPa, h 12 mm, t 1 mm, L 10 mm: K = 1000 * 12 * 1 / 120 = 100 N mm/rad = 0.1 N m/rad."""
    k = cross_flexure_stiffness(1000 * MPA, 12 * MM, 1 * MM, 10 * MM)
    assert k == pytest.approx(0.1, rel=1e-12)  # exact arithmetic up to float rounding


@pytest.mark.parametrize(("name", "length_mm", "height_mm", "published"), TABLE3)
def test_cross_flexure_stiffness_reproduces_table3(name, length_mm, height_mm, published):
    """Table 3: every hinge's K from eq 14 with t = 0.75 mm and the Nylon E."""
    k = cross_flexure_stiffness(E_NYLON, height_mm * MM, 0.75 * MM, length_mm * MM)
    # Table 3 prints 3 significant digits (half a unit of the last digit is up to 0.16 %);
    # E is back-calculated from row 1 only: 1 % covers both
    assert k == pytest.approx(published, rel=0.01), name


def test_cross_flexure_stiffness_reproduces_table9():
    """Table 9: K = 0.0406 N m/rad (Nylon, t 0.75 mm) and 0.1 N m/rad (steel, t 0.2 mm), h 10, L 13 mm."""
    # Nylon: E was back-calculated from this very K, so only float and E-rounding error remain
    assert cross_flexure_stiffness(E_NYLON, 10 * MM, 0.75 * MM, 13 * MM) == pytest.approx(0.0406, rel=1e-4)
    # steel: 195000 * 10 * 0.008 / 156 = 0.1 N m/rad exactly
    assert cross_flexure_stiffness(E_STEEL, 10 * MM, 0.2 * MM, 13 * MM) == pytest.approx(0.1, rel=1e-12)


def test_cross_flexure_stiffness_broadcasts_arrays():
    """Arrays broadcast element-wise and come back as an array; K is linear in h and cubic in t."""
    k = cross_flexure_stiffness(E_STEEL, np.array([10, 20]) * MM, np.array([0.2, 0.4]) * MM, 13 * MM)
    assert isinstance(k, np.ndarray)
    np.testing.assert_allclose(k, [0.1, 0.1 * 2 * 8], rtol=1e-12)  # exact scaling up to float rounding


@pytest.mark.parametrize(("arg", "bad"), [("youngs_modulus", 0.0), ("height", -1e-3), ("thickness", math.nan),
                                          ("length", math.inf)])
def test_cross_flexure_stiffness_rejects_non_positive(arg, bad):
    kwargs = {"youngs_modulus": E_STEEL, "height": 10 * MM, "thickness": 0.2 * MM, "length": 13 * MM, arg: bad}
    with pytest.raises(InputError, match=rf"{arg} must be positive and finite"):
        cross_flexure_stiffness(**kwargs)


# ------------------------------------------------------------------------------------ eq 15

def test_cross_flexure_bending_stress_hand_calculation():
    """psi 0.1 rad, E 2000 MPa, t 1 mm, L 10 mm: sigma = 0.1 * 2000 * 1 / 20 = 10 MPa."""
    assert cross_flexure_bending_stress(0.1, 2000 * MPA, 1 * MM, 10 * MM) == pytest.approx(10 * MPA, rel=1e-12)


def test_cross_flexure_bending_stress_table9_nylon():
    """Table 9 Nylon: 22.65 N/mm^2 at psi = pi/6 (t 0.75, L 13 mm)."""
    sigma = cross_flexure_bending_stress(PSI, E_NYLON, 0.75 * MM, 13 * MM)
    # eq 15 with E = 1.5013 GPa gives 22.675 MPa; Table 9 evidently used E = 1.5 GPa (22.656):
    # 0.2 % covers that rounding of E
    assert sigma == pytest.approx(22.65 * MPA, rel=0.002)


def test_cross_flexure_bending_stress_table9_steel_is_ten_times_the_table():
    """Table 9 steel prints 78.54 N/mm^2; eq 15 gives pi/6 * 195000 * 0.2 / 26 = 785.4 MPa (10x)."""
    sigma = cross_flexure_bending_stress(PSI, E_STEEL, 0.2 * MM, 13 * MM)
    assert sigma == pytest.approx(1000 * math.pi / 4 * MPA, rel=1e-12)  # closed form 250 pi MPa, exact
    assert sigma == pytest.approx(10 * 78.54 * MPA, rel=1e-4)  # Table 9 digits times 10 (4 significant digits)


def test_cross_flexure_bending_stress_ignores_sign_and_broadcasts():
    s = cross_flexure_bending_stress(np.array([-PSI, 0.0, PSI]), E_STEEL, 0.2 * MM, 13 * MM)
    np.testing.assert_allclose(s, [250 * math.pi * MPA, 0.0, 250 * math.pi * MPA], rtol=1e-12)  # float rounding


def test_cross_flexure_bending_stress_errors():
    with pytest.raises(InputError, match=r"rotation must be finite \[rad\]"):
        cross_flexure_bending_stress(math.nan, E_STEEL, 0.2 * MM, 13 * MM)
    with pytest.raises(InputError, match=r"thickness must be positive and finite \[m\]"):
        cross_flexure_bending_stress(PSI, E_STEEL, 0.0, 13 * MM)


# ------------------------------------------------------------------------------------ eqs 1-3

def test_leaf_second_moment_hand_calculation():
    """b 30 mm, t 0.2 mm: I = 30 * 0.008 / 12 = 0.02 mm^4 = 2e-14 m^4."""
    assert leaf_second_moment(30 * MM, 0.2 * MM) == pytest.approx(2e-14, rel=1e-12)  # float rounding


def test_leaf_second_moment_errors():
    with pytest.raises(InputError, match=r"width must be positive and finite \[m\], got -1"):
        leaf_second_moment(-1, 0.2 * MM)


def test_parallel_guide_stiffness_hand_calculation():
    """E 200000 MPa, I 0.02 mm^4, l 50 mm, n 2: C = 2 * 12 * 200000 * 0.02 / 125000 = 0.768 N/mm."""
    c = parallel_guide_stiffness(200 * GPA, 2e-14, 50 * MM, n_leaves=2)
    assert c == pytest.approx(0.768 * N_PER_MM, rel=1e-12)  # float rounding
    # one leaf is half the guide
    assert parallel_guide_stiffness(200 * GPA, 2e-14, 50 * MM, n_leaves=1) == pytest.approx(c / 2, rel=1e-12)


def test_parallel_guide_stiffness_back_calculated_width_gives_measured_k():
    """5.5.5 K = 0.6162 N/mm with l 60 mm, t 0.2 mm, E 195 GPa needs b = K l^3 / (2 E t^3) = 42.66 mm."""
    i = leaf_second_moment(42.66 * MM, 0.2 * MM)
    assert parallel_guide_stiffness(E_STEEL, i, 60 * MM) == pytest.approx(0.6162 * N_PER_MM, rel=1e-9)  # b is exact


@pytest.mark.parametrize("bad", [0, -2, 2.0, "2", True])
def test_parallel_guide_stiffness_rejects_bad_leaf_count(bad):
    with pytest.raises(InputError, match=r"parallel_guide_stiffness: n_leaves must be an integer >= 1, got "):
        parallel_guide_stiffness(E_STEEL, 2e-14, 60 * MM, n_leaves=bad)


def test_parallel_guide_stiffness_errors():
    with pytest.raises(InputError, match=r"second_moment must be positive and finite \[m\^4\]"):
        parallel_guide_stiffness(E_STEEL, 0.0, 60 * MM)


def test_parallel_guide_shortening_hand_calculation():
    """5.5.1 eq 1: dx 7.5 mm, l 60 mm: dy = -0.6 * 56.25 / 60 = -0.5625 mm (pulled towards the base)."""
    assert parallel_guide_shortening(7.5 * MM, 60 * MM) == pytest.approx(-0.5625 * MM, rel=1e-12)
    dy = parallel_guide_shortening(np.array([-7.5, 0.0, 7.5]) * MM, 60 * MM)
    np.testing.assert_allclose(dy, np.array([-0.5625, 0.0, -0.5625]) * MM, rtol=1e-12)  # even in dx


def test_parallel_guide_shortening_errors():
    with pytest.raises(InputError, match=r"displacement must be finite \[m\]"):
        parallel_guide_shortening(math.inf, 60 * MM)
    with pytest.raises(InputError, match=r"length must be positive and finite \[m\]"):
        parallel_guide_shortening(7.5 * MM, 0.0)


def test_guide_length_for_shortening_thesis_minimum():
    """5.5.1: 7.5 mm stroke, 0.6 mm allowance -> l_min = 0.6 * 7.5^2 / 0.6 = 56.25 mm."""
    assert guide_length_for_shortening(7.5 * MM, 0.6 * MM) == pytest.approx(56.25 * MM, rel=1e-12)


def test_guide_length_for_shortening_errors():
    with pytest.raises(InputError, match=r"max_shortening must be positive and finite \[m\], got 0"):
        guide_length_for_shortening(7.5 * MM, 0)
    with pytest.raises(InputError, match=r"displacement must be positive and finite"):
        guide_length_for_shortening(-7.5 * MM, 0.6 * MM)


@settings(max_examples=50, deadline=None)
@given(dx_mm=st.floats(0.01, 50.0), dy_mm=st.floats(0.001, 5.0))
def test_guide_length_inverts_eq1(dx_mm, dy_mm):
    """Invariant: the leaf length from the inverse of eq 1 shortens by exactly the allowance."""
    length = guide_length_for_shortening(dx_mm * MM, dy_mm * MM)
    # two float multiplications and a division each way: 1e-12 is ~4500 ulp of margin
    assert parallel_guide_shortening(dx_mm * MM, length) == pytest.approx(-dy_mm * MM, rel=1e-12)


# ------------------------------------------------------------------------------------ wire, eqs 8-9

def test_wire_axial_stiffness_table7():
    """Table 7: 195000 * pi/4 * 0.25 / 20 = 1914.4 N/mm (printed with the unit N/m, which is wrong)."""
    c = wire_axial_stiffness(E_STEEL, 0.5 * MM, 20 * MM)
    assert c == pytest.approx(195000 * math.pi / 4 * 0.25 / 20 * N_PER_MM, rel=1e-12)  # closed form
    assert c / N_PER_MM == pytest.approx(1914.4, rel=1e-4)  # Table 7 prints 5 significant digits


def test_wire_second_moment_hand_calculation():
    """d 2 mm: I = pi * 16 / 64 = pi / 4 mm^4."""
    assert wire_second_moment(2 * MM) == pytest.approx(math.pi / 4 * MM**4, rel=1e-12)  # float rounding


def test_wire_buckling_load_table7():
    """Table 7: F_b = 4 pi^2 * 195000 * (pi 0.5^4 / 64) / 20^2 = 59.05 N."""
    f = wire_buckling_load(E_STEEL, 0.5 * MM, 20 * MM)
    assert f == pytest.approx(59.05, rel=2e-4)  # Table 7 prints 4 significant digits (59.045 rounds up)


def test_wire_bending_stress_5_5_3():
    """5.5.3: 3 * 195000 * 0.5 * 0.6 / 20^2 = 438.75 MPa at the 0.6 mm shortening allowance (438.8)."""
    s = wire_bending_stress(E_STEEL, 0.5 * MM, 20 * MM, 0.6 * MM)
    assert s == pytest.approx(438.75 * MPA, rel=1e-12)  # closed form
    assert s == pytest.approx(438.8 * MPA, rel=2e-4)  # the thesis rounds to 4 significant digits
    # the sign of the offset does not matter
    assert wire_bending_stress(E_STEEL, 0.5 * MM, 20 * MM, -0.6 * MM) == s


def test_wire_errors():
    with pytest.raises(InputError, match=r"diameter must be positive and finite \[m\]"):
        wire_axial_stiffness(E_STEEL, 0.0, 20 * MM)
    with pytest.raises(InputError, match=r"diameter must be positive and finite"):
        wire_second_moment(-0.5 * MM)
    with pytest.raises(InputError, match=r"length must be positive and finite \[m\]"):
        wire_buckling_load(E_STEEL, 0.5 * MM, 0.0)
    with pytest.raises(InputError, match=r"youngs_modulus must be positive and finite \[Pa\]"):
        wire_bending_stress(-1.0, 0.5 * MM, 20 * MM, 0.6 * MM)
