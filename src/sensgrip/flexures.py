"""Closed-form flexure formulas, one function each, SI in and out.

Sources are the thesis equations cited per function ("ch. 5" = Mechatronic design,
"ch. 6" = Mechanical design).  Where the thesis's own tables disagree with these formulas the
formula is right; :mod:`sensgrip.report.design_check` reports the discrepancy.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from sensgrip.validation import as_finite_array, as_positive_array, require_integer


def _scalar_or_array(x: np.ndarray) -> float | np.ndarray:
    return float(x) if x.ndim == 0 else x


def cross_flexure_stiffness(youngs_modulus: ArrayLike, height: ArrayLike, thickness: ArrayLike,
                            length: ArrayLike) -> float | np.ndarray:
    """Rotational stiffness of a triple cross-flexure hinge, ch. 6 eq 14.

    ``K_rz = E h t^3 / (12 L)``: the leaves (total height h) bend in parallel.

    Parameters
    ----------
    youngs_modulus : float
        E [Pa].
    height : float
        Total leaf height h [m].
    thickness : float
        Leaf thickness t [m].
    length : float
        Leaf length L [m].

    Returns
    -------
    float
        Rotational stiffness [N m/rad].
    """
    e = as_positive_array("cross_flexure_stiffness", "youngs_modulus", youngs_modulus, "Pa")
    h = as_positive_array("cross_flexure_stiffness", "height", height, "m")
    t = as_positive_array("cross_flexure_stiffness", "thickness", thickness, "m")
    length_ = as_positive_array("cross_flexure_stiffness", "length", length, "m")
    return _scalar_or_array(e * h * t**3 / (12.0 * length_))


def cross_flexure_bending_stress(rotation: ArrayLike, youngs_modulus: ArrayLike, thickness: ArrayLike,
                                 length: ArrayLike) -> float | np.ndarray:
    """Maximum bending stress in a cross-flexure leaf at a hinge rotation, ch. 6 eq 15.

    ``sigma_b = psi E t / (2 l)`` (leaf bent to a constant curvature psi / l).

    Parameters
    ----------
    rotation : float
        Hinge rotation psi [rad]; the sign is ignored.
    youngs_modulus : float
        E [Pa].
    thickness : float
        Leaf thickness t [m].
    length : float
        Leaf length l [m].

    Returns
    -------
    float
        Bending stress [Pa].
    """
    psi = np.abs(as_finite_array("cross_flexure_bending_stress", "rotation", rotation, "rad"))
    e = as_positive_array("cross_flexure_bending_stress", "youngs_modulus", youngs_modulus, "Pa")
    t = as_positive_array("cross_flexure_bending_stress", "thickness", thickness, "m")
    length_ = as_positive_array("cross_flexure_bending_stress", "length", length, "m")
    return _scalar_or_array(psi * e * t / (2.0 * length_))


def leaf_second_moment(width: ArrayLike, thickness: ArrayLike) -> float | np.ndarray:
    """Second moment of area of a rectangular leaf bent about its thin axis, ch. 5 eq 3.

    ``I = b t^3 / 12``.

    Parameters
    ----------
    width : float
        Leaf width b [m].
    thickness : float
        Leaf thickness t (the thesis calls it h) [m].

    Returns
    -------
    float
        Second moment of area [m^4].
    """
    b = as_positive_array("leaf_second_moment", "width", width, "m")
    t = as_positive_array("leaf_second_moment", "thickness", thickness, "m")
    return _scalar_or_array(b * t**3 / 12.0)


def parallel_guide_stiffness(youngs_modulus: ArrayLike, second_moment: ArrayLike,
                             length: ArrayLike, n_leaves: int = 2) -> float | np.ndarray:
    """Drive-direction stiffness of a parallel leaf-spring guide in parallel bending, ch. 5 eq 2.

    ``C_x = n 12 E I / l^3`` (each leaf clamped-guided; the thesis has n = 2).

    Parameters
    ----------
    youngs_modulus : float
        E [Pa].
    second_moment : float
        I of one leaf [m^4].
    length : float
        Free leaf length l [m].
    n_leaves : int
        Number of parallel leaves.

    Returns
    -------
    float
        Stiffness [N/m].
    """
    n_leaves = require_integer("parallel_guide_stiffness", "n_leaves", n_leaves, low=1)
    e = as_positive_array("parallel_guide_stiffness", "youngs_modulus", youngs_modulus, "Pa")
    i = as_positive_array("parallel_guide_stiffness", "second_moment", second_moment, "m^4")
    length_ = as_positive_array("parallel_guide_stiffness", "length", length, "m")
    return _scalar_or_array(n_leaves * 12.0 * e * i / length_**3)


def parallel_guide_shortening(displacement: ArrayLike, length: ArrayLike) -> float | np.ndarray:
    """Shortening of a parallel leaf-spring guide at a drive displacement, ch. 5 eq 1.

    ``dy = -0.6 dx^2 / l`` (negative: the moving body is pulled towards the base).

    Parameters
    ----------
    displacement : float or array
        Drive displacement dx [m].
    length : float
        Leaf length l [m].

    Returns
    -------
    float or array
        Shortening dy [m], <= 0.
    """
    dx = as_finite_array("parallel_guide_shortening", "displacement", displacement, "m")
    length_ = as_positive_array("parallel_guide_shortening", "length", length, "m")
    return _scalar_or_array(-0.6 * dx**2 / length_)


def guide_length_for_shortening(displacement: float, max_shortening: float) -> float:
    """Shortest leaf length whose shortening at ``displacement`` stays within ``max_shortening``.

    Inverse of ch. 5 eq 1: ``l = 0.6 dx^2 / |dy|``.

    Parameters
    ----------
    displacement : float
        Largest drive displacement [m].
    max_shortening : float
        Admissible shortening magnitude [m].

    Returns
    -------
    float
        Minimal leaf length [m].
    """
    dx = float(as_positive_array("guide_length_for_shortening", "displacement", displacement, "m"))
    dy = float(as_positive_array("guide_length_for_shortening", "max_shortening", max_shortening, "m"))
    return 0.6 * dx**2 / dy


def wire_axial_stiffness(youngs_modulus: ArrayLike, diameter: ArrayLike, length: ArrayLike) -> float | np.ndarray:
    """Axial stiffness of a round wire flexure, ch. 5 eq 8.

    ``c_x = E (pi/4) d^2 / l``.

    Parameters
    ----------
    youngs_modulus : float
        E [Pa].
    diameter : float
        Wire diameter d [m].
    length : float
        Free wire length l [m].

    Returns
    -------
    float
        Axial stiffness [N/m].
    """
    e = as_positive_array("wire_axial_stiffness", "youngs_modulus", youngs_modulus, "Pa")
    d = as_positive_array("wire_axial_stiffness", "diameter", diameter, "m")
    length_ = as_positive_array("wire_axial_stiffness", "length", length, "m")
    return _scalar_or_array(e * (math.pi / 4.0) * d**2 / length_)


def wire_second_moment(diameter: ArrayLike) -> float | np.ndarray:
    """Second moment of area of a round wire, ``I = pi d^4 / 64`` [m^4]."""
    d = as_positive_array("wire_second_moment", "diameter", diameter, "m")
    return _scalar_or_array(math.pi * d**4 / 64.0)


def wire_buckling_load(youngs_modulus: ArrayLike, diameter: ArrayLike, length: ArrayLike) -> float | np.ndarray:
    """Euler buckling load of a wire clamped at both ends, ch. 5 eq 9.

    ``F_b = 4 pi^2 E I / l^2`` with ``I = pi d^4 / 64``.

    Parameters
    ----------
    youngs_modulus : float
        E [Pa].
    diameter : float
        Wire diameter d [m].
    length : float
        Free wire length l [m].

    Returns
    -------
    float
        Buckling load [N].
    """
    e = as_positive_array("wire_buckling_load", "youngs_modulus", youngs_modulus, "Pa")
    length_ = as_positive_array("wire_buckling_load", "length", length, "m")
    return _scalar_or_array(4.0 * math.pi**2 * e * wire_second_moment(diameter) / length_**2)


def wire_bending_stress(youngs_modulus: ArrayLike, diameter: ArrayLike, length: ArrayLike,
                        lateral_offset: ArrayLike) -> float | np.ndarray:
    """Bending stress of a clamped-guided wire displaced laterally by ``lateral_offset``.

    ``sigma = 3 E d delta / l^2`` (moment 6 E I delta / l^2 at the clamps).  With the guide's
    0.6 mm shortening limit (5.5.1) this gives the 438.8 MPa quoted in 5.5.3 for the Table 7
    wire, which is how the thesis number is reproduced.

    Parameters
    ----------
    youngs_modulus : float
        E [Pa].
    diameter : float
        Wire diameter d [m].
    length : float
        Free wire length l [m].
    lateral_offset : float
        Lateral end displacement delta [m].

    Returns
    -------
    float
        Bending stress [Pa].
    """
    e = as_positive_array("wire_bending_stress", "youngs_modulus", youngs_modulus, "Pa")
    d = as_positive_array("wire_bending_stress", "diameter", diameter, "m")
    length_ = as_positive_array("wire_bending_stress", "length", length, "m")
    delta = np.abs(as_finite_array("wire_bending_stress", "lateral_offset", lateral_offset, "m"))
    return _scalar_or_array(3.0 * e * d * delta / length_**2)
