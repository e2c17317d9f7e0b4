"""Frozen, self-validating parameter types of a gripper design.

A design describes ONE finger of a planar linkage (rigid bodies joined by flexure hinges that
act as torsion springs) plus the shared slider; the second finger is its mirror image about the
centre line ``y = 0``.  All values are SI (m, rad, N m/rad, Pa); files hold millimetres and
convert in :mod:`sensgrip.design.loader`.

Frame (``docs/linkage-topology.md``): x normal to the palm, pointing from the palm towards the
object; y lateral, centre line ``y = 0``; the described finger is the right one (``y > 0``);
positions are the as-built pose (slider at ``X = 0``).

Roles.  The solver never reads a body, hinge or contact *name*: which phalanx a contact surface
belongs to is its declared :class:`PhalanxRole` (``role`` in the file), and the phalanx axes
that define the reported angles are the ``[phalanges]`` section.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from functools import partial

from sensgrip import validation
from sensgrip.errors import DesignError

#: names of the two bodies every design has; they carry no angle coordinate
GROUND = "ground"
SLIDER = "slider"


class PhalanxRole(enum.StrEnum):
    """The phalanx a contact surface belongs to, one per key of the ``[phalanges]`` section.

    The gripping pose (thesis Fig. 1) is defined by roles: half contact is the proximal
    phalanx on the object, full contact both.  A StrEnum, so ``role == "proximal"`` holds.
    """

    PROXIMAL = "proximal"
    DISTAL = "distal"


#: the phalanx roles in the order of the per-phalanx result axes (proximal 0, distal 1)
PHALANX_ROLES: tuple[PhalanxRole, ...] = (PhalanxRole.PROXIMAL, PhalanxRole.DISTAL)


# Design parameters are checked by the one validation module (sensgrip.validation); a bad value
# in a design is a DesignError (the file or parameter is wrong), hence the bound error type.
#: raise :class:`DesignError` unless a value is a positive finite real number (numpy scalars
#: accepted, bools refused); returns it as a float
require_positive = partial(validation.require_positive, error=DesignError)
#: raise :class:`DesignError` unless a value is a pair of finite real coordinates [m]
_require_point = partial(validation.require_point, unit="m", error=DesignError)


@dataclass(frozen=True, slots=True)
class Material:
    """Elastic material of the flexure leaves.

    Parameters
    ----------
    name : str
        Human-readable name.
    youngs_modulus : float
        Young's modulus E [Pa].
    yield_strength : float
        Yield (0.2 % proof) strength [Pa].
    source : str
        Where the numbers come from.
    """

    name: str
    youngs_modulus: float
    yield_strength: float
    source: str = ""

    def __post_init__(self) -> None:
        require_positive(f"material {self.name!r}", "youngs_modulus", self.youngs_modulus, "Pa")
        require_positive(f"material {self.name!r}", "yield_strength", self.yield_strength, "Pa")


@dataclass(frozen=True, slots=True)
class CrossFlexure:
    """Geometry of a triple cross-flexure hinge (thesis Fig. 4, ch. 6 eqs 14-15).

    Parameters
    ----------
    length : float
        Leaf length L [m].
    height : float
        Total leaf height h (two outer leaves h/4 each, inner leaf h/2) [m].
    thickness : float
        Leaf thickness t [m].
    leaf_angle : float
        Angle alpha between the crossing leaves [rad].
    """

    length: float
    height: float
    thickness: float
    leaf_angle: float = math.pi / 3.0

    def __post_init__(self) -> None:
        for name, unit in (("length", "m"), ("height", "m"), ("thickness", "m"), ("leaf_angle", "rad")):
            require_positive("cross flexure", name, getattr(self, name), unit)


@dataclass(frozen=True, slots=True)
class Hinge:
    """A revolute flexure hinge modelled as a torsion spring (pseudo-rigid-body model).

    Parameters
    ----------
    name : str
        Hinge name, also the name of its point (e.g. ``"H1"``).
    bodies : tuple of str
        The two bodies it joins (``"ground"`` and ``"slider"`` allowed).
    position : tuple of float
        As-built position (x, y) [m].
    stiffness : float
        Rotational stiffness [N m/rad], >= 0 (0: a free pin); the spring is stress-free in the
        as-built pose.  A linkage whose free pins leave a motion that bends no spring is refused
        when it is compiled (``sensgrip.mechanics.linkage``).
    flexure : CrossFlexure or None
        Leaf geometry when the stiffness follows from eq 14; None for a direct stiffness.
    orientation : str
        Body whose axis the hinge is parallel to (thesis Table 4), for drawings and reports.
    published_stiffness : float or None
        Stiffness the source publishes [N m/rad], kept to check the formula against it.
    source : str
        Where the numbers come from.
    """

    name: str
    bodies: tuple[str, str]
    position: tuple[float, float]
    stiffness: float
    flexure: CrossFlexure | None = None
    orientation: str = ""
    published_stiffness: float | None = None
    source: str = ""

    def __post_init__(self) -> None:
        owner = f"hinge {self.name!r}"
        if len(self.bodies) != 2 or self.bodies[0] == self.bodies[1]:
            raise DesignError(f"{owner}: bodies must name two different bodies, got {self.bodies!r}")
        _require_point(owner, "position", self.position)
        if isinstance(self.stiffness, bool) or not (isinstance(self.stiffness, (int, float))
                                                    and math.isfinite(self.stiffness) and self.stiffness >= 0):
            raise DesignError(f"{owner}: stiffness must be a finite number >= 0 [N m/rad] (0 for a free pin), "
                              f"got {self.stiffness!r}")


@dataclass(frozen=True, slots=True)
class Slider:
    """The driven slider: a body that translates along ``direction`` by X (X > 0 closes).

    Parameters
    ----------
    direction : tuple of float
        Unit vector of the slider motion for increasing X, in the finger frame.
    stroke : float
        Largest admissible X [m].
    """

    direction: tuple[float, float]
    stroke: float

    def __post_init__(self) -> None:
        _require_point("slider", "direction", self.direction)
        norm = math.hypot(*self.direction)
        if abs(norm - 1.0) > 1e-9:
            raise DesignError(f"slider: direction must be a unit vector, got {self.direction!r} (norm {norm:.6g})")
        if abs(self.direction[1]) > 1e-12:
            raise DesignError(
                "slider: direction must lie along the centre line (y component 0) so that the mirrored "
                f"finger shares it, got {self.direction!r}"
            )
        require_positive("slider", "stroke", self.stroke, "m")


@dataclass(frozen=True, slots=True)
class ContactSegment:
    """A straight contact surface of a phalanx, from point ``start`` to point ``end``.

    Parameters
    ----------
    name : str
        A label for messages and results (any text: the solver keys on ``role``).
    body : str
        Body that carries the surface.
    start, end : tuple of float
        As-built end points [m].
    role : PhalanxRole or str
        The phalanx the surface belongs to (``"proximal"`` or ``"distal"``); its body must be
        the body of that phalanx in :attr:`GripperDesign.proximal` / ``distal``.
    """

    name: str
    body: str
    start: tuple[float, float]
    end: tuple[float, float]
    role: PhalanxRole

    def __post_init__(self) -> None:
        owner = f"contact {self.name!r}"
        try:
            object.__setattr__(self, "role", PhalanxRole(self.role))
        except ValueError:
            raise DesignError(f"{owner}: role must be one of {[r.value for r in PhalanxRole]}, "
                              f"got {self.role!r}") from None
        _require_point(owner, "start", self.start)
        _require_point(owner, "end", self.end)
        if math.dist(self.start, self.end) <= 0:
            raise DesignError(f"{owner}: start and end coincide at {self.start!r}; the segment needs a length")

    @property
    def length(self) -> float:
        """Segment length [m]."""
        return math.dist(self.start, self.end)


@dataclass(frozen=True, slots=True)
class Phalanx:
    """Axis of a phalanx used to report its angle: the line from ``start`` to ``end`` on ``body``."""

    body: str
    start: tuple[float, float]
    end: tuple[float, float]


@dataclass(frozen=True, slots=True)
class GripperDesign:
    """A complete gripper design (one finger described, mirrored about y = 0).

    Parameters
    ----------
    name : str
        Preset or file name.
    description : str
        One line.
    material : Material or None
        Flexure material; None when the design file has no ``[material]``, which only leaf
        geometry (eq 14) and the design check's stress figures need: a hinge with leaf
        geometry then is refused.
    bodies : dict of str to tuple of str
        Rigid bodies (ground and slider excluded) -> names of the points they carry.
    points : dict of str to tuple of float
        Named as-built points [m].
    hinges : tuple of Hinge
        Flexure hinges.
    slider : Slider
        The driven slider.
    contacts : tuple of ContactSegment
        Surfaces that may touch the object.
    proximal, distal : Phalanx
        Axes that define theta_p (absolute angle of the proximal axis from +x) and theta_d
        (theta_p minus the absolute angle of the distal axis: the relative flexion at H5).
    palm_half_width : float
        L0: distance from the centre line to the proximal base hinge [m] (Table 1).
    sources : dict of str to str
        Provenance notes (geometry fit, tables).
    """

    name: str
    description: str
    material: Material | None
    bodies: dict[str, tuple[str, ...]]
    points: dict[str, tuple[float, float]]
    hinges: tuple[Hinge, ...]
    slider: Slider
    contacts: tuple[ContactSegment, ...]
    proximal: Phalanx
    distal: Phalanx
    palm_half_width: float
    sources: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        owner = f"design {self.name!r}"
        known = set(self.bodies) | {GROUND, SLIDER}
        if GROUND in self.bodies or SLIDER in self.bodies:
            raise DesignError(f"{owner}: 'ground' and 'slider' are implicit and must not be listed as bodies")
        if self.material is not None and not isinstance(self.material, Material):
            raise DesignError(f"{owner}: material must be a Material or None, got {type(self.material).__name__}")
        if self.material is None:
            leafy = [h.name for h in self.hinges if h.flexure is not None]
            if leafy:
                raise DesignError(f"{owner}: hinges {leafy} have leaf geometry, whose stiffness (eq 14) needs the "
                                  "Young's modulus of a [material], and the design gives none")
        names = [h.name for h in self.hinges]
        if len(set(names)) != len(names):
            raise DesignError(f"{owner}: hinge names must be unique, got {names!r}")
        for hinge in self.hinges:
            for body in hinge.bodies:
                if body not in known:
                    raise DesignError(f"{owner}: hinge {hinge.name!r} joins unknown body {body!r}; known: {sorted(known)}")
        for c in self.contacts:
            if c.body not in self.bodies:
                raise DesignError(f"{owner}: contact {c.name!r} is on unknown body {c.body!r}")
        for label, ph in (("proximal", self.proximal), ("distal", self.distal)):
            if ph.body not in self.bodies:
                raise DesignError(f"{owner}: {label} phalanx body {ph.body!r} is not a body of the design")
        for c in self.contacts:
            if c.body != self.phalanx(c.role).body:
                raise DesignError(
                    f"{owner}: contact {c.name!r} has role {c.role.value!r} but lies on body {c.body!r}, while the "
                    f"{c.role.value} phalanx of [phalanges] is body {self.phalanx(c.role).body!r}")
        if not any(SLIDER in h.bodies for h in self.hinges):
            raise DesignError(f"{owner}: no hinge connects to the slider, so the linkage cannot be driven")
        require_positive(owner, "palm_half_width", self.palm_half_width, "m")

    def phalanx(self, role: PhalanxRole | str) -> Phalanx:
        """The phalanx axis of ``role`` (``[phalanges]`` of the design file)."""
        return self.proximal if PhalanxRole(role) is PhalanxRole.PROXIMAL else self.distal

    def hinge(self, name: str) -> Hinge:
        """Return the hinge called ``name``."""
        for h in self.hinges:
            if h.name == name:
                return h
        raise DesignError(f"design {self.name!r} has no hinge {name!r}; hinges: {[h.name for h in self.hinges]}")
