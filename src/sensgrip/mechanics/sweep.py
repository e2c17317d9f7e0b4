"""Quasi-static sweeps of the slider: the gripper's answer at every X.

:func:`simulate_sweep` solves the equilibrium along a grid of slider positions, warm-started
along the sweep: each branch (a stretch with a fixed set of closed rigid contacts) is solved
in one batch from the tangent predictor of the branch start, and contact events are located
exactly between grid points:

* touch: the gap of an open contact reaches zero (found by Newton on X with the analytic
  d gap / dX), the contact closes;
* lift-off: the normal force of a closed contact reaches zero, the contact opens;
* lock: with a rigid object, a finger with both phalanges in contact has no motion left, so
  the slider cannot move further.  The remaining rows continue under force control at the
  lock position, up to ``f_max`` (the rigid-object limit of a grasp: contact forces grow
  linearly with the actuator force, eq 16), with infinite drive stiffness.
* lift-off in the locked grasp: if a closed contact's force falls to zero as the force rises,
  the force-controlled rows end there (a lift-off event) and the finger, free again, moves on:
  position control resumes from that state over the grid rows not yet solved, so the result
  then has more rows than the grid (``x`` stays non-decreasing).

Every branch ends at its first event, whatever the grid: continuation never follows a branch
past a flagged row (:mod:`~sensgrip.mechanics.continuation`), so a loop that would toggle on
the penetrating continuation of a branch cannot fail a sweep, and the grid changes only which
rows are reported, never the events.

With a compliant object (a force law such as the penalty law of eq 21) there are no events in
the solver: contact forces follow from penetration and the sweep is one smooth batch.

Up to the first touch of a rigid object the gripper closes freely, and the free closing motion
does not depend on the object: the model solves it once per grid (:func:`free_motion`) and a
sweep takes those rows from it, evaluating only its own gaps along them, then locates the first
touch between the last open row and the first penetrating one as any other event.

The parts live in their own modules: branch following in :mod:`~sensgrip.mechanics.continuation`,
event location and locking in :mod:`~sensgrip.mechanics.events`, force control after a lock in
:mod:`~sensgrip.mechanics.locked`, the result type in :mod:`~sensgrip.mechanics.result`.  This
module is the loop that strings them together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sensgrip.design.model import GROUND, GripperDesign
from sensgrip.errors import DesignError, InputError, LinkageClosureError, ObjectSizeError, SolverError, StrokeError
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.continuation import follow_branch, solve_from
from sensgrip.mechanics.events import (EVENT_X_SLACK, GAP_TOL, first_violation, is_locked, locate_event, lock_events,
                                       predicted_event, violations)
from sensgrip.mechanics.linkage import Mechanism, compile_mechanism, evaluate
from sensgrip.mechanics.locked import LockedRows, locked_statics, resume_after_lift_off
from sensgrip.mechanics.result import ContactEvent, ContactLabel, EventKind, MovingRows, SweepResult, build_result
from sensgrip.mechanics.solver import Equilibrium, Solver, contact_starts, contact_state
from sensgrip.units import MM

__all__ = ["ContactEvent", "ContactLabel", "EventKind", "GripperModel", "SweepResult", "free_drive_stiffness",
           "graspable_diameters", "simulate_sweep"]

#: rows solved together in one Newton batch
CHUNK = 256
#: solvers a model keeps, one per (disk, mechanism), the most recently used ones: an analysis of a
#: locking grasp sweeps ~100 compliant disks of as many stiffnesses (the branch fit's search), each a new
#: key; unbounded, a streaming monitor or a batch of logs kept every one (~4 kB each, never released)
SOLVERS_KEPT = 64
#: free closing motions a model keeps (one per grid and mechanism, the most recent ones), and the
#: largest grid that uses one [rows] (~5 MB kept): a twin, a size inversion or a demo sweeps many
#: disks on one grid; a longer grid follows its first branch only up to the first touch
FREE_MOTION_GRIDS = 4
FREE_MOTION_MAX_ROWS = 20_000
#: largest grid [rows] whose free motion keeps its contact starts too (FreeMotion.starts: 3.5 MB at
#: 4096 rows of two fingers, ~3.5x the rows' own size; the rotated terms are most of it): a longer
#: grid's sweeps evaluate them for every disk, as every grid's did before
FREE_STARTS_MAX_ROWS = 4096
#: rows per Newton batch of the free motion: no contacts enter it, so its batches are small
#: (N x (nb + m)^2 doubles: 10 MB at 4096 rows of two fingers) and few batches cost fewer
#: assemblies than CHUNK's
FREE_MOTION_CHUNK = 4096
#: a batch stops this factor past the predicted event (the prediction is linear, the event
#: may come later: the distal gap of a finger whose proximal phalanx has just touched closes
#: ~10 % later than its tangent says).  Overshooting is cheap, falling short is not: rows past
#: the event cost only the coarse pass (continuation.solve_from ends the fine pass at the
#: first flagged coarse row), while a batch that ends before the event costs a whole new
#: batch (three to four Newton assemblies); 1.5 saves one on 91-93 mm (20 -> 17 assemblies a
#: 401-step sweep on 92 mm, counted before the free motion was kept) ...
EVENT_OVERSHOOT = 1.5
#: ... plus this many rows, so that the event row itself is in the batch
EVENT_MARGIN_ROWS = 3
#: penetration of the as-built pose beyond which a disk is "too large" [m]
OVERLAP_TOL = 1e-9
#: relative slack on the stroke bound of the grid: round-off of a grid built up to the stroke
STROKE_RTOL = 1e-12
#: bracket [m] and bisection steps of graspable_diameters: 1 mm to 0.5 m holds any gripper of
#: this kind; 60 halvings take the 0.5 m bracket below 1e-18 m, round-off of the diameter
GRASP_BRACKET = (1e-3, 0.5)
GRASP_BISECTIONS = 60
#: lateral velocity [m per m of X] of the proximal axis end at X = 0 above which the gripper is
#: refused as opening (:func:`_check_closes`): the presets close at about -1.2 m/m (eq 18,
#: -0.0217 rad/mm on a 55 mm lever), a reversed slider at +1.2; 1e-6 m/m (1 nm per mm of X) is
#: far above the solver's round-off and far below any linkage that moves at all
OPENING_SPEED_TOL = 1e-6


class GripperModel:
    """A design compiled once, solved for any object: the thin wiring class.

    Parameters
    ----------
    design : GripperDesign
    left : GripperDesign or None
        A different left finger (e.g. with print tolerances); None mirrors ``design``.
    """

    def __init__(self, design: GripperDesign, left: GripperDesign | None = None) -> None:
        self.design = design
        self.left = left
        self.mechanism: Mechanism = compile_mechanism(design, left=left)
        #: the right finger alone: stands for both when gripper and object are symmetric
        self.half_mechanism: Mechanism | None = compile_mechanism(design, fingers=("r",)) if left is None else None
        self._solvers: dict[object, Solver] = {}
        self._graspable: tuple[float, float] | None = None  # cache of graspable_diameters()
        #: cache of free_stroke_end(): the free pose at the end of the stroke, or the error
        #: raised where the free motion cannot reach it
        self._free_end: Equilibrium | LinkageClosureError | None = None
        #: cache of free_motion(): (mechanism is the half one, grid bytes) -> its rows, or None where
        #: the free motion cannot follow the whole grid (most recent last)
        self._free_motion: dict[tuple[bool, bytes], FreeMotion | None] = {}
        _check_closes(self)

    def solver(self, disk: Disk | None, symmetric: bool | None = None) -> Solver:
        """The solver for ``disk``; one finger only when gripper and object are symmetric."""
        if symmetric is None:
            symmetric = disk is None or abs(float(disk.centre_xy[1])) == 0.0
        symmetric = symmetric and self.half_mechanism is not None
        key = (disk, symmetric)
        cache = self._solvers
        solver = cache.pop(key, None)  # re-inserted below: most recent last
        if solver is None:
            solver = Solver(self.half_mechanism if symmetric else self.mechanism, disk)
        cache[key] = solver
        while len(cache) > SOLVERS_KEPT:
            cache.pop(next(iter(cache)))
        return solver

    def sweep(self, x: np.ndarray, disk: Disk | None = None, f_max: float | None = None,
              symmetric: bool | None = None, keep_partial: bool = False) -> SweepResult:
        """See :func:`simulate_sweep`."""
        return simulate_sweep(self, x, disk, f_max=f_max, symmetric=symmetric, keep_partial=keep_partial)


def _check_closes(model: GripperModel) -> None:
    """Refuse a design whose fingers open as X grows from 0 (``[slider].direction`` reversed).

    sensgrip's slider coordinate closes the gripper (:class:`~sensgrip.design.model.Slider`):
    the graspable range, the size estimate and the twin all read X > 0 as closing.  A design
    with its slider direction reversed still solves, and every later message is wrong (a
    "graspable range" from 129 to 106 mm, a disk "too small").  Closing is read from the free
    motion's tangent at X = 0 (the as-built pose, one linear solve): the far end of each
    finger's proximal axis must move towards the centre line, i.e. its lateral velocity
    (in the finger's own frame) must not exceed :data:`OPENING_SPEED_TOL`.  A tangent that is
    not finite (a loop at a toggle in the as-built pose) is left to the sweep, which names it.
    """
    design = model.design
    mech = model.half_mechanism or model.mechanism
    d_delta = model.solver(None, symmetric=model.half_mechanism is not None).at_rest().d_delta[0]
    axis = design.proximal
    palm = next(h for h in design.hinges if set(h.bodies) == {GROUND, axis.body})  # the design checks it exists
    lever = axis.end[0] - palm.position[0]  # the axis end turns about the palm hinge: v_y = omega * lever
    for fi, finger in enumerate(mech.fingers):
        omega = d_delta[mech.proximal_body[fi]] * (1.0 if finger == "r" else -1.0)  # in the finger's frame
        speed = float(omega * lever)
        if not np.isfinite(speed) or speed <= OPENING_SPEED_TOL:
            continue
        end = next((n for n, xy in design.points.items() if xy == axis.end), "its end")
        u = design.slider.direction
        raise DesignError(
            f"design {design.name!r}: X > 0 opens this gripper: with [slider] direction = [{u[0] + 0.0:g}, {u[1] + 0.0:g}] the "
            f"{'proximal' if finger == 'r' else 'left finger' + chr(39) + 's proximal'} phalanx moves its "
            f"point {end!r} away from the centre line as X grows ({speed:.3g} mm per mm of X at X = 0); the slider "
            f"direction opens instead of closing: reverse it ([slider] direction = [{0.0 - u[0]:g}, {0.0 - u[1]:g}]) so that "
            "X > 0 closes the fingers")


def _gaps(mech: Mechanism, delta: np.ndarray, x: float, disk: Disk) -> np.ndarray:
    """Contact gaps (nc,) of a configuration to a disk [m]."""
    d = np.atleast_2d(delta)
    cos, sin = np.cos(d), np.sin(d)
    pts, prx, pry = evaluate(mech.contact_starts, cos, sin, np.array([x]), mech.slider_direction)
    return contact_state(mech, disk, cos, sin, pts, prx, pry, need_hess=False).gap[0]


def free_stroke_end(model: GripperModel) -> Equilibrium:
    """The free (no object) equilibrium at the end of the stroke, on the half mechanism when the
    gripper is symmetric (else on both fingers); cached on the model.

    Raises
    ------
    LinkageClosureError
        The free closing motion cannot reach the end of the stroke (a loop toggles before it).
    """
    if model._free_end is None:
        mech = model.half_mechanism or model.mechanism
        try:
            model._free_end = follow_branch(model.solver(None, symmetric=model.half_mechanism is not None), 0.0,
                                            model.design.slider.stroke, np.zeros(mech.n_bodies),
                                            np.zeros(mech.n_constraints), np.zeros(0), np.zeros(0, bool))
        except LinkageClosureError as err:
            model._free_end = err
    if isinstance(model._free_end, LinkageClosureError):
        raise model._free_end
    return model._free_end


@dataclass(frozen=True, slots=True)
class FreeMotion:
    """The free closing motion on one grid, as a model keeps it (:func:`free_motion`).

    Attributes
    ----------
    rows : Equilibrium
        The equilibria without an object, one per grid row.
    starts : tuple of ndarray, or None
        Their body phasors and contact segments' start points with the rotated terms
        (:func:`~sensgrip.mechanics.solver.contact_starts`): the part of every object's gaps that
        does not depend on the object, evaluated once with the rows, not for every disk swept
        (~80 us of a warm 401-step sweep's ~5 ms); None beyond :data:`FREE_STARTS_MAX_ROWS` rows.
    """

    rows: Equilibrium
    starts: tuple[np.ndarray, np.ndarray, np.ndarray] | None


def free_motion(model: GripperModel, solver: Solver, x: np.ndarray) -> FreeMotion | None:
    """The free (no object) closing motion on the grid ``x`` (``x[0] = 0``), on the mechanism of
    ``solver``; None where it cannot follow the whole grid (a loop toggles within it).

    It does not depend on the object, so a model solves it once per grid and keeps it (the
    last :data:`FREE_MOTION_GRIDS` grids): a sweep on a rigid object of up to
    :data:`FREE_MOTION_MAX_ROWS` rows takes its rows up to the first touch from here, and only
    evaluates its gaps along them (:meth:`~sensgrip.mechanics.solver.Solver.with_open_contacts`,
    from the contact starts kept with the rows).
    """
    half = solver.mech is model.half_mechanism
    key = (half, x.tobytes())
    cache = model._free_motion
    if key in cache:
        cache[key] = cache.pop(key)  # most recent last
        return cache[key]
    free_solver = model.solver(None, symmetric=half)
    cur = free_solver.at_rest()
    parts = [cur]
    try:
        for i in range(1, x.size, FREE_MOTION_CHUNK):
            rows = solve_from(free_solver, cur, x[i:i + FREE_MOTION_CHUNK], np.zeros(0, bool))
            parts.append(rows)
            cur = rows.take(-1)
        rows = Equilibrium.concat(parts)
    except SolverError:  # a toggle or singular position on the grid: the sweep follows its branches itself
        motion = None
    else:
        motion = FreeMotion(rows, contact_starts(free_solver.mech, rows.x, rows.delta)
                            if x.size <= FREE_STARTS_MAX_ROWS else None)
    cache[key] = motion
    while len(cache) > FREE_MOTION_GRIDS:
        cache.pop(next(iter(cache)))
    return motion


def graspable_diameters(model: GripperModel) -> tuple[float, float]:
    """Smallest and largest centred disk (touching the palm) the gripper can grasp [m].

    Largest: the open gripper (X = 0) just clears it.  Smallest: the gripper closed freely to
    the end of its stroke just touches it.  Found by bisection on the contact gaps.

    Raises
    ------
    LinkageClosureError
        The free closing motion toggles before the end of the stroke (no smallest disk then).
    """
    if model._graspable is not None:
        return model._graspable
    mech = model.half_mechanism or model.mechanism
    free = free_stroke_end(model)

    def touches(d: float, delta: np.ndarray, x: float) -> bool:
        return bool(np.min(_gaps(mech, delta, x, Disk(d))) < 0.0)

    def bisect(delta: np.ndarray, x: float) -> float:
        lo, hi = GRASP_BRACKET
        for _ in range(GRASP_BISECTIONS):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if touches(mid, delta, x) else (mid, hi)
        return lo

    model._graspable = (bisect(free.delta[0], float(free.x[0])), bisect(np.zeros(mech.n_bodies), 0.0))
    return model._graspable


#: slider positions of the free sweep :func:`free_drive_stiffness` reads its maximum on [-]
FREE_STIFFNESS_POINTS = 201


def free_drive_stiffness(model: GripperModel) -> float:
    """The design's largest free drive stiffness over its stroke [N/m]: the model swept without an object
    on :data:`FREE_STIFFNESS_POINTS` positions (the free motion of that grid is kept by the model).  What a
    contact level must stand above, and what a log's contact-free path is checked against."""
    return float(np.max(model.sweep(np.linspace(0.0, model.design.slider.stroke, FREE_STIFFNESS_POINTS)).stiffness))


def _graspable_note(model: GripperModel) -> str:
    """'(a centred disk touching the palm must be a to b mm)' for messages, or '' when the free
    motion cannot reach the end of the stroke."""
    try:
        d_min, d_max = graspable_diameters(model)
    except LinkageClosureError:
        return ""
    if d_min > d_max:
        # closed freely to the end of the stroke the gripper is more open than at X = 0 (it closes, then
        # opens again): no range of centred disks is grasped, and an inverted range would say nothing
        return (f" (closed freely to the end of its stroke the gripper is more open than at X = 0: it touches only "
                f"centred disks above {d_min / MM:.1f} mm there, and the open gripper clears only those below "
                f"{d_max / MM:.1f} mm)")
    return f" (a centred disk touching the palm must be {d_min / MM:.1f} to {d_max / MM:.1f} mm)"


def _check_grid(design: GripperDesign, x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 1:
        raise InputError(f"x must be a non-empty 1-D array of slider positions [m], got shape {x.shape}")
    if not np.isfinite(x).all():
        raise InputError("x holds NaN or inf; slider positions must be finite [m]")
    # (comparisons of neighbours and the extremes: the same tests as np.diff and np.abs on finite x, in
    # fewer array operations)
    if x.size > 1 and not (x[1:] > x[:-1]).all():
        i = int(np.argmax(~(x[1:] > x[:-1])))
        raise InputError(f"x must increase strictly: x[{i}] = {x[i]:.6g} m, x[{i + 1}] = {x[i + 1]:.6g} m")
    stroke = design.slider.stroke
    if max(x.max(), -x.min()) > stroke * (1 + STROKE_RTOL):
        worst = float(x[np.argmax(np.abs(x))])
        raise StrokeError(
            f"slider position X = {worst / MM:.4g} mm is beyond the stroke of design {design.name!r} "
            f"(|X| <= {stroke / MM:.4g} mm)"
        )
    return x


def _check_object(model: GripperModel, mech: Mechanism, disk: Disk) -> None:
    """Refuse a disk the open gripper already overlaps (too large)."""
    gap0 = _gaps(mech, np.zeros(mech.n_bodies), 0.0, disk)  # the open (as-built) gripper
    if np.any(gap0 < -OVERLAP_TOL):
        c = mech.contacts[int(np.argmin(gap0))]
        offset = float(disk.centre_xy[1])
        if offset != 0.0:
            # off the centre line the offset, not only the size, makes the overlap: say so, and
            # whether the same disk centred would clear the open gripper
            centred = Disk(disk.diameter, center=(float(disk.centre_xy[0]), 0.0), law=disk.law)
            clears = bool(np.all(_gaps(mech, np.zeros(mech.n_bodies), 0.0, centred) >= -OVERLAP_TOL))
            raise ObjectSizeError(
                f"the {disk.describe()}, {abs(offset) / MM:.4g} mm off the centre line, overlaps the open gripper "
                f"(X = 0) of design {model.design.name!r} at that offset: the {c.role.value} phalanx of the "
                f"{'right' if c.finger == 'r' else 'left'} finger (contact {c.name!r}) already enters it by "
                f"{-gap0.min() / MM:.4g} mm; "
                + ("centred, the same disk clears it" if clears else "even centred the disk overlaps it")
                + f"{_graspable_note(model)}")
        raise ObjectSizeError(
            f"the {disk.describe()} is too large for design {model.design.name!r}: the open gripper (X = 0) "
            f"already overlaps it with the {c.role.value} phalanx (contact {c.name!r}) by {-gap0.min() / MM:.4g} mm"
            f"{_graspable_note(model)}"
        )


def _check_reached(model: GripperModel, disk: Disk, result: SweepResult) -> None:
    """Refuse a disk on the centre line that the gripper never touches (too small).

    Never touched means: no row of the sweep touches it, and neither does the gripper closed
    freely to the end of its stroke.  The test is on this disk where it is, so a disk away from
    the palm that only the distal phalanx reaches is accepted.  Where the free motion cannot
    reach the end of the stroke (a loop toggles beyond the sweep's range) nothing is refused:
    the rows asked for are valid, and the object may lie beyond them.
    """
    if disk.centre_xy[1] != 0.0 or result.events or np.any(result.segment_in_contact):
        return
    try:
        end = free_stroke_end(model)
    except LinkageClosureError:
        return
    mech = model.half_mechanism or model.mechanism
    if np.min(_gaps(mech, end.delta[0], float(end.x[0]), disk)) < 0.0:
        return
    raise ObjectSizeError(
        f"the {disk.describe()} is too small for design {model.design.name!r}: closed to the end of its "
        f"stroke ({model.design.slider.stroke / MM:.4g} mm) the gripper does not touch it{_graspable_note(model)}"
    )


def _solve_batch(solver: Solver, cur: Equilibrium, xs: np.ndarray, active: np.ndarray, stop) -> Equilibrium:
    """The rows ``xs`` solved from ``cur`` (``cur`` itself first when ``xs`` starts at its X)."""
    if xs[0] == cur.x[0]:
        if xs.size == 1:
            return cur
        return Equilibrium.concat([cur, solve_from(solver, cur, xs[1:], active, stop)])
    return solve_from(solver, cur, xs, active, stop)


def _solvable_prefix(solver: Solver, cur: Equilibrium, xs: np.ndarray, active: np.ndarray,
                     stop, failure: SolverError) -> tuple[Equilibrium | None, int, bool]:
    """The longest prefix of ``xs`` that solves from ``cur``, its length, and whether the row after
    it is known to fail; (None, 0, True) when not even its first row (beyond ``cur``) does.

    Where ``failure`` says how far the branch was followed (:attr:`LinkageClosureError.x_reached`),
    the prefix is the rows up to there, solved once; otherwise (or should that solve fail) it is
    found by halving the batch.  (Each failed attempt follows the branch into the toggle with
    every step halving: on the nylon design's 94 mm, 3e4 N/m disk a second apiece, and halving
    took ten of them.)
    """
    reached = getattr(failure, "x_reached", None)
    if reached is not None:
        m = int(np.searchsorted(xs, reached, side="right"))
        if m == 0 or (m == 1 and xs[0] == cur.x[0]):
            return None, 0, True
        try:
            return _solve_batch(solver, cur, xs[:m], active, stop), m, True
        except SolverError:
            pass  # not the same path after all: search by halving
    m = xs.size // 2
    while m >= 1 and not (m == 1 and xs[0] == cur.x[0]):
        try:
            return _solve_batch(solver, cur, xs[:m], active, stop), m, False
        except SolverError:
            m //= 2
    return None, 0, True


def simulate_sweep(model: GripperModel, x: np.ndarray, disk: Disk | None = None,
                   f_max: float | None = None, symmetric: bool | None = None,
                   keep_partial: bool = False) -> SweepResult:
    """Solve the gripper along slider positions ``x`` (increasing) with an optional object.

    Parameters
    ----------
    model : GripperModel
        The compiled design.
    x : array, shape (N,)
        Slider positions, strictly increasing, within the stroke [m].
    disk : Disk or None
        The object (rigid or compliant); None for a free closing motion.
    f_max : float or None
        Rigid object only: actuator force up to which the rows after a lock are continued
        under force control [N]; None stops the sweep at the lock.  If a contact lifts off
        first, position control resumes there (see the module docstring); where the pose that is
        left cannot be followed (a remaining contact that blocks the slider, an event that cannot
        be located), the rows end at the last equilibrium solved.
    symmetric : bool or None
        Solve one finger and mirror it (exact for a symmetric gripper and a centred object);
        None decides from the object's position, False forces the two-finger model.
    keep_partial : bool
        Compliant object only: where the linkage cannot follow the slider (a loop reaches a
        toggle, the solver fails), return the rows solved up to there (to within one grid row)
        with :attr:`SweepResult.stopped` saying why, instead of raising, as a rigid sweep does
        beyond a lift-off.  The rows solved are the same as without it.

    Returns
    -------
    SweepResult

    Raises
    ------
    StrokeError, InputError
        Bad grid.
    ObjectSizeError
        The disk overlaps the gripper in the as-built pose (too large), or a disk on the centre
        line is touched neither by the sweep nor by the gripper closed freely to the end of its
        stroke (too small).
    LinkageClosureError
        The loops cannot close at some X (the message names it).
    SolverError
        A grasp that locks again where a contact has just lifted off (degenerate).
    """
    x = _check_grid(model.design, x)
    if f_max is not None and not (np.isfinite(f_max) and f_max > 0):
        raise InputError(f"f_max must be a positive force [N] or None, got {f_max!r}")
    solver = model.solver(disk, symmetric)
    mech = solver.mech
    if disk is not None and not solver.object_checked:
        _check_object(model, mech, disk)  # raises, or holds for every sweep of this solver
        solver.object_checked = True

    # Start: the as-built pose is the equilibrium at X = 0 (stress-free, the object clears it);
    # other first grid points are reached by continuation from there.
    start = solver.at_rest()
    if x[0] != 0.0:
        start = follow_branch(solver, 0.0, x[0], start.delta[0], start.lam[0], start.nu[0],
                              np.zeros(solver.n_multipliers, bool), start_eq=start)

    # active: the closed unilateral contacts (none for a force law, which has no active set)
    active = np.zeros(solver.n_multipliers, bool)
    segments: list[MovingRows | LockedRows] = []
    events: list[ContactEvent] = []
    cur = start
    i = 0
    last_lock_x = -np.inf
    # position control resumed after a lift-off: beyond it a failure ends the rows (below)
    after_lift_off = False
    # a compliant object with keep_partial: a failure to follow the slider ends the rows too (below)
    partial = keep_partial and disk is not None and not solver.n_multipliers
    stopped = ""
    # where the grasp locks at an event: the event solve's KKT Jacobian there, if kept (the locked
    # statics take the frozen pose's blocks from it)
    lock_kkt = None
    # Up to the first touch of a rigid object (or all along without one) the gripper closes
    # freely: those rows come from the model's free motion on this grid, only the gaps are new.
    # (Not for grids beyond FREE_MOTION_MAX_ROWS: the whole grid's free motion would be solved and
    # held before the first touch is known.)
    use_free = x[0] == 0.0 and x.size <= FREE_MOTION_MAX_ROWS and (disk is None or solver.n_multipliers)
    free = free_motion(model, solver, x) if use_free else None
    if free is not None:
        # (on a rigid object only the rows up to the first penetrating one are needed)
        batch = free.rows if disk is None else solver.with_open_contacts(free.rows, until_gap=-GAP_TOL,
                                                                          starts=free.starts)
        k = first_violation(solver, batch, active)
        if k is None:
            segments.append(MovingRows(batch, active))
            i = x.size
        else:
            if k > 0:
                segments.append(MovingRows(batch.take(slice(0, k)), active))
                cur = batch.take(k - 1)
                i = k
            cur, active, new_events, lock_kkt = locate_event(solver, cur, batch.take(k), active)
            events.extend(new_events)
            if is_locked(mech, active):
                events.extend(lock_events(mech, cur, active))
    while i < x.size:
        if is_locked(mech, active):
            if cur.x[0] <= last_lock_x + EVENT_X_SLACK:
                raise SolverError(
                    f"design {model.design.name!r}, {disk.describe()}: the grasp locks again at X = "
                    f"{cur.x[0] / MM:.6g} mm right after a contact lifted off there; it neither holds nor releases")
            last_lock_x = float(cur.x[0])
            if f_max is None or f_max <= cur.force[0]:
                break
            # force control: the remaining grid rows' worth of forces up to f_max
            forced = locked_statics(solver, cur, active, np.linspace(cur.force[0], f_max, x.size - i + 1)[1:],
                                    kkt=lock_kkt)
            segments.append(forced)
            events.extend(forced.events)
            if not forced.events:
                break  # f_max reached with the grasp held
            # A contact lifted off: the finger is free to move again, so position control
            # resumes at the lift-off state and carries on over the remaining grid rows.
            cur, active = resume_after_lift_off(solver, forced)
            lock_kkt = None
            after_lift_off = True
            continue
        j = min(i + CHUNK, x.size)
        x_event = predicted_event(solver, cur, active)
        if x_event is not None:
            # stop the batch past the predicted event: rows far beyond it are wasted work
            reach = cur.x[0] + EVENT_OVERSHOOT * (x_event - cur.x[0])
            j = min(j, max(i + 2, int(np.searchsorted(x, reach)) + EVENT_MARGIN_ROWS))
        xs = x[i:j]

        def stop(eq: Equilibrium, active: np.ndarray = active) -> np.ndarray:
            return violations(solver, eq, active)

        fails_after = ""  # why the row after this batch is known to fail (keep_partial), else ""
        try:
            batch = _solve_batch(solver, cur, xs, active, stop)
        except SolverError as exc:
            if partial:
                # keep what can be solved: the longest prefix of the batch; where the row after it is
                # known to fail, the rows end there (below), else the next pass starts from its end
                # and fails on its first row, where the rows then end
                batch, m, ends = _solvable_prefix(solver, cur, xs, active, stop, exc)
                if batch is None:
                    stopped = str(exc)
                    break
                j = i + m
                xs = xs[:m]
                fails_after = str(exc) if ends else ""
            elif not after_lift_off:
                raise
            else:
                # beyond a lift-off, the pose that is left may not be followed: on a large disk (95.5-96.5 mm
                # on the nylon design, 7-8 N) the distal phalanx alone blocks the slider within 0.1 mm (a
                # geometric lock the force-controlled statics of a frozen pose does not cover).  The rows
                # end at the last equilibrium solved, as a lock without f_max ends at the lock; the rows
                # solved are the same on every grid, where they end moves by at most one batch
                break
        k = first_violation(solver, batch, active)
        if k is None:
            segments.append(MovingRows(batch, active))
            cur = batch.take(-1)
            i = j
            if fails_after:  # no event within the kept rows: they end where the branch did
                stopped = fails_after
                break
            continue
        if k > 0:
            segments.append(MovingRows(batch.take(slice(0, k)), active))
            cur = batch.take(k - 1)
            i += k
        # locate the event between cur.x and batch.x[k]
        try:
            cur, active, new_events, lock_kkt = locate_event(solver, cur, batch.take(k), active)
        except SolverError:
            if not after_lift_off:
                raise
            break  # as above: the rows end at the last equilibrium before the event
        events.extend(new_events)
        if is_locked(mech, active):
            events.extend(lock_events(mech, cur, active))

    result = build_result(mech, model.design, disk, segments, events, stopped=stopped)
    if disk is not None:
        _check_reached(model, disk, result)
    return result
