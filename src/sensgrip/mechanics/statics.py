"""Analytic statics of the finger with pivot hinges, thesis section II.B eqs 6-15.

The thesis writes the free-body balances with angles (zeta, eta, beta, rho, alpha_b, alpha_d)
defined on its lost Fig. 2-3.  Here the same balances are written with 2-D cross products of
hinge positions, which needs no figure and holds for any pose of the linkage:

* slider (eq 6, first term): the finger's share ``F_f = F_act / 2`` is carried by the
  two-force input link E, tension ``T_E = -F_f / (e_E . u)`` with ``e_E = (H6 - H7)/|H6 - H7|``;
* rigid body I, moments about H2 (eqs 6, 13): ``T_B = ((H6 - H2) x T_E e_E) / ((H3 - H2) x e_B)``
  with ``e_B = (H4 - H3)/|H4 - H3|``;
* rigid body II, moments about H5 (eqs 7, 14): ``F_distal = ((H4 - H5) x T_B e_B) / ((P_d - H5) x n_d)``;
* rigid body II, forces (eqs 8-9): reaction ``R = T_B e_B - F_distal n_d`` on the distal phalanx;
* transmission part, moments about H1 (eqs 12, 15): ``F_proximal = ((H5 - H1) x R) / ((P_p - H1) x n_p)``.

``P`` are the contact points and ``n`` the unit normals from the object towards the phalanx
(the direction of the contact force on the phalanx).  With the disk centred and touching the
palm, ``|P_p - H1| = L0`` and ``|P_d - H5| = L1 - L0`` (the equal-tangent lengths of eqs 7 and
15).  The thesis notes that these pivot statics ignore the hinge stiffness, so they
over-estimate the contact forces; :mod:`sensgrip.mechanics.sweep` includes it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from sensgrip.errors import InputError

if TYPE_CHECKING:  # the sweep imports nothing from here; the annotation only
    from sensgrip.mechanics.sweep import SweepResult

#: eq 18: theta_p = EQ18_SLOPE * X_act + EQ18_INTERCEPT, the thesis's linear fit
EQ18_SLOPE = -0.0221e3  # [rad/m]  (-0.0221 rad/mm)
EQ18_INTERCEPT = 0.391  # [rad]
#: smallest |e_E . u| [1] for which the input link transmits the slider force: below it the
#: link is perpendicular to the slider to round-off and its tension T_E = -F_f / (e_E . u) blows up
MIN_TRANSMISSION = 1e-9


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _unit(v: np.ndarray, name: str) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(n <= 0):
        raise InputError(f"{name} has zero length; the hinge positions coincide")
    return v / n


@dataclass(frozen=True, slots=True)
class PivotStatics:
    """Result of :func:`pivot_contact_forces` (arrays broadcast over configurations).

    Attributes
    ----------
    f_proximal, f_distal : array
        Normal contact forces on the phalanges [N] (negative: the phalanx would lift off).
    t_input, t_coupler : array
        Tension in links E and B [N] (negative: compression).
    reaction : array (..., 2)
        Force of the proximal phalanx on the distal one at H5 [N].
    """

    f_proximal: np.ndarray
    f_distal: np.ndarray
    t_input: np.ndarray
    t_coupler: np.ndarray
    reaction: np.ndarray

    @property
    def ratio(self) -> np.ndarray:
        """F_proximal / F_distal (eq 16 for increments at fixed geometry) [1]."""
        return self.f_proximal / self.f_distal


def pivot_contact_forces(h: dict[str, np.ndarray], p_prox: np.ndarray, n_prox: np.ndarray, p_dist: np.ndarray,
                         n_dist: np.ndarray, slider_direction: np.ndarray, f_finger: np.ndarray | float
                         ) -> PivotStatics:
    """Contact forces of one finger with frictionless pivot hinges, eqs 6-15 in vector form.

    Parameters
    ----------
    h : dict
        Positions of hinges ``"H1"`` ... ``"H7"`` [m], each shape (..., 2).
    p_prox, p_dist : array (..., 2)
        Contact points on the proximal and distal phalanx [m].
    n_prox, n_dist : array (..., 2)
        Unit normals of the contact forces on the phalanges (from the object outwards) [1].
    slider_direction : array (2,)
        Unit vector of increasing X (closing).
    f_finger : float or array
        This finger's share of the actuator force, ``F_act / 2`` for a symmetric gripper [N].

    Returns
    -------
    PivotStatics
    """
    u = np.asarray(slider_direction, dtype=float)
    e_e = _unit(h["H6"] - h["H7"], "input link H6-H7")
    e_b = _unit(h["H4"] - h["H3"], "coupler H3-H4")
    f = np.asarray(f_finger, dtype=float)
    along = np.einsum("...i,i->...", e_e, u)
    if np.any(np.abs(along) < MIN_TRANSMISSION):
        raise InputError("the input link is perpendicular to the slider: it cannot transmit the actuator force")
    t_e = -f / along
    t_b = _cross(h["H6"] - h["H2"], t_e[..., None] * e_e) / _cross(h["H3"] - h["H2"], e_b)
    f_d = _cross(h["H4"] - h["H5"], t_b[..., None] * e_b) / _cross(p_dist - h["H5"], n_dist)
    reaction = t_b[..., None] * e_b - f_d[..., None] * n_dist
    f_p = _cross(h["H5"] - h["H1"], reaction) / _cross(p_prox - h["H1"], n_prox)
    return PivotStatics(f_proximal=f_p, f_distal=f_d, t_input=t_e, t_coupler=t_b, reaction=reaction)


def theta_p_eq18(x_act: np.ndarray | float) -> np.ndarray | float:
    """Proximal angle by the thesis's linear fit, eq 18 [rad]; ``x_act`` in [m]."""
    return EQ18_SLOPE * np.asarray(x_act) + EQ18_INTERCEPT


def pivot_statics_at(result: "SweepResult", row: int, finger: str = "r") -> PivotStatics:
    """Eqs 6-15 at one row of a sweep: the pose, contact points and actuator force taken from it.

    The finger's share of the actuator force is half of it (eq 6, symmetric gripper).  Needs the
    thesis's hinge names H1-H7 and a disk; the contact normals point from the disk centre
    through the contact points.

    Parameters
    ----------
    result : SweepResult
    row : int
        Sweep row.
    finger : str
        ``"r"`` or ``"l"``.
    """
    from sensgrip.design.model import GROUND, SLIDER

    if result.disk is None:
        raise InputError("pivot_statics_at needs a sweep with an object (result.disk is None)")
    design = result.design
    h = {}
    for name in ("H1", "H2", "H3", "H4", "H5", "H6", "H7"):
        hinge = design.hinge(name)
        body = next(b for b in hinge.bodies if b not in (GROUND, SLIDER))
        h[name] = result.point(f"{name}@{body}.{finger}")[row]
    f = ("r", "l").index(finger)
    centre = result.disk.centre_xy
    p_prox, p_dist = result.contact_point[row, f]
    return pivot_contact_forces(h, p_prox, _unit(p_prox - centre, "proximal contact normal"), p_dist,
                                _unit(p_dist - centre, "distal contact normal"),
                                np.array(design.slider.direction), 0.5 * result.force[row])
