"""Compile a :class:`GripperDesign` into a :class:`Mechanism` the solver can evaluate fast.

Coordinates.  Every rigid body ``k`` gets one coordinate, its rotation ``delta_k`` away from
the as-built pose [rad].  Ground and slider carry none: ground is fixed, the slider translates
by ``X`` along its direction ``u``.  A spanning forest of the hinge graph, rooted at ground and
slider, places every body: a point P of body ``b`` sits at

    p(P) = J_root + X * s * u + sum_k R(delta_k) S_k,

where the sum runs over the bodies on the tree path from the root to ``b`` and ``S_k`` are
as-built vectors from each body's tree joint to the next joint (or to P).  Hinges not in the
tree are *cut joints*; each gives the loop-closure constraint ``p_a(H) - p_b(H) = 0`` (2 rows),
with the same representation (difference of the two chains).

Because each term is linear in ``(cos delta_k, sin delta_k)``, values, Jacobians and the
(diagonal!) Hessians of all tracked vectors come from a few array products, batched over any
number of configurations: this is what makes a 401-step sweep cost milliseconds.

Springs.  Hinge h between bodies a and b stores ``0.5 k_h (delta_b - delta_a)^2`` (stress-free
as built); the energy is ``0.5 delta^T K delta`` with a constant matrix K.

Joints.  Every hinge is a revolute pin with a linear torsion spring; where another joint type
would go (data, chains, closures, energy) is in ``docs/extending-mechanics.md``.  Nothing here
reads a body, hinge or contact name: contacts keep their declared order and role.

Mirroring.  The design describes the right finger; the mechanism holds both fingers, the left
one mirrored about ``y = 0``.  Bodies are named ``<body>.<finger>`` with finger ``r`` or ``l``.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from sensgrip.design.model import GROUND, PHALANX_ROLES, SLIDER, GripperDesign, PhalanxRole
from sensgrip.errors import DesignError

FINGERS = ("r", "l")  #: finger suffixes: right (as described) and left (mirrored)


@dataclass(frozen=True, slots=True)
class VectorExprs:
    """A stack of tracked 2-vectors ``v_e = base_e + X xcoef_e u + sum_k R(delta_k) S[k, e]``.

    Attributes
    ----------
    base : ndarray, shape (E, 2)
        Constant part [m].
    xcoef : ndarray, shape (E,)
        Multiplier of ``X u`` (+1 for points carried by the slider, differences can give -1).
    s : ndarray, shape (nb, E, 2)
        As-built chain vectors [m].
    """

    base: np.ndarray
    xcoef: np.ndarray
    s: np.ndarray
    #: contiguous copies for :func:`evaluate`: x and y parts of ``s`` (nb, E) and of ``base`` (E,);
    #: for :func:`evaluate_complex`, ``s`` and ``base`` as complex numbers x + iy, ``s`` both
    #: (nb, E) and transposed (E, nb)
    sx: np.ndarray = field(init=False, repr=False, compare=False)
    sy: np.ndarray = field(init=False, repr=False, compare=False)
    sz: np.ndarray = field(init=False, repr=False, compare=False)
    sz_t: np.ndarray = field(init=False, repr=False, compare=False)
    base_z: np.ndarray = field(init=False, repr=False, compare=False)
    base_x: np.ndarray = field(init=False, repr=False, compare=False)
    base_y: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "sx", np.ascontiguousarray(self.s[..., 0]))
        object.__setattr__(self, "sy", np.ascontiguousarray(self.s[..., 1]))
        sz = self.s[..., 0] + 1j * self.s[..., 1]
        object.__setattr__(self, "sz", np.ascontiguousarray(sz))
        object.__setattr__(self, "sz_t", np.ascontiguousarray(sz.T))
        object.__setattr__(self, "base_z", self.base[:, 0] + 1j * self.base[:, 1])
        object.__setattr__(self, "base_x", np.ascontiguousarray(self.base[:, 0]))
        object.__setattr__(self, "base_y", np.ascontiguousarray(self.base[:, 1]))

    @property
    def n(self) -> int:
        return self.base.shape[0]

    def concat(self, other: "VectorExprs") -> "VectorExprs":
        """This stack followed by ``other``'s (evaluated together, sliced apart by column)."""
        return VectorExprs(np.concatenate([self.base, other.base]), np.concatenate([self.xcoef, other.xcoef]),
                           np.concatenate([self.s, other.s], axis=1))


@dataclass(frozen=True, slots=True)
class ContactSpec:
    """A compiled contact segment: start/end tracked points, its body, finger, role and object side."""

    name: str
    role: PhalanxRole  # the phalanx it belongs to (design file); the solver never reads ``name``
    finger: str
    body: int
    start_expr: int  # index into Mechanism.points
    bodies: np.ndarray  # bodies the gap depends on (start point chain and own body)
    body_pos: int  # position of ``body`` in ``bodies``
    length: float  # [m]
    e0: np.ndarray  # as-built unit direction start->end
    side: float  # +1/-1: object side is sign * rot(-90 deg) of the direction


@dataclass(frozen=True, slots=True)
class Mechanism:
    """Both fingers of a design, compiled for batched evaluation (see module docstring)."""

    design: GripperDesign
    body_names: tuple[str, ...]
    finger_of_body: np.ndarray  # (nb,) index into FINGERS
    spring_matrix: np.ndarray  # (nb, nb) [N m/rad]
    hinge_names: tuple[str, ...]  # "<hinge>.<finger>"
    hinge_bodies: np.ndarray  # (nh, 2) body index or -1 (ground/slider)
    hinge_stiffness: np.ndarray  # (nh,)
    constraints: VectorExprs  # cut-joint loop closures, E = n_cut
    constraint_finger: np.ndarray  # (n_cut,)
    points: VectorExprs  # tracked points: every named point of every body, per finger
    contact_starts: VectorExprs  # the start point of each contact segment (subset of points)
    #: constraints then contact starts, evaluated in one pass by the solver (columns sliced apart)
    kkt_exprs: VectorExprs
    contact_body: np.ndarray  # (nc,)
    contact_e0: np.ndarray  # (nc, 2)
    contact_side: np.ndarray  # (nc,)
    contact_length: np.ndarray  # (nc,)
    #: 0/1 masks of the contact derivatives over all bodies: own body (1, nc, nb), diagonal
    #: (1, 1, nb, nb), own-body pair (1, nc, nb, nb)
    contact_masks: tuple[np.ndarray, np.ndarray, np.ndarray]
    #: (nc, nb) float one-hot of each contact's own body (the first mask as numbers)
    contact_onehot: np.ndarray
    #: (nc,) complex: the as-built direction e0 and the factor -i side that turns a direction
    #: into the normal towards the object (``contact_e0`` and ``contact_side`` as complex numbers)
    contact_e0z: np.ndarray
    contact_nz: np.ndarray
    point_names: tuple[str, ...]  # "<point>.<finger>"
    contacts: tuple[ContactSpec, ...]
    slider_direction: np.ndarray  # (2,)
    proximal_body: tuple[int, int]  # per finger
    distal_body: tuple[int, int]
    fingers: tuple[str, ...]  # finger names held (("r", "l") or ("r",) for a symmetric model)
    dof_per_finger: int  # degrees of freedom of one finger at a fixed slider position
    contact_finger: np.ndarray  # (nc,) finger index of each contact
    contact_role: np.ndarray  # (nc,) index into PHALANX_ROLES of each contact (proximal 0, distal 1)
    theta_p0: float  # as-built absolute angle of the proximal axis [rad]
    theta_d0: float  # as-built relative flexion theta_p - distal axis angle [rad]
    #: (2, nf) the proximal and the distal body of each finger, and (nf,) +1 for the right finger,
    #: -1 for the left (its angles are read in its mirrored frame): ``proximal_body``,
    #: ``distal_body`` and ``fingers`` as the arrays :func:`finger_angles` gathers with (once, at
    #: compile time, not at every event and result)
    angle_bodies: np.ndarray
    finger_sign: np.ndarray

    @property
    def multiplicity(self) -> int:
        """Fingers each modelled finger stands for: 2 in a symmetric one-finger model, else 1."""
        return len(FINGERS) // len(self.fingers)

    @property
    def n_bodies(self) -> int:
        return len(self.body_names)

    @property
    def n_constraints(self) -> int:
        return 2 * self.constraints.n

    def point_index(self, name: str) -> int:
        """Index of tracked point ``"<point>.<finger>"``."""
        try:
            return self.point_names.index(name)
        except ValueError:
            raise DesignError(f"no tracked point {name!r}; known: {self.point_names}") from None


def _mirror(p: tuple[float, float] | np.ndarray, finger: str) -> np.ndarray:
    v = np.asarray(p, dtype=float)
    return v if finger == "r" else np.array([v[0], -v[1]])


def compile_mechanism(design: GripperDesign, fingers: tuple[str, ...] = FINGERS,
                      left: GripperDesign | None = None) -> Mechanism:
    """Build the :class:`Mechanism` of ``design`` with the given fingers.

    The steps, each a helper below: the hinges of every finger (:func:`_finger_hinges`), a
    spanning forest rooted at ground and slider (:func:`_spanning_forest`), the loop closures
    at the cut joints (:func:`_loop_closures`), the tracked points, the spring matrix
    (:func:`_spring_matrix`), the contact segments (:func:`_compile_contacts`) and the
    as-built phalanx angles (:func:`_phalanx_angles`).

    Parameters
    ----------
    design : GripperDesign
    fingers : tuple of str
        ``("r", "l")`` for both fingers; ``("r",)`` for the right finger alone, which stands for
        both when gripper and object are symmetric (forces are then doubled by the solver).
    left : GripperDesign or None
        A different design for the left finger (before mirroring), e.g. the right design with
        print tolerances applied; it must have the same bodies, hinges and contacts.  None
        mirrors ``design`` itself.

    Raises
    ------
    DesignError
        A body is not connected to ground or slider, or the loops leave the finger with no
        or too many degrees of freedom for a quasi-static solve.
    """
    if not fingers or any(f not in FINGERS for f in fingers) or len(set(fingers)) != len(fingers):
        raise DesignError(f"fingers must be distinct names from {FINGERS}, got {fingers!r}")
    per_finger = {"r": design, "l": left if left is not None else design}
    if left is not None and (list(left.bodies) != list(design.bodies)
                             or [h.name for h in left.hinges] != [h.name for h in design.hinges]
                             or [(c.name, c.role) for c in left.contacts] != [(c.name, c.role) for c in design.contacts]):
        raise DesignError(f"left-finger design {left.name!r} must have the bodies, hinges and contacts of {design.name!r}")
    names = [f"{b}.{f}" for f in fingers for b in design.bodies]
    index = {n: i for i, n in enumerate(names)}
    nb = len(names)
    finger_of_body = np.array([fingers.index(n.rsplit(".", 1)[1]) for n in names])

    hinges = _finger_hinges(per_finger, fingers)
    parent, tree_edges = _spanning_forest(design, hinges, names)

    def chain(body: str, point: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """base, xcoef, S (nb, 2) placing ``point`` (as-built) of ``body``."""
        s = np.zeros((nb, 2))
        if body in (GROUND, SLIDER):
            return point.copy(), 1.0 if body == SLIDER else 0.0, s
        cur, p = body, point
        while cur not in (GROUND, SLIDER):
            par, joint = parent[cur]
            s[index[cur]] += p - joint
            cur, p = par, joint
        return p.copy(), 1.0 if cur == SLIDER else 0.0, s

    constraints, c_finger = _loop_closures(hinges, tree_edges, chain, fingers)
    n_cut = constraints.n
    nf = len(fingers)
    dof_per_finger = (nb - 2 * n_cut) // nf
    if dof_per_finger < 0:
        raise DesignError(
            f"design {design.name!r}: each finger has {nb // nf} bodies and {n_cut // nf} closed loops, so its "
            f"loops over-constrain it ({dof_per_finger} degrees of freedom at a fixed slider position): the "
            "linkage cannot move at all"
        )

    # Tracked points: every point of every body, both fingers.
    p_names, p_base, p_x, p_s = [], [], [], []
    for f in fingers:
        for body, pts in design.bodies.items():
            for pname in pts:
                base, xc, s = chain(f"{body}.{f}", _mirror(per_finger[f].points[pname], f))
                p_names.append(f"{pname}@{body}.{f}")
                p_base.append(base)
                p_x.append(xc)
                p_s.append(s)
    points = VectorExprs(np.array(p_base), np.array(p_x), np.stack(p_s, axis=1))
    k_mat, hb, hk = _spring_matrix(hinges, index, nb)
    _check_stored_energy(design, constraints, k_mat, np.asarray(design.slider.direction, dtype=float), hinges)
    contacts = _compile_contacts(per_finger, fingers, points, p_names, index)
    starts = [c.start_expr for c in contacts]
    contact_starts = VectorExprs(points.base[starts], points.xcoef[starts], points.s[:, starts])
    theta_p0, theta_d0 = _phalanx_angles(design)
    masks = _contact_masks(nb, np.array([c.body for c in contacts], int))
    e0 = np.array([c.e0 for c in contacts]).reshape(-1, 2)
    side = np.array([c.side for c in contacts], dtype=float)
    return Mechanism(
        design=design,
        body_names=tuple(names),
        finger_of_body=finger_of_body,
        spring_matrix=k_mat,
        hinge_names=tuple(h[0] for h in hinges),
        hinge_bodies=hb,
        hinge_stiffness=hk,
        constraints=constraints,
        constraint_finger=np.array(c_finger),
        points=points,
        contact_starts=contact_starts,
        kkt_exprs=constraints.concat(contact_starts),
        contact_body=np.array([c.body for c in contacts], int),
        contact_e0=e0,
        contact_side=side,
        contact_length=np.array([c.length for c in contacts]),
        contact_masks=masks,
        contact_onehot=masks[0][0].copy(),
        contact_e0z=e0[:, 0] + 1j * e0[:, 1],
        contact_nz=-1j * side,
        point_names=tuple(p_names),
        contacts=tuple(contacts),
        slider_direction=np.asarray(design.slider.direction, dtype=float),
        proximal_body=tuple(index[f"{design.proximal.body}.{f}"] for f in fingers),
        distal_body=tuple(index[f"{design.distal.body}.{f}"] for f in fingers),
        fingers=tuple(fingers),
        dof_per_finger=dof_per_finger,
        contact_finger=np.array([fingers.index(c.finger) for c in contacts], int),
        contact_role=np.array([PHALANX_ROLES.index(c.role) for c in contacts], int),
        theta_p0=theta_p0,
        theta_d0=theta_d0,
        angle_bodies=np.array([[index[f"{b.body}.{f}"] for f in fingers] for b in (design.proximal, design.distal)],
                              int),
        finger_sign=np.array([1.0 if f == "r" else -1.0 for f in fingers]),
    )


#: a compiled hinge: (name "<hinge>.<finger>", node a, node b, as-built position [m], stiffness [N m/rad])
_HingeRow = tuple[str, str, str, np.ndarray, float]


#: relative size below which an eigenvalue of the reduced spring matrix counts as zero: round-off
#: of the null-space basis (~1e-16) times the spread of stiffnesses a design may hold (1e4)
FREE_MOTION_RTOL = 1e-12


def _check_stored_energy(design: GripperDesign, constraints: VectorExprs, k_mat: np.ndarray,
                         u: np.ndarray, hinges: list[_HingeRow]) -> None:
    """Refuse a linkage with a motion at fixed X that stores no energy (free pins only).

    A free pin (zero stiffness) is fine while the springs elsewhere hold every motion the
    loops allow; if some motion bends free pins only, the equilibrium at fixed X is not
    unique and the solver's Hessian is singular.  Tested in the as-built pose: the springs'
    matrix restricted to the null space of the loop-closure Jacobian must be positive definite.
    """
    if all(h[4] > 0.0 for h in hinges):
        return  # every hinge a spring: the spanning forest ties each body to ground or slider, K > 0
    nb = k_mat.shape[0]
    ones, zeros = np.ones((1, nb)), np.zeros((1, nb))
    _, crx, cry = evaluate(constraints, ones, zeros, np.zeros(1), u)
    jmat = np.empty((2 * constraints.n, nb))
    jmat[0::2] = -cry[0].T
    jmat[1::2] = crx[0].T
    _, sv, vt = np.linalg.svd(jmat)
    rank = int(np.sum(sv > sv.max() * 1e-12)) if sv.size else 0
    z = vt[rank:].T  # (nb, dof) motions the loops allow at fixed X
    if z.shape[1] == 0:
        return
    eig = np.linalg.eigvalsh(z.T @ k_mat @ z)
    if eig.min() <= FREE_MOTION_RTOL * max(float(np.abs(np.diag(k_mat)).max()), 1e-300):
        free = sorted({h[0].rsplit(".", 1)[0] for h in hinges if h[4] == 0.0})
        raise DesignError(
            f"design {design.name!r}: the free pins {free} (zero stiffness) leave a motion at fixed slider position "
            "that bends no spring, so the linkage has no unique equilibrium; give one of them a stiffness")


def _node(body: str, finger: str) -> str:
    """Graph node of a body of a finger; ground and slider are shared by the fingers."""
    return body if body in (GROUND, SLIDER) else f"{body}.{finger}"


def _finger_hinges(per_finger: dict[str, GripperDesign], fingers: tuple[str, ...]) -> list[_HingeRow]:
    """The hinges of every finger, the left one mirrored about y = 0."""
    return [(f"{h.name}.{f}", _node(h.bodies[0], f), _node(h.bodies[1], f), _mirror(h.position, f), h.stiffness)
            for f in fingers for h in per_finger[f].hinges]


def breadth_first_tree(edges: Sequence[tuple[str, str]],
                       roots: Sequence[str]) -> dict[str, tuple[str, int]]:
    """Breadth-first spanning tree of an undirected multigraph.

    Parameters
    ----------
    edges : sequence of (str, str)
        The edges (hinges) as pairs of node names; an edge's index is its position here.
    roots : sequence of str
        Nodes the search starts from (they are not keys of the result).

    Returns
    -------
    dict
        Each reached node's ``(parent node, index of the edge to it)``, in the order the search
        reached them; the edges not used are the cut joints.  Nodes missing from the result are
        not connected to any root.
    """
    tree: dict[str, tuple[str, int]] = {}
    queue = deque(roots)
    seen = set(roots)
    while queue:
        cur = queue.popleft()
        for i, (a, b) in enumerate(edges):
            if cur not in (a, b):
                continue
            other = b if a == cur else a
            if other in seen:
                continue
            seen.add(other)
            tree[other] = (cur, i)
            queue.append(other)
    return tree


def _spanning_forest(design: GripperDesign, hinges: list[_HingeRow],
                     names: list[str]) -> tuple[dict[str, tuple[str, np.ndarray]], set[int]]:
    """Breadth-first spanning forest from ground and slider: each body's parent node and joint
    position, and the indices of the tree hinges (the others are cut joints)."""
    tree = breadth_first_tree([(a, b) for _, a, b, _, _ in hinges], (GROUND, SLIDER))
    missing = sorted(set(names) - set(tree))
    if missing:
        raise DesignError(f"design {design.name!r}: bodies {missing} are connected to neither ground nor slider")
    parent = {body: (cur, hinges[i][3]) for body, (cur, i) in tree.items()}
    return parent, {i for _, i in tree.values()}


def _loop_closures(hinges: list[_HingeRow], tree_edges: set[int], chain, fingers: tuple[str, ...]
                   ) -> tuple[VectorExprs, list[int]]:
    """One closure ``p_a(H) - p_b(H) = 0`` per cut joint H, and the finger of each."""
    c_base, c_x, c_s, c_finger = [], [], [], []
    for i, (hname, a, b, pos, _) in enumerate(hinges):
        if i in tree_edges:
            continue
        ba, xa, sa = chain(a, pos)
        bb, xb, sb = chain(b, pos)
        c_base.append(ba - bb)
        c_x.append(xa - xb)
        c_s.append(sa - sb)
        c_finger.append(fingers.index(hname.rsplit(".", 1)[1]))
    return VectorExprs(np.array(c_base), np.array(c_x), np.stack(c_s, axis=1)), c_finger


def _spring_matrix(hinges: list[_HingeRow], index: dict[str, int], nb: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """K of ``0.5 delta^T K delta`` (hinge h stores ``0.5 k_h (delta_b - delta_a)^2``), the hinge
    body pairs (-1 for ground or slider) and stiffnesses."""
    nh = len(hinges)
    k_mat = np.zeros((nb, nb))
    hb = np.full((nh, 2), -1)
    hk = np.zeros(nh)
    for i, (_, a, b, _, k) in enumerate(hinges):
        ia, ib = index.get(a, -1), index.get(b, -1)
        hb[i] = (ia, ib)
        hk[i] = k
        for p, sp in ((ia, 1.0), (ib, -1.0)):
            for q, sq in ((ia, 1.0), (ib, -1.0)):
                if p >= 0 and q >= 0:
                    k_mat[p, q] += k * sp * sq
    return k_mat, hb, hk


def _compile_contacts(per_finger: dict[str, GripperDesign], fingers: tuple[str, ...], points: VectorExprs,
                      p_names: list[str], index: dict[str, int]) -> list[ContactSpec]:
    """Contact segments of every finger in declared order; the object side is the side facing
    the centre line in the as-built pose."""
    contacts = []
    for f in fingers:
        fd = per_finger[f]
        for c in fd.contacts:
            start, end = _mirror(c.start, f), _mirror(c.end, f)
            e0 = (end - start) / np.linalg.norm(end - start)
            n_cw = np.array([e0[1], -e0[0]])
            mid = 0.5 * (start + end)
            side = 1.0 if np.dot(np.array([mid[0], 0.0]) - mid, n_cw) >= 0 else -1.0
            start_name = next(p for p, xy in fd.points.items() if np.allclose(xy, c.start)
                              and p in fd.bodies[c.body])
            e_idx = p_names.index(f"{start_name}@{c.body}.{f}")
            body_i = index[f"{c.body}.{f}"]
            involved = np.union1d(np.flatnonzero(np.any(points.s[:, e_idx] != 0, axis=1)), [body_i]).astype(int)
            contacts.append(ContactSpec(
                name=c.name, role=c.role, finger=f, body=body_i, start_expr=e_idx, bodies=involved,
                body_pos=int(np.flatnonzero(involved == body_i)[0]),
                length=float(np.linalg.norm(end - start)), e0=e0, side=side))
    return contacts


def _phalanx_angles(design: GripperDesign) -> tuple[float, float]:
    """As-built theta_p (angle of the proximal axis from +x) and theta_d (theta_p minus the
    angle of the distal axis) of ``[phalanges]`` [rad]."""
    ax_p = np.subtract(design.proximal.end, design.proximal.start)
    ax_d = np.subtract(design.distal.end, design.distal.start)
    theta_p0 = float(np.arctan2(ax_p[1], ax_p[0]))
    return theta_p0, theta_p0 - float(np.arctan2(ax_d[1], ax_d[0]))


def finger_angles(mech: Mechanism, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """theta_p and theta_d per modelled finger (N, nf) [rad]; the left finger's in its mirrored
    frame, so a symmetric grasp gives equal angles (``docs/linkage-topology.md``, "Angles")."""
    signed = delta[:, mech.angle_bodies] * mech.finger_sign  # (N, 2, nf): proximal, distal
    dp, dd = signed[:, 0], signed[:, 1]
    theta_p = mech.theta_p0 + dp
    theta_d = mech.theta_d0 + dp - dd
    return theta_p, theta_d


def _contact_masks(nb: int, body: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masks used by the contact derivatives, as 0/1 floats (they only multiply float arrays:
    as booleans every product would first cast them): each contact's own body (1, nc, nb), the
    diagonal (1, 1, nb, nb), and the own-body pair (1, nc, nb, nb)."""
    at_body = (np.arange(nb)[None, :] == body[:, None])[None]
    diag = np.eye(nb, dtype=bool)[None, None]
    both = at_body[..., :, None] & at_body[..., None, :]
    return at_body.astype(float), diag.astype(float), both.astype(float)


def rotated_terms(exprs: VectorExprs, cos: np.ndarray, sin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``R(delta_k) S[k, e]`` for a batch: returns x and y parts, each of shape (N, nb, E)."""
    sx, sy = exprs.sx, exprs.sy  # (nb, E), contiguous
    c = cos[:, :, None]
    s = sin[:, :, None]
    return c * sx - s * sy, s * sx + c * sy


def evaluate(exprs: VectorExprs, cos: np.ndarray, sin: np.ndarray, x: np.ndarray,
             u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Values and rotated terms of tracked vectors for a batch of configurations.

    Parameters
    ----------
    exprs : VectorExprs
        Tracked vectors.
    cos, sin : ndarray, shape (N, nb)
        Cosine and sine of the body rotations.
    x : ndarray, shape (N,)
        Slider positions [m].
    u : ndarray, shape (2,)
        Slider direction.

    Returns
    -------
    value : ndarray, shape (N, E, 2)
        Vector values [m].
    rx, ry : ndarray, shape (N, nb, E)
        Rotated chain terms; the Jacobian is ``d v_x / d delta_k = -ry``, ``d v_y / d delta_k = rx``
        and the Hessian is diagonal in k: ``d2 v / d delta_k^2 = -(rx, ry)``.
    """
    rx, ry = rotated_terms(exprs, cos, sin)
    shift = x[:, None] * exprs.xcoef
    value = np.empty((cos.shape[0], exprs.n, 2))
    value[..., 0] = exprs.base_x + shift * u[0] + np.add.reduce(rx, axis=1)
    value[..., 1] = exprs.base_y + shift * u[1] + np.add.reduce(ry, axis=1)
    return value, rx, ry


def as_xy(a: np.ndarray) -> np.ndarray:
    """Complex 2-vectors ``x + iy`` (..., k) as real ones (..., k, 2), a view where the last axis
    is contiguous."""
    return a.view(np.float64).reshape(a.shape + (2,))


def phasors(delta: np.ndarray) -> np.ndarray:
    """Body rotations as unit complex numbers ``cos delta + i sin delta`` (same shape) [1]."""
    z = np.empty(delta.shape, complex)
    np.cos(delta, out=z.real)
    np.sin(delta, out=z.imag)
    return z


#: largest (rows x bodies x vectors) of the complex product in :func:`evaluate_complex` done as one
#: 2-D product: measured on the 2-core machine (numpy 2.4, OpenBLAS 0.3.31), products up to 48,120
#: (401 x 10 x 12) ran on one thread, from 64,160 (401 x 10 x 16) on they woke OpenBLAS's others
#: (96,240: ~3 ms a call under load, against ~30 us); half the smallest that woke them.  A per-row
#: product costs ~3x a 2-D one at 175 x 5 x 6 (the solver's batches)
SINGLE_PRODUCT_MAX = 32768


def evaluate_complex(exprs: VectorExprs, z: np.ndarray, x: np.ndarray, u: np.ndarray,
                     terms: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`evaluate` in complex numbers (a 2-vector (a, b) is a + ib), for the solver.

    A rotation is a product with the phasor ``z_k = exp(i delta_k)``, so the rotated terms are
    one product ``z_k S[k, e]`` and the values one matrix product per row ``base + X xcoef u +
    z @ S`` (:func:`evaluate`'s numbers up to round-off of the summation order).

    Parameters
    ----------
    exprs : VectorExprs
    z : ndarray, shape (N, nb), complex
        :func:`phasors` of the body rotations.
    x : ndarray, shape (N,)
        Slider positions [m].
    u : ndarray, shape (2,)
        Slider direction.
    terms : bool
        Whether the rotated terms are needed (else None is returned for them).

    Returns
    -------
    value : ndarray, shape (N, E), complex
        Vector values [m].
    r : ndarray, shape (N, E, nb), complex, or None
        Rotated chain terms ``R(delta_k) S[k, e]``, vector axis first (the layout of the solver's
        Jacobians): ``d v / d delta_k = i r[..., k]``, ``d2 v / d delta_k^2 = -r[..., k]``.
    """
    # the sum over the bodies: one 2-D product where it is small (one BLAS call), else one small
    # product per row, since a single 2-D product over a few hundred rows of many points can start
    # OpenBLAS's threads, which on a busy machine costs milliseconds
    if z.shape[0] * exprs.sz.size <= SINGLE_PRODUCT_MAX:
        prod = z @ exprs.sz
    else:
        prod = (z[:, None, :] @ exprs.sz)[:, 0]
    value = exprs.base_z + (x[:, None] * exprs.xcoef) * complex(u[0], u[1]) + prod
    return value, (z[:, None, :] * exprs.sz_t if terms else None)


def evaluate_values(exprs: VectorExprs, cos: np.ndarray, sin: np.ndarray, x: np.ndarray,
                    u: np.ndarray) -> np.ndarray:
    """The values (N, E, 2) of tracked vectors [m] without the rotated terms (one matrix
    product, :func:`evaluate_complex`; :func:`evaluate`'s values up to round-off)."""
    z = np.empty(cos.shape, complex)
    z.real, z.imag = cos, sin
    return as_xy(evaluate_complex(exprs, z, x, u, terms=False)[0])
