"""Proximal and distal contact forces over time (thesis Fig. 16) from F̂, X and the pose.

Two models, both for a rigid centred disk of the estimated diameter, one finger (the gripper is
symmetric: each finger carries half the actuator force, eq 6):

``"kinetostatic"`` - the model with hinge stiffness (:class:`sensgrip.mechanics.GripperModel`)
    One sweep at the estimated diameter is tabulated (:class:`ContactForceTable`):

    * half contact: the pose is fixed by X (the proximal phalanx rests on the disk, the distal
      one is free), so every force of the model at X - actuator force, contact force - is a
      fixed multiple of the hinge stiffnesses.  The estimate is ``F̂ * f_p(X) / F(X)``: the
      model's *ratio* at X times the measured force.  A common hinge-stiffness factor (the
      twin's x1.2, a print deviation) cancels from the ratio.
    * full contact: a rigid grasp is locked, the pose is frozen and the contact forces are
      affine in the actuator force (the sweep's force-controlled rows):
      ``f = s f_lock + A (F̂ - s F_lock)``, ``A`` the model's df/dF at the lock and ``s`` the
      hinge-stiffness factor (``stiffness_scale``, 1 for the nominal design), which scales
      the spring part ``f_lock - A F_lock`` the hinges hold at the locked pose.
    * no contact: zero.
    * a lagging second finger (``finger_delay``: a print tolerance makes one finger touch that
      much slider travel later, the width of transition region I): the modelled finger is the
      leading one and its share of F̂ is what the other finger leaves, ``F̂ - s F(X - delay)/2``
      with ``F(X)`` the model's force curve (the lagging finger is taken as the nominal finger
      shifted by the delay, held at its lock force beyond its own lock).  The contact forces
      above then use twice that share in place of F̂.

``"pivot"`` - the analytic pivot statics eqs 6-15 (:func:`sensgrip.mechanics.pivot_statics_at`)
    Frictionless pivots carry no spring torque, so in full contact the contact forces are linear
    in the actuator force at the locked pose: ``f = c F̂``.  The pivot statics hold only in full
    contact (with one phalanx free and no hinge springs the finger has no equilibrium under a
    load): in half contact the estimate is marked ``defined = False`` and set to zero.  The
    thesis notes these statics ignore the hinge stiffness and over-estimate the contact forces.

Pose of each sample: given (``pose``, e.g. est's ``PoseResult.pose``) or, when None, the model's
pose at the sample's X (aligned as below).  X alignment: when the detected proximal onset
``onset_x`` is given, X is shifted so that the model's onset at the estimated diameter falls on
it (an unmodelled offset of the free closing path, such as hinge creep, then does not move the
half-contact ratio); with the model's own inverse (:func:`sensgrip.estimation.size.diameter_from_model`)
the shift is zero by construction.  Half-contact samples beyond the model's lock X take the
ratio at the lock (the last X the rigid model reaches).

Uncertainty (1-sigma, per sample): ``sqrt((df/dF̂ sigma_F)^2 + (df/dd sigma_d)^2)``, the
diameter sensitivity from two more tables at ``d +- DIAMETER_STEP`` (central difference).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from sensgrip.errors import InputError, ObjectSizeError
from sensgrip.mechanics import Disk, GripperModel, Pose, pivot_statics_at
from sensgrip.units import MM
from sensgrip.validation import (
    as_signal,
    readonly,
    require_choice,
    require_finite,
    require_non_negative,
    require_positive,
    require_same_length,
)

__all__ = [
    "CONTACT_FORCE_METHODS",
    "DIAMETER_STEP",
    "TABLE_POINTS",
    "ContactForceEstimate",
    "ContactForceTable",
    "contact_force_table",
    "estimate_contact_forces",
    "hinge_scale_from_lock",
]

#: the two models
CONTACT_FORCE_METHODS = ("kinetostatic", "pivot")
#: slider grid of the tabulated sweep over the stroke (a cubic spline of the half-contact ratio
#: f_p / F through the 25 um rows is within 3e-5 relative of the exact model on 92 mm; linear
#: interpolation would be 1 % off in the first rows after the touch, where the ratio curves)
TABLE_POINTS = 401
#: diameter step of the central difference for df/dd [m] (the contact forces are smooth in d;
#: 0.05 mm keeps the truncation error far below the 0.1 mm diameter scale of interest)
DIAMETER_STEP = 0.05 * MM
#: force of the second locked row from which A = df/dF is taken [N] (affine: any force works)
_LOCK_PROBE_FORCE = 10.0


@dataclass(frozen=True, slots=True)
class ContactForceEstimate:
    """Contact forces of one finger per sample, with 1-sigma uncertainty.

    Attributes
    ----------
    proximal, distal : (n,) arrays
        Normal contact force on the proximal and distal phalanx [N].
    proximal_sigma, distal_sigma : (n,) arrays
        Their 1-sigma uncertainty [N].
    method : str
        ``"kinetostatic"`` or ``"pivot"``.
    pose : (n,) int array
        Pose code per sample used (:class:`~sensgrip.mechanics.Pose`).
    defined : (n,) bool array
        False where the method has no answer (pivot statics in half contact); the forces are 0 there.
    """

    proximal: np.ndarray
    distal: np.ndarray
    proximal_sigma: np.ndarray
    distal_sigma: np.ndarray
    method: str
    pose: np.ndarray
    defined: np.ndarray

    def __post_init__(self) -> None:
        owner = "ContactForceEstimate"
        require_choice(owner, "method", self.method, CONTACT_FORCE_METHODS)
        n = None
        for name in ("proximal", "distal", "proximal_sigma", "distal_sigma"):
            arr = as_signal(owner, name, getattr(self, name), "N")
            n = arr.size if n is None else n
            if arr.size != n:
                raise InputError(f"{owner}: {name} has {arr.size} samples, expected {n}")
            object.__setattr__(self, name, readonly(arr))
        pose = np.array(self.pose, dtype=np.int64, copy=True)
        defined = np.array(self.defined, dtype=bool, copy=True)
        if pose.shape != (n,) or defined.shape != (n,):
            raise InputError(f"{owner}: pose and defined must have {n} samples, got {pose.shape} and {defined.shape}")
        pose.setflags(write=False)
        defined.setflags(write=False)
        object.__setattr__(self, "pose", pose)
        object.__setattr__(self, "defined", defined)


@dataclass(frozen=True, slots=True)
class ContactForceTable:
    """One finger's contact forces of the model at one diameter (see the module notes).

    Attributes
    ----------
    diameter : float
        [m].
    x_touch, x_lock : float
        Model proximal touch and lock (distal touch) [m]; ``x_lock`` is inf if the distal
        phalanx never touches within the stroke.
    x, force, proximal, distal : arrays
        X-controlled rows from the touch to the lock: slider position [m], actuator force,
        proximal and distal contact force [N].
    force_lock : float
        Actuator force at the lock [N] (nan without a lock).
    lock_proximal, lock_distal : float
        Contact forces at the lock [N].
    gain_proximal, gain_distal : float
        df/dF of the locked grasp [1].
    pivot_proximal, pivot_distal : float
        Pivot-statics (eqs 6-15) df/dF at the locked pose [1].
    x_curve, force_curve : arrays
        The model's actuator force along X from the open gripper to the lock (both fingers) [m], [N].
    """

    diameter: float
    x_touch: float
    x_lock: float
    x: np.ndarray
    force: np.ndarray
    proximal: np.ndarray
    distal: np.ndarray
    force_lock: float
    lock_proximal: float
    lock_distal: float
    gain_proximal: float
    gain_distal: float
    pivot_proximal: float
    pivot_distal: float
    x_curve: np.ndarray
    force_curve: np.ndarray
    ratio_curve: CubicSpline = field(repr=False)

    @property
    def locks(self) -> bool:
        """Whether the distal phalanx touches within the stroke (a full-contact pose exists)."""
        return math.isfinite(self.x_lock)

    def ratio(self, x: np.ndarray) -> np.ndarray:
        """Half contact: f_p(X) / F(X) of the model [1], held at the ends of the table."""
        return self.ratio_curve(np.clip(x, self.x[0], self.x[-1]))

    def locked(self, force: np.ndarray, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Full contact: proximal and distal forces at actuator force(s) ``force`` [N] (symmetric
        gripper: each finger's share is half of it)."""
        fp = scale * self.lock_proximal + self.gain_proximal * (force - scale * self.force_lock)
        fd = scale * self.lock_distal + self.gain_distal * (force - scale * self.force_lock)
        return fp, fd

    def finger_force(self, x: np.ndarray, scale: float = 1.0) -> np.ndarray:
        """One finger's share of the model's actuator force at X, held at the lock beyond it [N]."""
        return 0.5 * scale * np.interp(x, self.x_curve, self.force_curve)

    def model_pose(self, x: np.ndarray) -> np.ndarray:
        """Pose code of the rigid model at slider positions ``x``."""
        return np.where(x < self.x_touch, Pose.NO_CONTACT, np.where(x < self.x_lock, Pose.HALF_CONTACT,
                                                                    Pose.FULL_CONTACT)).astype(np.int64)


def contact_force_table(gripper: GripperModel, diameter: float) -> ContactForceTable:
    """Tabulate one finger's model contact forces on a rigid centred disk (module notes).

    Parameters
    ----------
    gripper : GripperModel
        Symmetric model (the right finger is tabulated).
    diameter : float
        Disk diameter [m].

    Raises
    ------
    ObjectSizeError
        The disk is outside the graspable range, or the proximal phalanx never touches it.
    """
    if not isinstance(gripper, GripperModel):
        raise InputError(f"contact_force_table: gripper must be a sensgrip.mechanics.GripperModel, got {gripper!r}")
    diameter = require_positive("contact_force_table", "diameter", diameter, "m")
    stroke = gripper.design.slider.stroke
    result = gripper.sweep(np.linspace(0.0, stroke, TABLE_POINTS), Disk(diameter), f_max=_LOCK_PROBE_FORCE)
    touches = [e for e in result.events if e.finger == "r" and e.contact == "proximal" and e.kind == "touch"]
    if not touches:
        raise ObjectSizeError(f"contact_force_table: a {diameter / MM:.4g} mm disk is never touched by design "
                              f"{gripper.design.name!r} within its stroke")
    touch = touches[0]
    locks = [e for e in result.events if e.finger == "r" and e.kind == "lock"]
    free = ~result.force_controlled
    half = free & (result.x >= touch.x)
    # the touch point itself starts the half-contact curve (zero contact force)
    x = np.concatenate([[touch.x], result.x[half]])
    force = np.concatenate([[touch.force], result.force[half]])
    prox = np.concatenate([[0.0], result.contact_force[half, 0, 0]])
    dist = np.concatenate([[0.0], result.contact_force[half, 0, 1]])
    nan = math.nan
    lock = dict(x_lock=math.inf, force_lock=nan, lock_proximal=nan, lock_distal=nan, gain_proximal=nan,
                gain_distal=nan, pivot_proximal=nan, pivot_distal=nan)
    rows = np.flatnonzero(result.force_controlled)
    x_curve, force_curve = result.x[free], result.force[free]
    if locks and rows.size >= 1:
        lk = locks[0]
        last = int(rows[-1])
        # the lock point: the last X-controlled state continued to the lock force
        cf = result.contact_force[last, 0]
        f_last = float(result.force[last])
        first = int(rows[0])
        df = f_last - float(result.force[first])
        if rows.size < 2 or df <= 0:
            raise ObjectSizeError(f"contact_force_table: the locked grasp of a {diameter / MM:.4g} mm disk lifts off "
                                  "at once; no full-contact statics to tabulate")
        gain = (cf - result.contact_force[first, 0]) / df
        f_lock = float(lk.force)
        at_lock = cf - gain * (f_last - f_lock)
        piv = pivot_statics_at(result, last)
        lock = dict(x_lock=float(lk.x), force_lock=f_lock, lock_proximal=float(at_lock[0]),
                    lock_distal=float(at_lock[1]), gain_proximal=float(gain[0]), gain_distal=float(gain[1]),
                    pivot_proximal=float(piv.f_proximal) / f_last, pivot_distal=float(piv.f_distal) / f_last)
        x = np.append(x, lk.x)
        force = np.append(force, f_lock)
        x_curve = np.append(result.x[free], lk.x)
        force_curve = np.append(result.force[free], f_lock)
        prox = np.append(prox, at_lock[0])
        dist = np.append(dist, 0.0)
    keep = np.concatenate([[True], np.diff(x) > 0])  # the lock may coincide with the last grid row
    x, force, prox, dist = x[keep], force[keep], prox[keep], dist[keep]
    return ContactForceTable(diameter=diameter, x_touch=float(touch.x), x=readonly(x), force=readonly(force),
                             proximal=readonly(prox), distal=readonly(dist), **lock,
                             x_curve=readonly(x_curve[np.concatenate([[True], np.diff(x_curve) > 0])]),
                             force_curve=readonly(force_curve[np.concatenate([[True], np.diff(x_curve) > 0])]),
                             ratio_curve=CubicSpline(x, prox / force))


def hinge_scale_from_lock(force_at_lock: float, force_sigma: float, diameter: float,
                          gripper: GripperModel, *, finger_delay: float = 0.0,
                          position_at_lock: float | None = None, onset_x: float | None = None) -> tuple[float, float]:
    """Hinge-stiffness factor of the built gripper from the actuator force at the distal onset.

    At the lock (the distal touch) of a rigid grasp every force is the hinge springs': the model
    locks at ``F_lock(d)``, a gripper with all hinges ``s`` times stiffer at ``s F_lock(d)``
    (the pose at the lock does not depend on s).  So ``s = F̂_onset / F_lock(d)``.  With a
    lagging finger (``finger_delay``) the leading finger locks first and the other one still
    carries its free or half-contact share at ``X - delay``:
    ``s = F̂_onset / (F_lock / 2 + F(X_onset - delay) / 2)``.

    Parameters
    ----------
    force_at_lock : float
        F̂ at the detected distal onset (full contact entered on a clamping path) [N].
    force_sigma : float
        Its 1-sigma [N].
    diameter : float
        Estimated diameter [m].
    gripper : GripperModel
        Nominal model.
    finger_delay : float
        Slider travel by which the second finger touches after the first [m] (transition region
        I); 0 for a symmetric gripper.
    position_at_lock : float or None
        X at the distal onset [m]; needed with a finger delay.
    onset_x : float or None
        Detected proximal onset [m], aligns X as in :func:`estimate_contact_forces`.

    Returns
    -------
    scale, sigma : float
        The factor and its 1-sigma [-] (force term only).

    Raises
    ------
    ObjectSizeError
        The model's distal phalanx never touches a disk of that diameter.
    """
    owner = "hinge_scale_from_lock"
    f = require_positive(owner, "force_at_lock", force_at_lock, "N")
    sf = require_non_negative(owner, "force_sigma", force_sigma, "N")
    table = contact_force_table(gripper, diameter)
    if not table.locks:
        raise ObjectSizeError(f"{owner}: on a {diameter / MM:.4g} mm disk the model's distal phalanx never touches "
                              "within the stroke; there is no lock force to compare with")
    delay = require_non_negative(owner, "finger_delay", finger_delay, "m")
    if delay == 0:
        return f / table.force_lock, sf / table.force_lock
    if position_at_lock is None:
        raise InputError(f"{owner}: a finger delay needs position_at_lock, the X of the distal onset [m]")
    x = float(_aligned(table, np.array([require_finite(owner, "position_at_lock", position_at_lock, "m")]),
                       None if onset_x is None else require_finite(owner, "onset_x", onset_x, "m"))[0])
    unit = 0.5 * table.force_lock + float(table.finger_force(np.array([x - delay]))[0])
    return f / unit, sf / unit


def _aligned(table: ContactForceTable, x: np.ndarray, onset_x: float | None) -> np.ndarray:
    """X shifted so that the model's touch falls on the detected onset (module notes)."""
    return x if onset_x is None else x - (onset_x - table.x_touch)


def _forces(table: ContactForceTable, method: str, x: np.ndarray, force: np.ndarray, pose: np.ndarray,
            scale: float, onset_x: float | None, delay: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Proximal, distal, d/dF̂ of each (per sample) for one table, for the leading finger."""
    x = _aligned(table, x, onset_x)
    n = x.size
    fp, fd, gp, gd = (np.zeros(n) for _ in range(4))
    full = pose == Pose.FULL_CONTACT
    half = pose == Pose.HALF_CONTACT
    if np.any(full) and not table.locks:
        raise ObjectSizeError(
            f"estimate_contact_forces: {int(full.sum())} sample(s) are in full contact, but on a "
            f"{table.diameter / MM:.4g} mm disk the model's distal phalanx never touches within the stroke")
    if method == "kinetostatic":
        # the leading finger's share of F̂: half of it, or what the lagging finger leaves
        if delay > 0:
            share = force - table.finger_force(x - delay, scale)
        else:
            share = 0.5 * force
        r = 2.0 * table.ratio(x[half])  # f_p per unit of one finger's share
        fp[half], gp[half] = share[half] * r, 0.5 * r if delay == 0 else r
        two = 2.0 * share[full]  # the locked statics per unit of F (both fingers alike)
        fp[full], fd[full] = table.locked(two, scale)
        g = 1.0 if delay == 0 else 2.0  # d(two)/dF̂
        gp[full], gd[full] = g * table.gain_proximal, g * table.gain_distal
    else:
        fp[full], fd[full] = table.pivot_proximal * force[full], table.pivot_distal * force[full]
        gp[full], gd[full] = table.pivot_proximal, table.pivot_distal
    return fp, fd, gp, gd


def estimate_contact_forces(position: np.ndarray, force: np.ndarray, force_sigma: np.ndarray | float,
                            diameter: float, gripper: GripperModel, *, method: str = "kinetostatic",
                            diameter_sigma: float = 0.0, pose: np.ndarray | None = None,
                            onset_x: float | None = None, stiffness_scale: float = 1.0,
                            finger_delay: float = 0.0, finger_delay_sigma: float = 0.0) -> ContactForceEstimate:
    """Contact forces of one finger over time from F̂ and X (module notes).

    Parameters
    ----------
    position : (n,) array
        Slider position X per sample [m].
    force : (n,) array
        Estimated actuator force F̂ [N].
    force_sigma : (n,) array or float
        1-sigma of F̂ [N].
    diameter : float
        Estimated object diameter [m].
    gripper : GripperModel
        Nominal symmetric model.
    method : str
        ``"kinetostatic"`` (hinge stiffness) or ``"pivot"`` (eqs 6-15).
    diameter_sigma : float
        1-sigma of the diameter [m].
    pose : (n,) int array or None
        Pose code per sample (:class:`~sensgrip.mechanics.Pose`); None takes the model's pose
        at the aligned X.
    onset_x : float or None
        Detected proximal onset [m]; aligns X to the model's onset (module notes).
    stiffness_scale : float
        Hinge-stiffness factor of the built gripper against the model [-] (kinetostatic;
        :func:`hinge_scale_from_lock` measures it).
    finger_delay : float
        Slider travel by which the second finger touches after the first [m] (the width of
        transition region I, e.g. est's ``TransitionRegion``); 0 for a symmetric gripper
        (module notes).  Kinetostatic method only.
    finger_delay_sigma : float
        Its 1-sigma [m].

    Returns
    -------
    ContactForceEstimate

    Raises
    ------
    ObjectSizeError
        Full-contact samples on a disk where the model has no full contact; a disk outside the
        graspable range.
    """
    owner = "estimate_contact_forces"
    method = require_choice(owner, "method", method, CONTACT_FORCE_METHODS)
    x = as_signal(owner, "position", position, "m")
    f = as_signal(owner, "force", force, "N")
    require_same_length(owner, position=x, force=f)
    if np.ndim(force_sigma) == 0:
        sf = np.full(x.size, require_non_negative(owner, "force_sigma", force_sigma, "N"))
    else:
        sf = as_signal(owner, "force_sigma", force_sigma, "N")
        require_same_length(owner, position=x, force_sigma=sf)
        if np.any(sf < 0):
            raise InputError(f"{owner}: force_sigma must be non-negative [N]")
    sd = require_non_negative(owner, "diameter_sigma", diameter_sigma, "m")
    scale = require_positive(owner, "stiffness_scale", stiffness_scale, "-")
    if onset_x is not None:
        onset_x = require_finite(owner, "onset_x", onset_x, "m")
    table = contact_force_table(gripper, diameter)
    if pose is None:
        codes = table.model_pose(_aligned(table, x, onset_x))
    else:
        codes = np.asarray(pose)
        if codes.shape != x.shape or codes.dtype.kind not in "iu" or not np.all(np.isin(codes, [int(p) for p in Pose])):
            raise InputError(f"{owner}: pose must hold one Pose code (0, 1, 2) per sample, got shape "
                             f"{codes.shape} and dtype {codes.dtype}")
        codes = codes.astype(np.int64)
    delay = require_non_negative(owner, "finger_delay", finger_delay, "m")
    s_delay = require_non_negative(owner, "finger_delay_sigma", finger_delay_sigma, "m")
    if method == "pivot":
        delay = s_delay = 0.0  # frictionless pivots: eq 6's symmetric share (module notes)
    fp, fd, gp, gd = _forces(table, method, x, f, codes, scale, onset_x, delay)
    var_p, var_d = (gp * sf) ** 2, (gd * sf) ** 2
    if sd > 0:
        hi = _forces(contact_force_table(gripper, diameter + DIAMETER_STEP), method, x, f, codes, scale, onset_x, delay)
        lo = _forces(contact_force_table(gripper, diameter - DIAMETER_STEP), method, x, f, codes, scale, onset_x, delay)
        var_p += ((hi[0] - lo[0]) / (2 * DIAMETER_STEP) * sd) ** 2
        var_d += ((hi[1] - lo[1]) / (2 * DIAMETER_STEP) * sd) ** 2
    if s_delay > 0:
        h = min(s_delay, 0.05 * MM)
        hi = _forces(table, method, x, f, codes, scale, onset_x, delay + h)
        lo = _forces(table, method, x, f, codes, scale, onset_x, max(delay - h, 0.0))
        step = delay + h - max(delay - h, 0.0)
        var_p += ((hi[0] - lo[0]) / step * s_delay) ** 2
        var_d += ((hi[1] - lo[1]) / step * s_delay) ** 2
    defined = np.ones(x.size, bool) if method == "kinetostatic" else codes != Pose.HALF_CONTACT
    return ContactForceEstimate(proximal=fp, distal=fd, proximal_sigma=np.sqrt(var_p), distal_sigma=np.sqrt(var_d),
                                method=method, pose=codes, defined=defined)
