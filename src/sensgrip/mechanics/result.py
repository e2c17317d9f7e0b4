"""The typed result of a slider sweep: :class:`SweepResult`, its events and labels.

Array axes (row i is one slider position):

* finger axis, length 2, in :data:`FINGER_AXIS` order: the right finger (as described in the
  design file) then the left one (mirrored; its points are in the global frame, its angles in
  its own mirrored frame, so a symmetric grasp gives equal angles);
* phalanx axis, length 2, in :data:`PHALANX_AXIS` order (proximal, distal): quantities of a
  *phalanx*, gathered from the contact segments whose declared role is that phalanx;
* contact axis, length nc, in :attr:`SweepResult.contacts` order (the order of ``[[contacts]]``
  in the design file): quantities of each contact segment, labelled by :class:`ContactLabel`.

:func:`build_result` assembles the result from the solver's equilibria (one modelled finger
of a symmetric model fills both finger slots).
"""

from __future__ import annotations

import enum
from dataclasses import InitVar, dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from sensgrip.design.model import PHALANX_ROLES, GripperDesign, PhalanxRole
from sensgrip.errors import InputError
from sensgrip.mechanics.contact import Disk, Pose, finger_pose, gripper_pose
from sensgrip.mechanics.linkage import FINGERS, Mechanism, evaluate_values, finger_angles
from sensgrip.mechanics.solver import Equilibrium

if TYPE_CHECKING:  # annotations only: locked.py imports this module
    from sensgrip.mechanics.locked import LockedRows

#: order of the finger axis of the result arrays
FINGER_AXIS: tuple[str, ...] = FINGERS
#: order of the phalanx axis of the per-phalanx result arrays
PHALANX_AXIS: tuple[PhalanxRole, ...] = PHALANX_ROLES
#: ``ContactEvent.contact`` of a lock event: the whole finger, not one phalanx
ALL_CONTACTS = "all"
#: the range of the Pose codes
_POSE_MIN, _POSE_MAX = int(min(Pose)), int(max(Pose))


class EventKind(enum.StrEnum):
    """What happens at a :class:`ContactEvent` (a StrEnum: ``kind == "touch"`` holds)."""

    TOUCH = "touch"  # an open contact's gap reaches zero: it closes
    LIFT_OFF = "lift_off"  # a closed contact's force reaches zero: it opens
    LOCK = "lock"  # a rigid grasp leaves the finger no motion: the slider stops


@dataclass(frozen=True, slots=True)
class ContactLabel:
    """Label of one entry of the contact axis: position, name and role from the design file."""

    index: int
    name: str
    role: PhalanxRole


@dataclass(frozen=True, slots=True)
class ContactEvent:
    """A change of contact along a sweep.

    Attributes
    ----------
    x : float
        Slider position [m].
    force : float
        Actuator force there [N].
    finger : str
        ``"r"`` or ``"l"``.
    contact : PhalanxRole or str
        The role of the contact that switches (``"proximal"`` or ``"distal"``), or
        :data:`ALL_CONTACTS` (``"all"``) for a lock.
    kind : EventKind
        ``"touch"``, ``"lift_off"`` or ``"lock"`` (strings are converted).
    theta_p : float
        Proximal angle of that finger [rad].
    theta_d : float
        Relative distal flexion of that finger [rad].
    segment : str
        Name of the contact segment in the design file (``""`` for a lock).
    """

    x: float
    force: float
    finger: str
    contact: PhalanxRole | str
    kind: EventKind
    theta_p: float
    theta_d: float
    segment: str = ""

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "kind", EventKind(self.kind))
        except ValueError:
            raise InputError(f"event kind must be one of {[k.value for k in EventKind]}, got {self.kind!r}") from None
        if self.finger not in FINGER_AXIS:
            raise InputError(f"event finger must be one of {FINGER_AXIS}, got {self.finger!r}")
        if self.contact != ALL_CONTACTS:
            try:
                object.__setattr__(self, "contact", PhalanxRole(self.contact))
            except ValueError:
                raise InputError(f"event contact must be a phalanx role {[r.value for r in PhalanxRole]} or "
                                 f"{ALL_CONTACTS!r}, got {self.contact!r}") from None
        if (self.kind is EventKind.LOCK) != (self.contact == ALL_CONTACTS):
            raise InputError(f"a lock event (and only a lock) concerns {ALL_CONTACTS!r} contacts; got kind "
                             f"{self.kind.value!r} with contact {self.contact!r}")

    def mirrored(self, finger: str) -> "ContactEvent":
        """The same event on ``finger`` (a symmetric model's right finger stands for both)."""
        return ContactEvent(self.x, self.force, finger, self.contact, self.kind, self.theta_p, self.theta_d,
                            self.segment)


def _frozen(name: str, value: np.ndarray, shape: tuple[int, ...], dtype: type, copy: bool = True) -> np.ndarray:
    """A read-only copy of ``value`` as ``dtype`` (never aliasing the caller's array; without
    ``copy``, ``value`` itself where it has that dtype, made read-only: an array the caller gives
    away); raise unless it has ``shape``."""
    arr = np.array(value, dtype=dtype, copy=True) if copy else np.asarray(value, dtype=dtype)
    if arr.shape != shape:
        raise InputError(f"SweepResult: {name} must have shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, slots=True)
class SweepResult:
    """Equilibria along a slider sweep, validated on construction (arrays read-only).

    Attributes
    ----------
    design : GripperDesign
    disk : Disk or None
    x : (N,) slider position [m] (non-decreasing: locked rows repeat the lock position)
    force : (N,) actuator force [N]
    stiffness : (N,) drive stiffness dF/dX [N/m]; inf where a rigid grasp is locked
    theta_p, theta_d : (N, 2) proximal angle and relative distal flexion per finger [rad]
    finger_pose : (N, 2) :class:`Pose` code per finger
    pose : (N,) gripper pose: the pose both fingers have reached (the finger pose of least
        :attr:`Pose.stage`, :func:`~sensgrip.mechanics.contact.gripper_pose`)
    contact_force : (N, 2, 2) normal force per finger and phalanx (proximal, distal) [N]: the
        sum over the phalanx's contact segments
    contact_point : (N, 2, 2, 2) per finger and phalanx, the closest point of its nearest
        contact segment [m]
    gap : (N, 2, 2) per finger and phalanx, the smallest gap of its segments [m] (negative:
        penetration; inf for a phalanx without a segment or without an object)
    body_rotation : (N, nb) body rotations from the as-built pose [rad]
    points : (N, P, 2) positions of every named point of every body [m]
    point_names : tuple of str ("<point>@<body>.<finger>")
    force_controlled : (N,) bool, rows after a rigid lock
    contacts : tuple of ContactLabel, the contact axis (nc entries, design-file order)
    segment_force : (N, 2, nc) normal force per finger and contact segment [N]
    segment_gap : (N, 2, nc) gap per finger and contact segment [m] (inf without an object)
    segment_point : (N, 2, nc, 2) closest point per finger and contact segment [m]
    segment_in_contact : (N, 2, nc) bool, closed (rigid) or pressing (force law) segments
    events : tuple of ContactEvent
    stopped : str
        Why the rows end before the last slider position asked for, where a sweep run with
        ``keep_partial`` could not follow the slider further (the solver's message, naming X);
        empty otherwise.
    """

    FINGER_AXIS: ClassVar[tuple[str, ...]] = FINGER_AXIS
    PHALANX_AXIS: ClassVar[tuple[PhalanxRole, ...]] = PHALANX_AXIS

    design: GripperDesign
    disk: Disk | None
    x: np.ndarray
    force: np.ndarray
    stiffness: np.ndarray
    theta_p: np.ndarray
    theta_d: np.ndarray
    finger_pose: np.ndarray
    pose: np.ndarray
    contact_force: np.ndarray
    contact_point: np.ndarray
    gap: np.ndarray
    body_rotation: np.ndarray
    points: np.ndarray
    point_names: tuple[str, ...]
    force_controlled: np.ndarray
    contacts: tuple[ContactLabel, ...]
    segment_force: np.ndarray
    segment_gap: np.ndarray
    segment_point: np.ndarray
    segment_in_contact: np.ndarray
    events: tuple[ContactEvent, ...] = field(default=())
    stopped: str = ""
    #: the arrays passed are new and the caller's to give away (build_result's): they become the
    #: result's, read-only, instead of being copied (17 copies, ~1 % of a warm benchmark sweep)
    arrays_given: InitVar[bool] = False

    def __post_init__(self, arrays_given: bool) -> None:
        x = np.asarray(self.x, dtype=float)
        if x.ndim != 1 or x.size < 1:
            raise InputError(f"SweepResult: x must be a non-empty 1-D array [m], got shape {x.shape}")
        n, nf, nph, nc = x.size, len(FINGER_AXIS), len(PHALANX_AXIS), len(self.contacts)
        if [c.index for c in self.contacts] != list(range(nc)):
            raise InputError(f"SweepResult: contacts must be labelled 0..{nc - 1} in order, got {self.contacts!r}")
        nb = np.shape(self.body_rotation)[1] if np.ndim(self.body_rotation) == 2 else -1
        spec = {
            "x": ((n,), float), "force": ((n,), float), "stiffness": ((n,), float),
            "theta_p": ((n, nf), float), "theta_d": ((n, nf), float),
            "finger_pose": ((n, nf), np.int64), "pose": ((n,), np.int64),
            "contact_force": ((n, nf, nph), float), "contact_point": ((n, nf, nph, 2), float),
            "gap": ((n, nf, nph), float), "body_rotation": ((n, nb), float),
            "points": ((n, len(self.point_names), 2), float), "force_controlled": ((n,), bool),
            "segment_force": ((n, nf, nc), float), "segment_gap": ((n, nf, nc), float),
            "segment_point": ((n, nf, nc, 2), float), "segment_in_contact": ((n, nf, nc), bool),
        }
        for name, (shape, dtype) in spec.items():
            object.__setattr__(self, name, _frozen(name, getattr(self, name), shape, dtype, copy=not arrays_given))
        if n > 1 and (self.x[1:] < self.x[:-1]).any():
            raise InputError("SweepResult: x must not decrease along the rows")
        if self.finger_pose.min() < _POSE_MIN or self.finger_pose.max() > _POSE_MAX:  # codes are 0..3
            bad_pose = sorted(set(np.unique(self.finger_pose).tolist()) - {int(p) for p in Pose})
            raise InputError(f"SweepResult: finger_pose holds codes {bad_pose} that are no Pose")
        if not all(isinstance(e, ContactEvent) for e in self.events):
            raise InputError("SweepResult: events must be ContactEvent instances")
        object.__setattr__(self, "events", tuple(self.events))

    @property
    def n(self) -> int:
        """Number of rows."""
        return self.x.shape[0]

    def point(self, name: str) -> np.ndarray:
        """Trajectory (N, 2) of tracked point ``name`` (e.g. ``"H5@distal.r"``) [m]."""
        return self.points[:, self.point_names.index(name)]

    def onsets(self, contact: PhalanxRole | str, finger: str = "r") -> list[float]:
        """Slider positions where the ``contact`` phalanx (a role) of ``finger`` touches [m].

        Raises
        ------
        InputError
            ``contact`` is not a phalanx role (a segment name such as ``"pad"`` is not: events
            carry it in ``segment``), or ``finger`` is not ``"r"`` / ``"l"``.
        """
        return [e.x for e in self.events_of(EventKind.TOUCH, finger, _role(contact))]

    def events_of(self, kind: EventKind | str | None = None, finger: str | None = None,
                  contact: PhalanxRole | str | None = None) -> tuple[ContactEvent, ...]:
        """The events matching every given filter (None: any); ``contact`` is a role or ``"all"``."""
        if kind is not None:
            try:
                kind = EventKind(kind)
            except ValueError:
                raise InputError(f"kind must be one of {[k.value for k in EventKind]}, got {kind!r}") from None
        if finger is not None:
            self.finger_index(finger)
        if contact is not None and contact != ALL_CONTACTS:
            contact = _role(contact)
        return tuple(e for e in self.events if (kind is None or e.kind == kind) and (finger is None or e.finger == finger)
                     and (contact is None or e.contact == contact))

    def finger_index(self, finger: str) -> int:
        """Position of ``finger`` (``"r"`` or ``"l"``) on the finger axis."""
        if finger not in FINGER_AXIS:
            raise InputError(f"finger must be one of {FINGER_AXIS}, got {finger!r}")
        return FINGER_AXIS.index(finger)

    def phalanx_force(self, role: PhalanxRole | str, finger: str = "r") -> np.ndarray:
        """Normal force (N,) on the ``role`` phalanx of ``finger`` [N]."""
        return self.contact_force[:, self.finger_index(finger), PHALANX_AXIS.index(_role(role))]

    def contact_index(self, name: str) -> int:
        """Position of the contact segment called ``name`` on the contact axis."""
        for c in self.contacts:
            if c.name == name:
                return c.index
        raise InputError(f"no contact segment {name!r}; contacts: {[c.name for c in self.contacts]}")


def _role(role: PhalanxRole | str) -> PhalanxRole:
    """``role`` as a :class:`PhalanxRole`, or an InputError naming the roles."""
    try:
        return PhalanxRole(role)
    except ValueError:
        raise InputError(f"contact must be a phalanx role {[r.value for r in PHALANX_AXIS]}, got {role!r} "
                         "(segment names are in ContactEvent.segment and SweepResult.contacts)") from None


# -- assembling the result ---------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class MovingRows:
    """Position-controlled rows of a sweep on one branch: equilibria and their closed contacts.

    Attributes
    ----------
    eq : Equilibrium
        The rows (K of them).
    active : (nc,) bool
        The closed unilateral contacts of the branch (empty for a force law).
    """

    eq: Equilibrium
    active: np.ndarray


def build_result(mech: Mechanism, design: GripperDesign, disk: Disk | None,
                 segments: "list[MovingRows | LockedRows]", events: list[ContactEvent],
                 stopped: str = "") -> SweepResult:
    """Assemble a :class:`SweepResult` from the sweep's segments in row order: moving rows
    (:class:`MovingRows`) and force-controlled rows after a lock (``LockedRows``)."""
    nc = len(mech.contacts)
    parts_x, parts_f, parts_k, parts_delta, parts_forced = [], [], [], [], []
    parts_nu, parts_gap, parts_cp, parts_act = [], [], [], []
    # the poses whose points are evaluated (a locked segment's once: its rows hold the lock's
    # pose) and how many rows each pose fills
    pose_x, pose_delta, pose_rows = [], [], []
    for seg in segments:
        if isinstance(seg, MovingRows):
            eq = seg.eq
            pose_x.append(eq.x)
            pose_delta.append(eq.delta)
            pose_rows.append(np.ones(eq.x.size, int))
            parts_x.append(eq.x)
            parts_f.append(eq.force)
            parts_k.append(eq.stiffness)
            parts_delta.append(eq.delta)
            parts_forced.append(np.zeros(eq.x.size, bool))
            if disk is not None:
                parts_nu.append(eq.nu)
                parts_gap.append(eq.gap)
                parts_cp.append(eq.contact_point)
                # unilateral law: the active set of the branch; force law: pressing segments
                parts_act.append(seg.active[None].repeat(eq.x.size, axis=0) if disk.law.unilateral
                                 else eq.nu > 0)
            continue
        e0 = seg.eq
        nf = seg.forces.size
        pose_x.append(e0.x)
        pose_delta.append(e0.delta)
        pose_rows.append(np.array([nf]))
        parts_x.append(np.full(nf, e0.x[0]))
        parts_f.append(seg.forces)
        parts_k.append(np.full(nf, np.inf))
        parts_delta.append(np.repeat(e0.delta, nf, axis=0))
        parts_forced.append(np.ones(nf, bool))
        parts_nu.append(seg.nu)
        parts_gap.append(np.repeat(e0.gap, nf, axis=0))
        parts_cp.append(np.repeat(e0.contact_point, nf, axis=0))
        parts_act.append(seg.active[None].repeat(nf, axis=0))
    x = np.concatenate(parts_x)
    n = x.size
    delta = np.concatenate(parts_delta)
    theta_p, theta_d = finger_angles(mech, delta)
    # finger slots of the result (r, l): a symmetric one-finger model fills both from "r"
    slots = {f: [FINGER_AXIS.index(f)] for f in mech.fingers}
    if mech.fingers == ("r",):
        slots["r"] = [0, 1]
    mirror_cols = [mech.fingers.index(f) for f in FINGER_AXIS] if len(mech.fingers) == 2 else [0, 0]
    theta_p, theta_d = theta_p[:, mirror_cols], theta_d[:, mirror_cols]
    n_contacts = nc // len(mech.fingers)  # contact axis: one finger's segments
    seg_force = np.zeros((n, 2, n_contacts))
    seg_point = np.zeros((n, 2, n_contacts, 2))
    seg_gap = np.full((n, 2, n_contacts), np.inf)
    seg_in = np.zeros((n, 2, n_contacts), bool)
    if disk is not None:
        act = np.concatenate(parts_act)
        force = np.where(act, np.concatenate(parts_nu), 0.0)
        gp, cp = np.concatenate(parts_gap), np.concatenate(parts_cp)
        # contacts are compiled finger by finger in design-file order: each modelled finger's
        # columns fill its slot; a symmetric one-finger model fills the left slot mirrored
        for i, f in enumerate(mech.fingers):
            cols = slice(i * n_contacts, (i + 1) * n_contacts)
            for slot in slots[f]:
                seg_force[:, slot], seg_gap[:, slot], seg_in[:, slot] = force[:, cols], gp[:, cols], act[:, cols]
                seg_point[:, slot] = cp[:, cols] * np.array([1.0, -1.0]) if (slot == 1 and f == "r") else cp[:, cols]
    contact_force, contact_point, gap, in_phalanx = _per_phalanx(mech, seg_force, seg_point, seg_gap, seg_in)
    poses = finger_pose(in_phalanx[:, :, 0], in_phalanx[:, :, 1])
    # (evaluated per pose: on the benchmark sweep 279 poses for 401 rows, the 123 locked ones being one)
    points = np.repeat(_tracked_points(mech, np.concatenate(pose_x), np.concatenate(pose_delta)),
                       np.concatenate(pose_rows), axis=0)
    names = mech.point_names
    if mech.fingers == ("r",):  # mirror the right finger's points into the left finger's
        both = np.empty((n, 2 * points.shape[1], 2))
        both[:, :points.shape[1]] = points
        # the mirror y -> -y as a copy and a negation: a product with (1, -1) broadcast over an output
        # whose last axis is 2 runs numpy's strided loop, ~6x the time of these two
        left = both[:, points.shape[1]:]
        left[..., 0] = points[..., 0]
        np.negative(points[..., 1], out=left[..., 1])
        points = both
        names = names + tuple(nm[:-2] + ".l" for nm in names)
        events = events + [e.mirrored("l") for e in events if e.finger == "r"]
    labels = tuple(ContactLabel(k, c.name, c.role) for k, c in enumerate(mech.contacts[:n_contacts]))
    return SweepResult(
        design=design, disk=disk, x=x, force=np.concatenate(parts_f), stiffness=np.concatenate(parts_k),
        theta_p=theta_p, theta_d=theta_d, finger_pose=poses, pose=gripper_pose(poses),
        contact_force=contact_force, contact_point=contact_point, gap=gap, body_rotation=delta,
        points=points, point_names=names, force_controlled=np.concatenate(parts_forced), contacts=labels,
        segment_force=seg_force, segment_gap=seg_gap, segment_point=seg_point, segment_in_contact=seg_in,
        events=tuple(events), stopped=stopped, arrays_given=True)


def _tracked_points(mech: Mechanism, x: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Every tracked point (N, P, 2) of the result's rows [m]: evaluated here, once, not for
    every Newton batch (the values alone are two matrix products)."""
    return evaluate_values(mech.points, np.cos(delta), np.sin(delta), x, mech.slider_direction)


def _per_phalanx(mech: Mechanism, seg_force: np.ndarray, seg_point: np.ndarray, seg_gap: np.ndarray,
                 seg_in: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Gather the contact axis onto the phalanx axis by the segments' declared roles.

    Force: the sum over the phalanx's segments; gap and point: those of its nearest segment
    (the first in file order on a tie); in contact: any of its segments.
    """
    n = seg_force.shape[0]
    n_contacts = seg_force.shape[2]
    roles = mech.contact_role[:n_contacts]
    per_role = [np.flatnonzero(roles == k) for k in range(len(PHALANX_AXIS))]
    if all(cols.size == 1 for cols in per_role):  # the common case: one segment per phalanx, gathered as is
        j = np.concatenate(per_role)
        return seg_force[:, :, j], seg_point[:, :, j], seg_gap[:, :, j], seg_in[:, :, j]
    force = np.zeros((n, 2, len(PHALANX_AXIS)))
    point = np.zeros((n, 2, len(PHALANX_AXIS), 2))
    gap = np.full((n, 2, len(PHALANX_AXIS)), np.inf)
    in_contact = np.zeros((n, 2, len(PHALANX_AXIS)), bool)
    for k, cols in enumerate(per_role):
        if cols.size == 1:  # copied as is
            j = int(cols[0])
            force[:, :, k], point[:, :, k], gap[:, :, k] = seg_force[:, :, j], seg_point[:, :, j], seg_gap[:, :, j]
            in_contact[:, :, k] = seg_in[:, :, j]
        elif cols.size > 1:
            force[:, :, k] = seg_force[:, :, cols].sum(axis=2)
            nearest = cols[np.argmin(seg_gap[:, :, cols], axis=2)]  # (n, 2)
            gap[:, :, k] = np.take_along_axis(seg_gap, nearest[..., None], axis=2)[..., 0]
            point[:, :, k] = np.take_along_axis(seg_point, nearest[..., None, None], axis=2)[:, :, 0]
            in_contact[:, :, k] = seg_in[:, :, cols].any(axis=2)
    return force, point, gap, in_contact
