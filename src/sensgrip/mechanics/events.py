"""Contact events of a unilateral (rigid) contact law: detection, exact location, locking.

Between two grid rows on one branch, an open contact whose gap turns negative touches and a
closed contact whose multiplier turns negative lifts off.  :func:`locate_event` finds the
first such event by Newton on the slider position (the solver's
:meth:`~sensgrip.mechanics.solver.Solver.solve_event`) and returns the state there with the new
active set; :func:`is_locked` tells when a finger has no motion left.  A force law has no
events (its forces follow from the gaps), so every function here is a no-op for it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from sensgrip.errors import ConvergenceError
from sensgrip.mechanics.linkage import Mechanism, finger_angles
from sensgrip.mechanics.result import ALL_CONTACTS, ContactEvent, EventKind
from sensgrip.mechanics.solver import Equilibrium, Solver
from sensgrip.units import MM

#: contact gap below which a rigid contact counts as touching [m]
GAP_TOL = 1e-12
#: normal force below which a closed rigid contact counts as lifting off [N]
FORCE_TOL = 1e-9
#: at a located event, other contacts within these of their own switch point switch with it
#: (the two fingers of a symmetric gripper touch at the same X): a gap [m] and a force [N].
#: Looser than GAP_TOL / FORCE_TOL because the event solve converges in X, not in the other
#: contacts' values, yet far below anything a grid step moves (~1e-6 m, ~1e-3 N).
SWITCH_GAP_TOL = 1e-10
SWITCH_FORCE_TOL = 1e-7
#: slack [m] on the interval (a.x, b.x] an event solve must land in: round-off of X
EVENT_X_SLACK = 1e-12


def violations(solver: Solver, eq: Equilibrium, active: np.ndarray) -> np.ndarray:
    """(N,) bool: rows of ``eq`` where an open contact penetrates or a closed one pulls (an event
    has happened by that row); all False for a force law."""
    if not solver.n_multipliers:
        return np.zeros(eq.x.size, bool)
    # each contact's switching quantity against its own bound, in one comparison (the same test as
    # gap < -GAP_TOL where open and nu < -FORCE_TOL where closed, in half the array operations)
    bound = np.where(active, -FORCE_TOL, -GAP_TOL)
    return (np.where(active, eq.nu, eq.gap) < bound).any(axis=1)


def first_violation(solver: Solver, eq: Equilibrium, active: np.ndarray) -> int | None:
    """First row of ``eq`` where an open contact penetrates or a closed one pulls; None if none."""
    rows = np.flatnonzero(violations(solver, eq, active))
    return int(rows[0]) if rows.size else None


def predicted_event(solver: Solver, cur: Equilibrium, active: np.ndarray) -> float | None:
    """First zero of the linearly extrapolated gaps (open) and forces (closed) beyond cur [m].

    Only a hint for the batch length: a gap whose slope is zero here (a distal phalanx whose
    nearest point is the hinge held still by the proximal contact) has no predicted zero, yet
    may close later.  Correctness does not rest on it: every batch ends at its first flagged
    row (:func:`violations`), however long it is.
    """
    if not solver.n_multipliers:
        return None
    act = active.tolist()
    val = _switching(act, cur.nu[0], cur.gap[0])
    dval = _switching(act, cur.d_nu[0], cur.d_gap[0])
    # (as numpy's where did: a NaN slope fails "d < 0" and a NaN step "> 0", so neither counts)
    dx = [-v / d for v, d in zip(val, dval) if d < 0]
    dx = [d for d in dx if d > 0]
    return float(cur.x[0] + min(dx)) if dx and math.isfinite(min(dx)) else None


def locate_event(solver: Solver, a: Equilibrium, b: Equilibrium,
                 active: np.ndarray) -> tuple[Equilibrium, np.ndarray, list[ContactEvent], np.ndarray | None]:
    """Find the first contact event in (a.x, b.x] and return the state there with the new set.

    Returns
    -------
    Equilibrium, ndarray, list of ContactEvent, ndarray or None
        The state at the event (with the tangent of the new branch, unless the grasp locks
        there), the new active set, the events, and, where the grasp locks at the event, the
        event solve's KKT Jacobian (1, n, n) if it kept one (see
        :meth:`~sensgrip.mechanics.solver.Solver.solve_event`): its blocks are the frozen pose's
        loop and gap Jacobians that :func:`~sensgrip.mechanics.locked.locked_statics` needs, so
        the pose need not be evaluated again; None otherwise.

    Raises
    ------
    ConvergenceError
        No candidate's event solve converges inside the interval (the message names it).
    """
    mech = solver.mech
    # the switching quantity of each contact (force if closed, gap if open) at both rows, and its
    # X-slope, as Python floats: a sweep has a few contacts, and scalar arithmetic on them costs a
    # fraction of numpy's on arrays of two
    act = active.tolist()
    va = _switching(act, a.nu[0], a.gap[0])
    vb = _switching(act, b.nu[0], b.gap[0])
    cand = [j for j, v in enumerate(vb) if v < -(FORCE_TOL if act[j] else GAP_TOL)]
    h = float(b.x[0] - a.x[0])
    # earliest crossing: the root of the cubic Hermite interpolant of the switching quantity
    # (values and X-slopes at both rows, both on this branch), from the linear interpolation
    frac = [min(max(va[c] / (va[c] - vb[c] if va[c] - vb[c] > 0 else 1.0), 0.0), 1.0) for c in cand]
    if h > 0:
        da = _switching(act, a.d_nu[0], a.d_gap[0])
        db = _switching(act, b.d_nu[0], b.d_gap[0])
        frac = [_hermite_root(va[c], vb[c], h * da[c], h * db[c], frac[k]) for k, c in enumerate(cand)]
    order = np.argsort(frac).tolist() if len(frac) > 1 else list(range(len(frac)))
    eq, ok, j = None, False, -1
    xa, xb = float(a.x[0]), float(b.x[0])
    for idx in order:  # the earliest candidate whose event solve converges inside the interval
        j = cand[idx]
        t = frac[idx]
        xe = xa + t * h
        guess = _hermite_state(a, b, t, xe)
        eq, ok, jac = solver.solve_event(guess, active, j)
        if ok and xa - EVENT_X_SLACK <= eq.x[0] <= xb + EVENT_X_SLACK:
            break
        ok = False
    if not ok or eq is None:
        c = mech.contacts[j]
        raise ConvergenceError(
            f"could not locate the contact event between X = {a.x[0] / MM:.6g} and {b.x[0] / MM:.6g} mm "
            f"({c.role.value} phalanx, contact {c.name!r}, finger {c.finger})")
    # all contacts at their event here switch together (the two fingers of a symmetric gripper)
    v = np.where(active, eq.nu[0], eq.gap[0])
    switch = (np.abs(v) <= np.where(active, SWITCH_FORCE_TOL, SWITCH_GAP_TOL)) & (np.array(vb) < 0)
    switch[j] = True
    new_active = active.copy()
    new_active[switch] = ~active[switch]
    tp, td = finger_angles(mech, eq.delta)
    events = []
    for jj in np.flatnonzero(switch):
        c = mech.contacts[jj]
        f = mech.fingers.index(c.finger)
        events.append(ContactEvent(x=float(eq.x[0]), force=float(eq.force[0]), finger=c.finger, contact=c.role,
                                   kind=EventKind.TOUCH if not active[jj] else EventKind.LIFT_OFF,
                                   theta_p=float(tp[0, f]), theta_d=float(td[0, f]), segment=c.name))
    if is_locked(mech, new_active):
        return eq, new_active, events, jac
    # Same point, new branch: a touching contact closes with zero force and a lifting one
    # opens at zero force, so only the tangent changes.
    eq0 = dataclasses.replace(eq, nu=np.where(new_active, eq.nu[0], 0.0)[None])
    if jac is not None:  # the event solve's own Jacobian, rows switched: no assembly (as refresh to round-off)
        return solver.switched_branch(eq0, jac, active, new_active), new_active, events, None
    return solver.refresh(eq0, new_active), new_active, events, None


#: scalar Newton iterations on the cubic of an event's position (it converges in 2-3 from the
#: linear interpolation on any grid step the sweep takes; more only guard a flat cubic)
HERMITE_ITER = 8


def _hermite_root(va: float, vb: float, da: float, db: float, t0: float) -> float:
    """Root in [0, 1] of the cubic Hermite interpolant of values ``va``, ``vb`` and (step-scaled)
    slopes ``da``, ``db``, by Newton from ``t0``; ``t0`` itself if Newton leaves the interval or
    stalls (the event solve then starts from the linear interpolation, as it always did)."""
    c1, c2, c3 = da, 3 * (vb - va) - 2 * da - db, 2 * (va - vb) + da + db  # p(t) = va + c1 t + c2 t^2 + c3 t^3
    t = t0
    for _ in range(HERMITE_ITER):
        p = va + t * (c1 + t * (c2 + t * c3))
        dp = c1 + t * (2 * c2 + 3 * t * c3)
        if dp == 0.0:
            return t0
        t_new = t - p / dp
        if not 0.0 <= t_new <= 1.0:
            return t0
        if abs(t_new - t) <= 1e-15:
            return t_new
        t = t_new
    return t


def _hermite_state(a: Equilibrium, b: Equilibrium, t: float, x: float) -> Equilibrium:
    """Guess of the state at fraction ``t`` of the way from row ``a`` to row ``b`` (slider at
    ``x``): cubic Hermite rotations (values and tangents of both rows), linear multipliers."""
    h = float(b.x[0] - a.x[0])
    if h <= 0:
        return dataclasses.replace(a, x=np.array([x]), iterations=0)
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    delta = h00 * a.delta + h10 * h * a.d_delta + h01 * b.delta + h11 * h * b.d_delta
    # (built field by field: dataclasses.replace costs several times the arithmetic here)
    return Equilibrium(np.array([x]), delta, (1 - t) * a.lam + t * b.lam, (1 - t) * a.nu + t * b.nu, a.force,
                       a.stiffness, a.d_delta, a.d_nu, a.gap, a.d_gap, a.contact_point, 0)


def _switching(active: list[bool], nu: np.ndarray, gap: np.ndarray) -> list[float]:
    """Per contact, ``nu`` where it is closed (``active``), else ``gap`` (both (nc,)), as floats."""
    return [f if closed else g for closed, f, g in zip(active, nu.tolist(), gap.tolist())]


def is_locked(mech: Mechanism, active: np.ndarray) -> bool:
    """A finger with more closed contacts than degrees of freedom at fixed X locks the slider."""
    if active.size == 0:
        return False
    return max(_closed_per_finger(mech, active)) > mech.dof_per_finger


def locked_fingers(mech: Mechanism, active: np.ndarray) -> np.ndarray:
    """(nf,) bool: the modelled fingers whose closed contacts outnumber their freedoms."""
    return np.array(_closed_per_finger(mech, active)) > mech.dof_per_finger


def _closed_per_finger(mech: Mechanism, active: np.ndarray) -> list[int]:
    """Closed contacts per modelled finger, the lock rule's count (:func:`is_locked`, :func:`locked_fingers`):
    counted in Python, as a sweep has a few contacts and numpy's bincount costs more than the count."""
    closed = [0] * len(mech.fingers)
    for f, a in zip(mech.contact_finger.tolist(), active.tolist()):
        closed[f] += a
    return closed


def lock_events(mech: Mechanism, eq: Equilibrium, active: np.ndarray) -> list[ContactEvent]:
    """One lock event per locked finger at state ``eq``."""
    tp, td = finger_angles(mech, eq.delta)
    return [ContactEvent(x=float(eq.x[0]), force=float(eq.force[0]), finger=mech.fingers[f], contact=ALL_CONTACTS,
                         kind=EventKind.LOCK, theta_p=float(tp[0, f]), theta_d=float(td[0, f]))
            for f in np.flatnonzero(locked_fingers(mech, active))]
