"""Contact between the phalanges and a disk-shaped object.

A contact law is one class implementing :class:`ContactLaw` (gap -> normal force and its
slope, and whether it is a unilateral constraint instead).  Two ship, selected by :class:`Disk`:

* :class:`RigidContact`, rigid unilateral contact (``stiffness=None``): the gap ``g >= 0``,
  the normal force ``f >= 0`` and ``f g = 0`` (complementarity; the solver runs an active set
  and the force is a Lagrange multiplier);
* :class:`PenaltyContact`, the penalty law of thesis Appendix A eq 21 (finite object stiffness ``k``, a quadratic
  transition between penetration ``a`` and ``b``), for compliant produce:

      F_n = 0                          x_n < a
      F_n = (k/2) (b - a) zeta^2       a <= x_n <= b,   zeta = (x_n - a) / (b - a)
      F_n = k (b - a) (zeta - 1/2)     x_n > b

  (the thesis writes F_n with a minus sign: the force on the phalanx opposes penetration;
  here F_n is the magnitude).  The force is continuous with a continuous slope, so Newton's
  method sees a C2 energy.  Eqs 16-20 of Appendix A split F_n between the two end nodes of a
  SPACAR beam; on our rigid phalanx the force acts at the exact contact point, which is the
  same statics without the split.

The gap of a straight contact segment to the disk is the signed distance of the disk centre
from the segment's line, minus the radius, where the projection falls on the segment, and the
distance to the nearer end point otherwise.

Sign conventions (``docs/extending-mechanics.md``): the gap ``g`` is positive when open and
negative when the segment penetrates; the normal force ``F_n >= 0`` is the magnitude of the
push of the object on the phalanx, along the outward normal of the object; a force law's slope
is ``dF_n/dg <= 0`` (the force grows as the gap closes).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from sensgrip.errors import InputError, SolverError
from sensgrip.units import MM, UM


class Pose(enum.IntEnum):
    """Gripping pose (thesis Fig. 1): the phalanges in contact with the object.

    The thesis names three poses; a finger touching with its distal phalanx alone (an object
    away from the palm that the fingertips reach first) is a fourth, :attr:`DISTAL_ONLY`.  Its
    code is 3 so that the thesis's three keep their codes 0, 1, 2; the codes are labels, not an
    order: compare poses by :attr:`stage`.
    """

    NO_CONTACT = 0
    HALF_CONTACT = 1  # proximal phalanx only
    FULL_CONTACT = 2  # proximal and distal phalanx
    DISTAL_ONLY = 3  # distal phalanx only (no name in the thesis)

    @property
    def label(self) -> str:
        """Lower-case name used in files: ``no_contact``, ``half_contact``, ``full_contact``,
        ``distal_only``."""
        return self.name.lower()

    @property
    def stage(self) -> int:
        """How far the grasp has come: 0 no contact, 1 distal only, 2 half, 3 full contact.

        A finger touching with one phalanx has come further than one touching with none, and
        the proximal contact of half contact is the one that takes the finger's free motion
        towards full contact, so distal-only ranks below half contact."""
        return _POSE_STAGE[self]

    @classmethod
    def from_label(cls, label: str) -> "Pose":
        try:
            return cls[label.upper()]
        except KeyError:
            raise InputError(f"pose must be one of {[p.label for p in cls]}, got {label!r}") from None


_POSE_STAGE = {Pose.NO_CONTACT: 0, Pose.DISTAL_ONLY: 1, Pose.HALF_CONTACT: 2, Pose.FULL_CONTACT: 3}
#: stage by pose code (Pose codes are 0..3)
_STAGE_OF_CODE = np.array([_POSE_STAGE[p] for p in sorted(Pose)])


def finger_pose(proximal: np.ndarray, distal: np.ndarray) -> np.ndarray:
    """Pose codes (int64, the shape of the inputs) of fingers whose proximal / distal phalanx is
    in contact (bool arrays)."""
    proximal, distal = np.asarray(proximal, bool), np.asarray(distal, bool)
    return _POSE_OF_CONTACTS[2 * proximal + distal]


#: pose code of (proximal in contact, distal in contact), indexed by 2 * proximal + distal
_POSE_OF_CONTACTS = np.array([Pose.NO_CONTACT, Pose.DISTAL_ONLY, Pose.HALF_CONTACT, Pose.FULL_CONTACT], np.int64)


def gripper_pose(finger_poses: np.ndarray) -> np.ndarray:
    """The pose both fingers have reached: per row (axis 0) the finger pose of least
    :attr:`Pose.stage` over the finger axis (axis 1) [codes, int64]."""
    codes = np.asarray(finger_poses, dtype=np.int64)
    stage = _STAGE_OF_CODE[codes]
    if codes.ndim == 2 and codes.shape[1] == 2:  # two fingers (every result): argmin's pick, in one where
        return np.where(stage[:, 0] <= stage[:, 1], codes[:, 0], codes[:, 1])
    pick = np.argmin(stage, axis=1)
    return np.take_along_axis(codes, pick[:, None], axis=1)[:, 0]


#: default quadratic transition depth b - a of the penalty law [m]; small against the
#: penetrations of interest, large enough to keep Newton's quadratic convergence (assumed).
DEFAULT_TRANSITION = 1.0 * UM
#: largest accepted disk diameter [m]: ten times the thesis's gripper; a larger number is a
#: diameter given in millimetres, which the message says
MAX_DIAMETER = 1.0


@runtime_checkable
class ContactLaw(Protocol):
    """The normal contact law of an object: what the solver needs to know about it.

    Attributes
    ----------
    unilateral : bool
        True: a hard unilateral constraint ``g >= 0`` (the solver adds one Lagrange multiplier
        per contact, the normal force, and runs an active set with touch / lift-off events;
        :meth:`normal_force` is never called).  False: the force is a function of the gap,
        entering the energy; no extra unknowns, no events.
    """

    unilateral: ClassVar[bool]

    def normal_force(self, gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normal force ``F_n(g) >= 0`` [N] and its slope ``dF_n/dg`` [N/m] at gaps ``g`` [m].

        Must be continuous with a continuous slope (Newton needs a C1 force, a C2 energy) and
        zero for open gaps the solver may start from.
        """
        ...

    def describe(self) -> str:
        """A few words for messages and titles."""
        ...


@dataclass(frozen=True, slots=True)
class RigidContact:
    """Rigid, frictionless unilateral contact: ``g >= 0``, ``F_n >= 0``, ``F_n g = 0``."""

    unilateral: ClassVar[bool] = True

    def normal_force(self, gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise SolverError("a rigid contact's normal force is a Lagrange multiplier of the solver, "
                          "not a function of the gap")

    def describe(self) -> str:
        return "rigid"


@dataclass(frozen=True, slots=True)
class PenaltyContact:
    """Compliant object, Appendix A eq 21: :func:`penalty_force` of the penetration ``-g``.

    Parameters
    ----------
    stiffness : float
        Object contact stiffness k [N/m].
    transition : float
        Quadratic transition depth b - a [m].
    """

    stiffness: float
    transition: float = DEFAULT_TRANSITION

    unilateral: ClassVar[bool] = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.stiffness) and self.stiffness > 0):
            raise InputError(f"object stiffness must be positive [N/m] or None for a rigid object, got {self.stiffness!r}")
        if not (math.isfinite(self.transition) and self.transition > 0):
            raise InputError(f"penalty transition depth must be positive [m], got {self.transition!r}")

    def normal_force(self, gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        force, _, slope = penalty_force(-gap, self.stiffness, self.transition)
        return force, -slope  # dF/dg = -dF/d(penetration)

    def describe(self) -> str:
        return f"k = {self.stiffness:.4g} N/m"


@dataclass(frozen=True, slots=True)
class Disk:
    """A disk-shaped object fixed to the ground.

    Parameters
    ----------
    diameter : float
        Disk diameter d [m].
    center : tuple of float or None
        Centre (x, y) [m]; None places it on the centre line touching the palm, the thesis's
        assumptions (symmetric, ``x_obj = 0``; touches the palm, ``y_obj = d/2`` in its frame).
    stiffness : float or None
        Object contact stiffness k of eq 21 [N/m]; None for a rigid object.
    transition : float
        Transition depth b - a of eq 21 [m] (penalty law only).
    law : ContactLaw or None
        Another contact law (leave ``stiffness`` None); None: :class:`RigidContact` or, with a
        ``stiffness``, :class:`PenaltyContact` (eq 21).  Set on construction: after it,
        ``disk.law`` is always the law in force.
    """

    diameter: float
    center: tuple[float, float] | None = None
    stiffness: float | None = None
    transition: float = DEFAULT_TRANSITION
    law: ContactLaw | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.diameter) and self.diameter > 0):
            raise InputError(f"disk diameter must be a positive number [m], got {self.diameter!r}")
        if self.diameter > MAX_DIAMETER:
            raise InputError(f"disk diameter {self.diameter!r} m is over a metre: was it given in mm? (use SI metres)")
        if not (math.isfinite(self.transition) and self.transition > 0):
            raise InputError(f"penalty transition depth must be positive [m], got {self.transition!r}")
        if self.center is not None and (len(self.center) != 2 or not all(math.isfinite(c) for c in self.center)):
            raise InputError(f"disk center must be two finite coordinates [m], got {self.center!r}")
        if self.law is None:
            law: ContactLaw = RigidContact() if self.stiffness is None else PenaltyContact(self.stiffness, self.transition)
            object.__setattr__(self, "law", law)
        elif self.stiffness is not None:
            raise InputError(f"give either a contact law or an eq 21 stiffness, not both (law {self.law!r}, "
                             f"stiffness {self.stiffness!r})")
        elif not isinstance(self.law, ContactLaw):
            raise InputError(f"law must implement sensgrip.mechanics.contact.ContactLaw, got {self.law!r}")

    @property
    def radius(self) -> float:
        """Radius [m]."""
        return 0.5 * self.diameter

    @property
    def centre_xy(self) -> np.ndarray:
        """Centre as an array [m]."""
        return np.array(self.center if self.center is not None else (self.radius, 0.0), dtype=float)

    @property
    def rigid(self) -> bool:
        """Whether the contact is a unilateral constraint (a rigid object)."""
        return self.law.unilateral

    def describe(self) -> str:
        return f"{self.diameter / MM:.2f} mm disk ({self.law.describe()})"


def penalty_force(penetration: np.ndarray, stiffness: float, transition: float,
                  onset: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normal force of the Appendix A eq 21 penalty law, with its energy and slope.

    Parameters
    ----------
    penetration : array
        Penetration x_n (negative gap) [m].
    stiffness : float
        Object stiffness k [N/m].
    transition : float
        b - a [m].
    onset : float
        a [m].

    Returns
    -------
    force : array
        F_n >= 0 [N].
    energy : array
        Stored energy, the integral of F_n over x_n [J].
    slope : array
        dF_n/dx_n [N/m].
    """
    w = transition
    zeta = (np.asarray(penetration, dtype=float) - onset) / w
    inside = (zeta > 0) & (zeta <= 1)
    beyond = zeta > 1
    z_in = np.where(inside, zeta, 0.0)
    z_out = np.where(beyond, zeta, 1.0)
    force = np.where(inside, 0.5 * stiffness * w * z_in**2, 0.0) + np.where(beyond, stiffness * w * (z_out - 0.5), 0.0)
    energy = (np.where(inside, stiffness * w**2 * z_in**3 / 6.0, 0.0)
              + np.where(beyond, stiffness * w**2 * (0.5 * z_out**2 - 0.5 * z_out + 1.0 / 6.0), 0.0))
    slope = np.where(inside, stiffness * z_in, 0.0) + np.where(beyond, stiffness, 0.0)
    return force, energy, slope


def proximal_contact_angle(diameter: float | np.ndarray, palm_half_width: float) -> float | np.ndarray:
    """Proximal angle at which a centred disk touching the palm meets the proximal phalanx.

    Eq 17 of the thesis solved for theta_p: the proximal phalanx is the second tangent from H1
    (the first is the palm), so ``theta_p = 2 atan(d / (2 L0)) - pi/2``.

    Parameters
    ----------
    diameter : float
        d [m].
    palm_half_width : float
        L0 [m].

    Returns
    -------
    float
        theta_p [rad].
    """
    return 2.0 * np.arctan(np.asarray(diameter) / (2.0 * palm_half_width)) - 0.5 * np.pi


def diameter_from_proximal_angle(theta_p: float | np.ndarray, palm_half_width: float) -> float | np.ndarray:
    """Object diameter from the proximal angle at first contact, thesis eq 17.

    ``d = 2 (L0 + L0 cos(pi - theta_p - pi/2)) / sin(pi - theta_p - pi/2)``.

    Parameters
    ----------
    theta_p : float
        Proximal angle at contact [rad].
    palm_half_width : float
        L0 [m].

    Returns
    -------
    float
        d [m].
    """
    phi = np.pi - np.asarray(theta_p) - 0.5 * np.pi
    return 2.0 * (palm_half_width + palm_half_width * np.cos(phi)) / np.sin(phi)


def distal_contact_flexion(diameter: float | np.ndarray, palm_half_width: float,
                           proximal_length: float) -> float | np.ndarray:
    """Relative flexion theta_d at which the distal phalanx meets the disk, proximal in contact.

    The distal phalanx is the second tangent from H5, whose tangent length is L1 - L0, so
    ``theta_d = pi - 2 atan(d / (2 (L1 - L0)))`` (``docs/linkage-topology.md``).
    """
    return np.pi - 2.0 * np.arctan(np.asarray(diameter) / (2.0 * (proximal_length - palm_half_width)))
