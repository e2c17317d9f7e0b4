"""Force control after a rigid lock: the contact forces of a frozen grasp as the force rises.

Once a finger's closed contacts leave it no motion (:func:`~sensgrip.mechanics.events.is_locked`)
the slider cannot move; the rows beyond continue at the lock position under force control.
The pose is frozen, so each finger's statics is linear in the actuator force (the rigid-object
limit of a grasp, eq 16).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from sensgrip.errors import SolverError
from sensgrip.mechanics.events import FORCE_TOL, locked_fingers
from sensgrip.mechanics.linkage import finger_angles
from sensgrip.mechanics.result import ContactEvent, EventKind
from sensgrip.mechanics.solver import Equilibrium, Solver


@dataclass(frozen=True, slots=True)
class LockedRows:
    """The force-controlled rows after a lock.

    Attributes
    ----------
    eq : Equilibrium
        The (one-row) state at the lock; the pose of every locked row.
    forces : (K,) actuator forces of the rows [N]
    nu : (K, nc) contact forces [N]
    lam : (K, m) loop multipliers [N]
    events : list of ContactEvent
        A lift-off where a closed contact's force reaches zero (the rows end there).
    active : (nc,) bool
        The closed contacts of the locked grasp.
    lifted : int or None
        The contact whose lift-off ends the rows (its force is zero in the last row), if any.
    """

    eq: Equilibrium
    forces: np.ndarray
    nu: np.ndarray
    lam: np.ndarray
    events: list[ContactEvent]
    active: np.ndarray
    lifted: int | None = None


def locked_statics(solver: Solver, eq: Equilibrium, active: np.ndarray, forces: np.ndarray,
                   kkt: np.ndarray | None = None) -> LockedRows:
    """Contact forces in a locked rigid grasp for actuator forces ``forces`` [N].

    The pose is frozen, so each finger's statics is linear: its bodies' torque balance plus
    its share of the slider force fix its loop and contact multipliers.  The extra force
    beyond the lock is shared equally by the locked fingers (statically indeterminate for
    rigid fingers on one rigid slider; exact for a symmetric gripper), the other fingers keep
    the force they carried at the lock.

    ``kkt`` (1, n, n): the KKT Jacobian that the lock's event solve assembled at this pose, if it
    kept one (:func:`~sensgrip.mechanics.events.locate_event`); its loop and gap blocks are the
    statics' (to a relative ~1e-12, :meth:`~sensgrip.mechanics.solver.Solver.jacobians`), so the
    pose is not evaluated again.  None: evaluated here.
    """
    mech = solver.mech
    jmat, grad = solver.jacobians(eq.x, eq.delta, kkt)
    jmat, grad = jmat[0], grad[0]  # (m, nb), (nc, nb)
    spring_torque = eq.delta[0] @ mech.spring_matrix.T  # (nb,)
    cfinger = np.repeat(mech.constraint_finger, 2)
    contact_finger = mech.contact_finger
    nf = len(mech.fingers)
    lam0 = eq.lam[0]
    share0 = np.array([lam0[cfinger == f] @ solver.c_x[cfinger == f] for f in range(nf)])
    locked_f = list(np.flatnonzero(locked_fingers(mech, active)))
    # a symmetric one-finger model stands for `multiplicity` fingers sharing the force
    n_sharing = len(locked_f) * mech.multiplicity
    nu_out = np.zeros((forces.size, len(mech.contacts)))
    lam_out = lam0[None].repeat(forces.size, axis=0)  # (np.tile's wrapper costs several times the copy)
    for f in range(nf):
        bodies = np.flatnonzero(mech.finger_of_body == f)
        crow = np.flatnonzero(cfinger == f)
        ccol = np.flatnonzero((contact_finger == f) & active)
        if f in locked_f:
            share = share0[f] + (forces - eq.force[0]) / n_sharing
        else:
            share = np.full(forces.size, share0[f])
        # unknowns: lam (crow), nu (ccol); equations: torque balance of bodies, force share
        a = np.zeros((bodies.size + 1, crow.size + ccol.size))
        a[:bodies.size, :crow.size] = jmat[np.ix_(crow, bodies)].T
        a[:bodies.size, crow.size:] = -grad[np.ix_(ccol, bodies)].T
        a[bodies.size, :crow.size] = solver.c_x[crow]
        rhs = np.zeros((forces.size, bodies.size + 1))
        rhs[:, :bodies.size] = -spring_torque[bodies]
        rhs[:, bodies.size] = share
        sol = _solve_statics(a, rhs.T)
        lam_out[:, crow] = sol[:crow.size].T
        nu_out[:, ccol] = sol[crow.size:].T
    # The statics are affine in the force: if a closed contact's force falls to zero, the rigid
    # grasp is not admissible beyond that force (the phalanx would have to pull on the object).
    # The segment ends exactly there with a lift-off event instead of a clamped force.
    events: list[ContactEvent] = []
    lifted: int | None = None
    pulling = nu_out[:, active] < -FORCE_TOL
    if pulling.any():
        k = int(np.argmax(pulling.any(axis=1)))
        prev_f, prev_nu, prev_lam = ((eq.force[0], eq.nu[0], lam0) if k == 0
                                     else (forces[k - 1], nu_out[k - 1], lam_out[k - 1]))
        d_nu = (nu_out[k] - prev_nu) / (forces[k] - prev_f)
        d_lam = (lam_out[k] - prev_lam) / (forces[k] - prev_f)
        with np.errstate(divide="ignore", invalid="ignore"):
            f_zero = np.where(active & (d_nu < 0), prev_f - prev_nu / d_nu, np.inf)
        j = int(np.argmin(f_zero))
        f_star = float(f_zero[j])
        forces = np.concatenate([forces[:k], [f_star]])
        nu_out = np.concatenate([nu_out[:k], (prev_nu + (f_star - prev_f) * d_nu)[None]])
        nu_out[-1, j] = 0.0
        lam_out = np.concatenate([lam_out[:k], (prev_lam + (f_star - prev_f) * d_lam)[None]])
        lifted = j
        tp, td = finger_angles(mech, eq.delta)
        c = mech.contacts[j]
        f = mech.contact_finger[j]
        events.append(ContactEvent(x=float(eq.x[0]), force=f_star, finger=mech.fingers[f], contact=c.role,
                                   kind=EventKind.LIFT_OFF, theta_p=float(tp[0, f]), theta_d=float(td[0, f]),
                                   segment=c.name))
    return LockedRows(eq=eq, forces=forces, nu=nu_out, lam=lam_out, events=events, active=active.copy(),
                      lifted=lifted)


def _solve_statics(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The solution of ``a @ sol = b`` of one finger's frozen statics: a plain solve where ``a`` is
    square and regular (as many loop and contact forces as torque balances plus the force share,
    the common case), else the least-squares one (statically indeterminate or overdetermined; a
    plain solve is ~3x cheaper than ``lstsq`` on these 6 x 6 systems)."""
    if a.shape[0] == a.shape[1]:
        try:
            sol = np.linalg.solve(a, b)
        except np.linalg.LinAlgError:
            pass
        else:
            if np.isfinite(sol).all():
                return sol
    return np.linalg.lstsq(a, b, rcond=None)[0]


def resume_after_lift_off(solver: Solver, rows: LockedRows) -> tuple[Equilibrium, np.ndarray]:
    """The state at the lift-off that ended ``rows``, on the branch with that contact open.

    The lift-off state has the lock's pose, the last row's forces and the lifting contact at
    zero force; with that contact open the finger has a free motion again, and this state is
    the equilibrium of the new branch at the lock position (its statics are determinate, and
    the locked family meets it exactly where the contact force is zero).  Re-evaluating it
    with the new active set gives the tangent the sweep continues from.
    """
    if rows.lifted is None:
        raise SolverError("resume_after_lift_off: the locked rows end without a lift-off")
    active = rows.active.copy()
    active[rows.lifted] = False
    nu = np.where(active, rows.nu[-1], 0.0)[None]
    eq0 = dataclasses.replace(rows.eq, lam=rows.lam[-1][None], nu=nu)
    return solver.refresh(eq0, active), active
