"""Parallel-flexure stage: guide stiffness, moving mass, damping, gravity and the wire coupling.

The stage is a 1-DOF mass-spring-damper (thesis 5.5.5, Fig. 21) driven by the VCM force::

    (m + m_h) a = F_vcm - K (x - x0) - c v - F_load - (m + m_h) g sin(tilt)

* ``K = 0.6162 N/mm = 616.2 N/m``: the guide stiffness of the eq 12 fit (5.5.5).
* ``m = K / (2 pi f)^2 = 0.173 kg`` with the measured eigenfrequency ``f = 9.5 Hz`` (5.5.5,
  Fig. 22, chirp with the gripper decoupled), so the default bare stage has exactly 9.5 Hz.
  This effective moving mass is much more than the 36 g coil (Table 6): it also holds the
  carriage, the clamps, the magnetic strip and the effective leaf mass.  When the gripper is
  coupled through the wire its drive stiffness adds to K (the twin does this, not this module),
  and the coupled eigenfrequency is higher.
* ``c = 2 zeta sqrt(K m)`` with ``zeta = 0.03`` (assumed: typical of a bolted steel-leaf flexure
  stage, the lost Fig. 22 FRF would give it; the FRF benchmark measures it).  c is fixed by the
  bare stage, so a hung weight lowers the damping ratio, as a real damper would.
* gravity (Experiment 1, paper II.G1: stage vertical, weights hung on it): ``tilt`` is the angle
  by which +x points upwards from horizontal; ``tilt = pi/2`` pulls the stage towards -x, so a
  hung weight opposes a positive current as in eq 12 (F_act = m g).  ``hung_mass`` is added to
  both the inertia and the gravity load.  The stage's own weight sags it by ``m g / K = 2.75 mm``
  when vertical; the thesis zeroed X in that state (X0 = 0, 5.5.5), see :func:`stage_rest_position`.
* guide shortening, eq 1, via :func:`sensgrip.flexures.parallel_guide_shortening`;
  leaf length 60 mm as in design/data/stage.toml, above the 56.25 mm minimum eq 1 allows for the +-7.5 mm stroke and the 0.6 mm
  shortening limit (5.5.1): the thesis does not state the built length.
* wire flexure (5.5.3, Table 7): axial stiffness eq 8 and buckling load eq 9 via
  :mod:`sensgrip.flexures` with E = 195 GPa, d = 0.5 mm, l = 20 mm:
  1.914e6 N/m = 1914 N/mm (Table 7 prints "1914.4 N/m": the unit is wrong, the number is
  N/mm) and 59.05 N.  The wire only carries tension reliably; past the buckling load it
  buckles and, modelled as an Euler column in its post-buckling plateau, pushes no harder than
  the buckling load (:func:`wire_force` warns with :class:`BucklingWarning`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from sensgrip.errors import InputError
from sensgrip.flexures import (
    guide_length_for_shortening,
    parallel_guide_shortening,
    wire_axial_stiffness,
    wire_buckling_load,
)
from sensgrip.units import G0, GPA, MM, N_PER_MM
from sensgrip.validation import as_finite, require_finite, require_non_negative, require_positive

__all__ = [
    "BucklingWarning",
    "StageParams",
    "stage_acceleration",
    "stage_net_force_unchecked",
    "stage_eigenfrequency",
    "stage_rest_position",
    "guide_shortening",
    "wire_force",
    "wire_is_buckled",
]

FloatOrArray = float | np.ndarray

#: guide stiffness K = 0.6162 N/mm (thesis 5.5.5 eq 12 fit) [N/m]
STAGE_STIFFNESS = 0.6162 * N_PER_MM
#: first eigenfrequency of the bare stage, 9.5 Hz (thesis 5.5.5, Fig. 22) [Hz]
STAGE_EIGENFREQUENCY = 9.5
#: effective moving mass m = K / (2 pi f)^2 = 0.1729 kg (derived from the two numbers above) [kg]
STAGE_MASS = STAGE_STIFFNESS / (2.0 * math.pi * STAGE_EIGENFREQUENCY) ** 2
#: guide leaf length [m]: the 60 mm of the stage design file (design/data/stage.toml, which the
#: twin reads): a round length above the eq 1 minimum for dx = 7.5 mm and |dy| = 0.6 mm (5.5.1)
GUIDE_LENGTH = 60.0 * MM
#: the eq 1 minimum, 56.25 mm [m]
GUIDE_LENGTH_MIN = guide_length_for_shortening(7.5 * MM, 0.6 * MM)


class BucklingWarning(UserWarning):
    """The coupling wire is compressed beyond its Euler buckling load (thesis 5.5.3)."""


@dataclass(frozen=True, slots=True)
class StageParams:
    """Parameters of the parallel-flexure stage and of the coupling wire.

    Parameters
    ----------
    stiffness : float
        Guide stiffness K in the drive direction [N/m].
    mass : float
        Effective moving mass m of the bare stage (coil included) [kg].
    damping_ratio : float
        Damping ratio zeta of the bare stage [-].
    rest_position : float
        Position x0 at which the guide is unstressed [m].
    tilt : float
        Angle by which +x points upwards from horizontal [rad]; pi/2 is Experiment 1.
    hung_mass : float
        Mass hung on the stage (Experiment 1 weights) [kg].
    gravity : float
        Gravitational acceleration [m/s^2].
    guide_length : float
        Free leaf length l of the parallel guide (eq 1) [m].
    wire_youngs_modulus : float
        E of the coupling wire [Pa].
    wire_diameter : float
        Wire diameter d [m].
    wire_length : float
        Free wire length l [m].

    Attributes
    ----------
    damping : float
        Viscous damping ``c = 2 zeta sqrt(K m)`` [N s/m] (derived).
    total_mass : float
        ``m + hung_mass`` [kg] (derived).
    gravity_force : float
        ``(m + hung_mass) g sin(tilt)``, the gravity load towards -x [N] (derived).
    wire_stiffness : float
        Axial wire stiffness, eq 8 [N/m] (derived).
    wire_buckling_load : float
        Euler buckling load of the wire, eq 9 [N] (derived).
    """

    stiffness: float = STAGE_STIFFNESS  # [N/m] 0.6162 N/mm, 5.5.5 eq 12
    mass: float = STAGE_MASS  # [kg] K / (2 pi 9.5 Hz)^2, 5.5.5
    damping_ratio: float = 0.03  # [-] assumed: lightly damped flexure stage
    rest_position: float = 0.0  # [m] X0 = 0, 5.5.5
    tilt: float = 0.0  # [rad] horizontal (Experiment 2); pi/2 for Experiment 1, II.G1
    hung_mass: float = 0.0  # [kg] Experiment 1 uses 0, 50, 100 g (II.G1)
    gravity: float = G0  # [m/s^2] standard gravity
    guide_length: float = GUIDE_LENGTH  # [m] as design/data/stage.toml (chosen, not given by the thesis)
    wire_youngs_modulus: float = 195.0 * GPA  # [Pa] Table 7
    wire_diameter: float = 0.5 * MM  # [m] Table 7
    wire_length: float = 20.0 * MM  # [m] Table 7
    damping: float = field(init=False)
    total_mass: float = field(init=False)
    gravity_force: float = field(init=False)
    wire_stiffness: float = field(init=False)
    wire_buckling_load: float = field(init=False)

    def __post_init__(self) -> None:
        owner = "StageParams"
        for name, unit in (
            ("stiffness", "N/m"),
            ("mass", "kg"),
            ("guide_length", "m"),
            ("wire_youngs_modulus", "Pa"),
            ("wire_diameter", "m"),
            ("wire_length", "m"),
        ):
            require_positive(owner, name, getattr(self, name), unit)
        require_non_negative(owner, "damping_ratio", self.damping_ratio, "-")
        require_non_negative(owner, "hung_mass", self.hung_mass, "kg")
        require_non_negative(owner, "gravity", self.gravity, "m/s^2")
        require_finite(owner, "rest_position", self.rest_position, "m")
        require_finite(owner, "tilt", self.tilt, "rad")
        if abs(self.tilt) > math.pi:
            raise InputError(f"{owner}: tilt must lie in [-pi, pi] [rad], got {self.tilt!r}")
        total = self.mass + self.hung_mass
        set_ = object.__setattr__
        set_(self, "damping", 2.0 * self.damping_ratio * math.sqrt(self.stiffness * self.mass))
        set_(self, "total_mass", total)
        set_(self, "gravity_force", total * self.gravity * math.sin(self.tilt))
        set_(self, "wire_stiffness", float(wire_axial_stiffness(self.wire_youngs_modulus, self.wire_diameter,
                                                                  self.wire_length)))
        set_(self, "wire_buckling_load", float(wire_buckling_load(self.wire_youngs_modulus, self.wire_diameter,
                                                                  self.wire_length)))


def stage_net_force_unchecked(x: FloatOrArray, v: FloatOrArray, f_vcm: FloatOrArray, f_load: FloatOrArray,
                              stiffness: float, rest_position: float, damping: float,
                              gravity_force: float) -> FloatOrArray:
    """Net force on the stage ``F_vcm - K (x - x0) - c v - F_load - m_t g sin(tilt)`` [N], without validation.

    The one place the stage's force balance (5.5.5) is written: :func:`stage_acceleration`
    divides it by the moving mass, the twin's integrator uses it as the force at the start of a step.
    """
    return f_vcm - stiffness * (x - rest_position) - damping * v - f_load - gravity_force


def stage_acceleration(x: ArrayLike, v: ArrayLike, f_vcm: ArrayLike, f_load: ArrayLike,
                       params: StageParams) -> FloatOrArray:
    """Acceleration of the stage: ``(F_vcm - K (x - x0) - c v - F_load - m_t g sin(tilt)) / m_t``.

    Parameters
    ----------
    x : float or array
        Stage position [m].
    v : float or array
        Stage velocity [m/s].
    f_vcm : float or array
        VCM force along +x [N] (:func:`sensgrip.devices.vcm.vcm_force`).
    f_load : float or array
        External load opposing +x, e.g. the wire tension (:func:`wire_force`) [N].
    params : StageParams
        Stage parameters (``m_t = mass + hung_mass``).

    Returns
    -------
    float or array
        Acceleration [m/s^2].
    """
    owner = "stage_acceleration"
    x = as_finite(owner, "x", x, "m")
    v = as_finite(owner, "v", v, "m/s")
    f_vcm = as_finite(owner, "f_vcm", f_vcm, "N")
    f_load = as_finite(owner, "f_load", f_load, "N")
    return stage_net_force_unchecked(x, v, f_vcm, f_load, params.stiffness, params.rest_position, params.damping,
                                     params.gravity_force) / params.total_mass


def stage_eigenfrequency(params: StageParams, extra_stiffness: float = 0.0) -> float:
    """Undamped eigenfrequency ``sqrt((K + k_extra) / (m + m_h)) / (2 pi)`` [Hz].

    Parameters
    ----------
    params : StageParams
        Stage parameters.
    extra_stiffness : float
        Stiffness coupled in parallel, e.g. the gripper's drive stiffness [N/m].

    Returns
    -------
    float
        Eigenfrequency [Hz] (9.5 Hz for the default bare stage).
    """
    require_non_negative("stage_eigenfrequency", "extra_stiffness", extra_stiffness, "N/m")
    return math.sqrt((params.stiffness + extra_stiffness) / params.total_mass) / (2.0 * math.pi)


def stage_rest_position(params: StageParams, f_vcm: float = 0.0, f_load: float = 0.0) -> float:
    """Static equilibrium position ``x0 + (F_vcm - F_load - m_t g sin(tilt)) / K`` [m].

    With no force this is where the real rig zeroed its encoder (X0 = 0, 5.5.5); a vertical
    stage (tilt = pi/2) sags by ``m_t g / K``.

    Parameters
    ----------
    params : StageParams
        Stage parameters.
    f_vcm : float
        VCM force along +x [N] (held constant; K_f(x) is not iterated here).
    f_load : float
        External load opposing +x [N].

    Returns
    -------
    float
        Equilibrium position [m].
    """
    return params.rest_position + (f_vcm - f_load - params.gravity_force) / params.stiffness


def guide_shortening(x: ArrayLike, params: StageParams) -> FloatOrArray:
    """Shortening of the parallel guide at stage position ``x``, eq 1 [m] (<= 0).

    Parameters
    ----------
    x : float or array
        Stage position [m]; the guide is straight at ``rest_position``.
    params : StageParams
        Supplies ``rest_position`` and ``guide_length``.

    Returns
    -------
    float or array
        Shortening dy [m].
    """
    dx = x - params.rest_position if isinstance(x, float) else np.asarray(x, dtype=float) - params.rest_position
    return parallel_guide_shortening(dx, params.guide_length)


def wire_force(x_stage: ArrayLike, x_gripper: ArrayLike, params: StageParams, *,
               warn: bool = True) -> FloatOrArray:
    """Axial force of the coupling wire, tension positive: ``c_x (x_stage - x_gripper)`` [N].

    ``x_gripper`` is the gripper's input-slider position on the stage axis, zero when the
    wire is unstretched with the stage at its zero.  Compression is limited to the buckling
    load (post-buckling plateau of an Euler column); a :class:`BucklingWarning` is issued when
    that happens (``warn=False`` to suppress, e.g. in a loop that checks :func:`wire_is_buckled`).

    Parameters
    ----------
    x_stage : float or array
        Stage position [m].
    x_gripper : float or array
        Gripper input position [m].
    params : StageParams
        Supplies ``wire_stiffness`` and ``wire_buckling_load``.
    warn : bool
        Issue :class:`BucklingWarning` when the wire buckles.

    Returns
    -------
    float or array
        Wire force [N], >= -buckling load; the stage feels it as the load ``F_load``.
    """
    fb = params.wire_buckling_load
    if isinstance(x_stage, float) and isinstance(x_gripper, float):
        f = params.wire_stiffness * (x_stage - x_gripper)
        if f < -fb:
            if warn:
                warnings.warn(
                    f"wire_force: compression {-f:.4g} N exceeds the wire's buckling load {fb:.4g} N "
                    "(thesis 5.5.3); the force is held at the buckling load", BucklingWarning, stacklevel=2)
            return -fb
        return f
    f = params.wire_stiffness * (np.asarray(x_stage, dtype=float) - np.asarray(x_gripper, dtype=float))
    buckled = f < -fb
    if np.any(buckled):
        if warn:
            warnings.warn(
                f"wire_force: compression up to {float(-np.min(f)):.4g} N exceeds the wire's buckling load "
                f"{fb:.4g} N at {int(np.count_nonzero(buckled))} sample(s) (thesis 5.5.3); the force is held "
                "at the buckling load", BucklingWarning, stacklevel=2)
        f = np.where(buckled, -fb, f)
    return f


def wire_is_buckled(x_stage: ArrayLike, x_gripper: ArrayLike, params: StageParams) -> bool | np.ndarray:
    """Whether the wire's compression exceeds its buckling load at these positions.

    Parameters
    ----------
    x_stage : float or array
        Stage position [m].
    x_gripper : float or array
        Gripper input position [m].
    params : StageParams
        Supplies the wire properties.

    Returns
    -------
    bool or array of bool
        True where the wire is buckled.
    """
    if isinstance(x_stage, float) and isinstance(x_gripper, float):
        return params.wire_stiffness * (x_stage - x_gripper) < -params.wire_buckling_load
    return params.wire_stiffness * (np.asarray(x_stage, dtype=float) - np.asarray(x_gripper, dtype=float)) \
        < -params.wire_buckling_load
