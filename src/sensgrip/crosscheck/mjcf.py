"""A sensgrip design written as a MuJoCo model (MJCF text), built independently of sensgrip's solver.

Nothing here imports :mod:`sensgrip.mechanics` or MuJoCo: the model is generated from the
design's data alone (bodies, hinges, slider, contact segments), so that MuJoCo's kinematics,
springs and collision geometry check sensgrip's own compilation of the same data.

The model
---------
* Both fingers: the design describes the right finger; the left one is its mirror image
  about ``y = 0`` (every point ``(x, y) -> (x, -y)``), bodies named ``<body>_r`` / ``<body>_l``.
* Every body frame sits at the world origin in the as-built pose, so a hinge's joint position
  in its child body's frame is simply its as-built world position, and ``qpos = 0`` *is* the
  as-built pose.
* A spanning tree of the hinge graph, found by breadth-first search from the world (ground),
  becomes MuJoCo's kinematic tree.  The slider is a child of the world on a ``slide`` joint
  along the design's slider direction (its ``qpos`` is X [m]).  Tree hinges are ``hinge``
  joints about +z with ``stiffness`` = the hinge's stiffness and ``springref = 0`` (the
  as-built, stress-free pose).
* Hinges not in the tree (*cut* hinges) close the loops: a ``connect`` equality at the hinge
  point, plus a fixed tendon carrying the cut hinge's torsion spring.  In the plane every
  hinge axis is +z, so a body's absolute rotation is the sum of the hinge angles on its tree
  path and the cut hinge's relative rotation ``theta_b - theta_a`` is a fixed tendon with
  coefficients +1 / -1 on those joints; tendon ``stiffness`` = the hinge stiffness with
  rest length 0 gives exactly ``0.5 k (theta_b - theta_a)^2``.
* The disk is a sphere of radius ``R - rho`` in the plane ``z = 0``, each contact segment a
  capsule of radius ``rho`` along the segment: MuJoCo's sphere-capsule distance is then
  ``|c - closest point of the segment| - R``, the planar disk-to-segment gap sensgrip uses,
  computed in closed form (no iterative convex collision, hence exact to rounding).  Each
  capsule-disk pair is an explicit ``<pair>`` with ``condim = 1`` (frictionless, as sensgrip's
  contact); all other collisions are off (the links overlap in the plane).  How the pair's
  ``margin``/``gap`` are set depends on the use (see :func:`build_mjcf`).
* Gravity is off (sensgrip's statics have none).  Masses only matter for MuJoCo's dynamics
  (:mod:`sensgrip.crosscheck.relax`); statics never see them.
"""

from __future__ import annotations

from dataclasses import dataclass

from sensgrip.design.model import GROUND, SLIDER, GripperDesign
from sensgrip.errors import DesignError
from sensgrip.mechanics.linkage import breadth_first_tree
from sensgrip.validation import require_non_negative, require_positive

#: finger suffixes: right (as described) and left (mirrored about y = 0)
FINGERS = ("r", "l")
#: radius rho of the contact capsules [m]; any value below the disk radius gives the same gap
#: because the sphere is shrunk by the same amount (see module docstring)
CAPSULE_RADIUS = 1e-4
#: mass given to every moving body [kg]; order of a printed link (assumed: statics ignore it)
LINK_MASS = 0.01
#: rotational inertia about z given to every moving body [kg m^2] (a 0.01 kg, ~50 mm link)
LINK_INERTIA = 2e-6


@dataclass(frozen=True, slots=True)
class CutHinge:
    """A hinge that closes a loop: a ``connect`` equality plus a tendon spring.

    Attributes
    ----------
    name : str
        ``"<hinge>_<finger>"`` (also the names of the equality and the tendon).
    body_a, body_b : str
        MuJoCo body names (``"world"`` for ground).
    stiffness : float
        Torsion stiffness [N m/rad].
    """

    name: str
    body_a: str
    body_b: str
    stiffness: float


@dataclass(frozen=True, slots=True)
class ContactGeom:
    """A contact segment as a capsule geom.

    Attributes
    ----------
    geom : str
        MuJoCo geom name (``"contact<j>_<finger>"``).
    body : str
        MuJoCo body carrying it.
    finger : str
        ``"r"`` or ``"l"``.
    index : int
        Index of the segment in ``design.contacts``.
    """

    geom: str
    body: str
    finger: str
    index: int


@dataclass(frozen=True, slots=True)
class MjcfModel:
    """The MJCF text of a design and the names the solvers need to read it back.

    Attributes
    ----------
    xml : str
        The MJCF document.
    slide_joint : str
        Name of the slider's slide joint (qpos = X [m]).
    hinge_joints : tuple of str
        Tree hinge joints (``"<hinge>_<finger>"``).
    cut_hinges : tuple of CutHinge
        Loop-closing hinges.
    contacts : tuple of ContactGeom
        Contact capsules (empty without a disk).
    disk_geom : str or None
        Name of the disk sphere geom.
    actuator : str
        Name of the slider's position servo.
    """

    xml: str
    slide_joint: str
    hinge_joints: tuple[str, ...]
    cut_hinges: tuple[CutHinge, ...]
    contacts: tuple[ContactGeom, ...]
    disk_geom: str | None
    actuator: str


def _mirror(p: tuple[float, float], finger: str) -> tuple[float, float]:
    return (p[0], p[1]) if finger == "r" else (p[0], -p[1])


def _f(v: float) -> str:
    """A number written so that it reads back as the same float64 (repr is round-trip exact)."""
    return repr(float(v))


def build_mjcf(design: GripperDesign, disk_center: tuple[float, float] | None = None,
               disk_radius: float | None = None, *, contact_margin: float = 1.0,
               contact_gap: float | None = None, servo_kp: float = 0.0, joint_damping: float = 0.0,
               slide_damping: float = 0.0, timestep: float = 1e-3, solref: tuple[float, float] = (0.02, 1.0),
               solimp: tuple[float, float, float] = (0.9, 0.95, 0.001)) -> MjcfModel:
    """Write ``design`` (both fingers) and an optional disk as an MJCF model.

    Parameters
    ----------
    design : GripperDesign
        The gripper design (right finger described).
    disk_center : tuple of float or None
        Disk centre (x, y) [m]; None for no object.
    disk_radius : float or None
        Disk radius R [m]; required with ``disk_center``.
    contact_margin : float
        Pair margin [m]: MuJoCo reports a capsule-disk contact (with its distance) only below
        this distance.  The static solver sets it large so every gap is always reported.
    contact_gap : float or None
        Pair gap [m]: contacts with distance above ``margin - gap`` are reported but carry no
        constraint.  None sets it equal to the margin (reported, never active: the static
        solver imposes contacts itself); 0 lets MuJoCo's solver act at ``dist < margin``.
    servo_kp : float
        Gain of the slider's position actuator [N/m] (0: the actuator is inert).
    joint_damping : float
        Viscous damping of every hinge [N m s/rad], for dynamic relaxation.
    slide_damping : float
        Viscous damping of the slide joint [N s/m], for dynamic relaxation.
    timestep : float
        Integration step [s] (dynamics only).
    solref, solimp : tuple of float
        MuJoCo's constraint softness, applied to the loop closures and contacts (dynamics only).

    Returns
    -------
    MjcfModel

    Raises
    ------
    DesignError
        A body is connected to neither ground nor slider.
    """
    owner = f"MJCF of design {design.name!r}"
    require_non_negative(owner, "contact_margin", contact_margin, "m")
    require_non_negative(owner, "servo_kp", servo_kp, "N/m")
    require_non_negative(owner, "joint_damping", joint_damping, "N m s/rad")
    require_non_negative(owner, "slide_damping", slide_damping, "N s/m")
    require_positive(owner, "timestep", timestep, "s")
    if (disk_center is None) != (disk_radius is None):
        raise DesignError(f"{owner}: disk_center and disk_radius go together, got {disk_center!r}, {disk_radius!r}")
    if disk_radius is not None:
        require_positive(owner, "disk_radius", disk_radius, "m")
        if disk_radius <= 2 * CAPSULE_RADIUS:
            raise DesignError(f"{owner}: disk_radius must exceed {2 * CAPSULE_RADIUS} m (the capsule radius), "
                              f"got {disk_radius!r}")
    gap = contact_margin if contact_gap is None else contact_gap

    def node(body: str, finger: str) -> str:
        if body == GROUND:
            return "world"
        return SLIDER if body == SLIDER else f"{body}_{finger}"

    # Hinges of both fingers: (name, node_a, node_b, position, stiffness).
    hinges = [(f"{h.name}_{f}", node(h.bodies[0], f), node(h.bodies[1], f), _mirror(h.position, f), h.stiffness)
              for f in FINGERS for h in design.hinges]
    # Spanning tree by breadth-first search from the world; the slider hangs from the world.
    tree = breadth_first_tree([(a, b) for _, a, b, _, _ in hinges], ("world", SLIDER))
    parent: dict[str, tuple[str, int]] = {SLIDER: ("world", -1), **tree}
    children: dict[str, list[tuple[str, int]]] = {"world": [(SLIDER, -1)]}
    for body, (cur, i) in tree.items():
        children.setdefault(cur, []).append((body, i))
    in_tree = {i for _, i in tree.values()}
    bodies = [f"{b}_{f}" for f in FINGERS for b in design.bodies]
    missing = sorted(set(bodies) - set(tree))
    if missing:
        raise DesignError(f"{owner}: bodies {missing} are connected to neither ground nor slider")

    def path_joints(body: str) -> list[int]:
        """Tree hinges from the world to ``body`` (the slide joint carries no rotation)."""
        out = []
        while body not in ("world", SLIDER):
            body, i = parent[body][0], parent[body][1]
            out.append(i)
            if body == SLIDER:
                break
        return out

    # Geometry carried by each body: its points (for the inertial centre) and contact capsules.
    body_points: dict[str, list[tuple[float, float]]] = {
        f"{b}_{f}": [_mirror(design.points[p], f) for p in pts] for f in FINGERS for b, pts in design.bodies.items()}
    contacts = [ContactGeom(geom=f"contact{j}_{f}", body=f"{c.body}_{f}", finger=f, index=j)
                for f in FINGERS for j, c in enumerate(design.contacts)] if disk_center is not None else []
    capsules: dict[str, list[str]] = {}
    for cg in contacts:
        seg = design.contacts[cg.index]
        (x1, y1), (x2, y2) = _mirror(seg.start, cg.finger), _mirror(seg.end, cg.finger)
        capsules.setdefault(cg.body, []).append(
            f'<geom name="{cg.geom}" type="capsule" size="{_f(CAPSULE_RADIUS)}" '
            f'fromto="{_f(x1)} {_f(y1)} 0 {_f(x2)} {_f(y2)} 0" contype="0" conaffinity="0"/>')

    ux, uy = design.slider.direction
    lines = [f'<mujoco model="{design.name}">',
             '  <compiler angle="radian" autolimits="true"/>',
             f'  <option timestep="{_f(timestep)}" gravity="0 0 0" jacobian="dense" integrator="implicitfast"/>',
             '  <worldbody>']
    if disk_center is not None:
        lines.append(f'    <geom name="disk" type="sphere" size="{_f(disk_radius - CAPSULE_RADIUS)}" '
                     f'pos="{_f(disk_center[0])} {_f(disk_center[1])} 0" contype="0" conaffinity="0"/>')

    def emit(body: str, depth: int) -> None:
        pad = "  " * (depth + 2)
        for child, i in children.get(body, []):
            lines.append(f'{pad}<body name="{child}" pos="0 0 0">')
            if child == SLIDER:
                lines.append(f'{pad}  <joint name="slide" type="slide" axis="{_f(ux)} {_f(uy)} 0" '
                             f'damping="{_f(slide_damping)}"/>')
                lines.append(f'{pad}  <inertial pos="0 0 0" mass="{_f(LINK_MASS)}" diaginertia="{_f(LINK_INERTIA)} '
                             f'{_f(LINK_INERTIA)} {_f(LINK_INERTIA)}"/>')
            else:
                name, _, _, (px, py), k = hinges[i]
                lines.append(f'{pad}  <joint name="{name}" type="hinge" axis="0 0 1" pos="{_f(px)} {_f(py)} 0" '
                             f'stiffness="{_f(k)}" springref="0" damping="{_f(joint_damping)}"/>')
                pts = body_points[child]
                cx, cy = sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts)
                lines.append(f'{pad}  <inertial pos="{_f(cx)} {_f(cy)} 0" mass="{_f(LINK_MASS)}" '
                             f'diaginertia="{_f(LINK_INERTIA)} {_f(LINK_INERTIA)} {_f(LINK_INERTIA)}"/>')
                lines.extend(f"{pad}  {g}" for g in capsules.get(child, []))
            emit(child, depth + 1)
            lines.append(f"{pad}</body>")

    emit("world", 0)
    lines.append("  </worldbody>")

    cut_index = [i for i in range(len(hinges)) if i not in in_tree]
    cut = [CutHinge(name=hinges[i][0], body_a=hinges[i][1], body_b=hinges[i][2], stiffness=hinges[i][4])
           for i in cut_index]
    sr = f'solref="{_f(solref[0])} {_f(solref[1])}" solimp="{" ".join(_f(v) for v in solimp)}"'
    if cut:
        lines.append("  <equality>")
        for ch, i in zip(cut, cut_index, strict=True):
            a, b = (ch.body_a, ch.body_b) if ch.body_a != "world" else (ch.body_b, ch.body_a)
            px, py = hinges[i][3]
            second = "" if b == "world" else f' body2="{b}"'
            lines.append(f'    <connect name="{ch.name}" body1="{a}"{second} anchor="{_f(px)} {_f(py)} 0" {sr}/>')
        lines.append("  </equality>")
        lines.append("  <tendon>")
        for ch in cut:
            coef: dict[int, float] = {}
            for body, sign in ((ch.body_b, 1.0), (ch.body_a, -1.0)):
                if body == "world":
                    continue
                for j in path_joints(body):
                    coef[j] = coef.get(j, 0.0) + sign
            terms = [(hinges[j][0], c) for j, c in sorted(coef.items()) if c != 0.0]
            lines.append(f'    <fixed name="{ch.name}" stiffness="{_f(ch.stiffness)}" springlength="0">')
            lines.extend(f'      <joint joint="{jn}" coef="{_f(c)}"/>' for jn, c in terms)
            lines.append("    </fixed>")
        lines.append("  </tendon>")
    if contacts:
        lines.append("  <contact>")
        for cg in contacts:
            lines.append(f'    <pair name="pair_{cg.geom}" geom1="{cg.geom}" geom2="disk" condim="1" '
                         f'margin="{_f(contact_margin)}" gap="{_f(gap)}" {sr}/>')
        lines.append("  </contact>")
    lines.append("  <actuator>")
    lines.append(f'    <position name="drive" joint="slide" kp="{_f(servo_kp)}" ctrlrange="{_f(-design.slider.stroke)} '
                 f'{_f(design.slider.stroke)}"/>')
    lines.append("  </actuator>")
    lines.append("</mujoco>")
    tree = tuple(hinges[i][0] for i in sorted(in_tree))
    return MjcfModel(xml="\n".join(lines) + "\n", slide_joint="slide", hinge_joints=tree, cut_hinges=tuple(cut),
                     contacts=tuple(contacts), disk_geom="disk" if disk_center is not None else None,
                     actuator="drive")
