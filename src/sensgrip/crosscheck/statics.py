"""Exact static equilibrium of the MuJoCo model: Newton on qpos with MuJoCo's own forces.

Why not let MuJoCo's solver settle the model?  Its constraints are soft: a loop closure or a
contact carries force only by being violated, by an amount that scales with ``dt^2`` (the
constraint's time constant is tied to the step), so a settled simulation's actuator force is
biased and its contact onsets shift by the penetration.  That is MuJoCo's *dynamics*
(:mod:`sensgrip.crosscheck.relax` measures it).  To check sensgrip's statics to 1e-5 N the
comparison needs the rigid limit of the same model, and MuJoCo supplies every ingredient of it:

* ``mj_fwdPosition`` / ``mj_fwdVelocity`` at ``qvel = 0``: the kinematic tree, the hinge and
  tendon springs (``qfrc_spring``, the generalised force ``-dU/dq``), the loop-closure
  residuals of the ``connect`` equalities (``efc_pos``) with their Jacobians (``efc_J``), and
  the sphere-capsule contact distances and normals (``mjData.contact``; ``mj_jac`` gives the
  contact-point Jacobian);
* the static equilibrium with rigid loops and rigid unilateral contact is then the KKT system
  of ``min U(q)`` subject to ``c(q) = 0`` and ``g_j(q) = 0`` for the closed contacts:

      -qfrc_spring + J^T lam - G^T nu = 0     (free joints: every dof but the slide)
      c(q) = 0,   g_active(q) = 0,            nu_open = 0,

  solved by Newton in ``q`` (the free joints), ``lam`` and ``nu``, with the Hessian of the
  Lagrangian from central differences of MuJoCo's gradient (so convergence is quadratic up
  to the differencing error, and the *residual* is MuJoCo's, evaluated exactly).

The actuator force is the generalised force the slide joint needs for equilibrium,
``F = -qfrc_spring[slide] + (J^T lam - G^T nu)[slide]`` [N]: what an ideal position actuator
holding the slide joint at ``qpos = X`` exerts along the slider direction (the joint
position X is read from ``qpos``, never from a control).  Nothing of sensgrip's solver is
used: its kinematics (a spanning forest rooted at ground *and* slider), its gap formula and
its derivatives are all replaced by MuJoCo's.

Importing this module imports MuJoCo (through :func:`~sensgrip.crosscheck.runtime.require_mujoco`,
so a missing MuJoCo raises :class:`~sensgrip.errors.MissingDependencyError` with the install
command); the package's ``__init__`` does not import it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sensgrip.crosscheck.mjcf import MjcfModel, build_mjcf
from sensgrip.crosscheck.runtime import require_mujoco
from sensgrip.design.model import GripperDesign
from sensgrip.errors import ConvergenceError
from sensgrip.units import MM

mujoco = require_mujoco()

#: Newton stops when the KKT residual is below these: torque [N m], closure and gap [m]
TOL_TORQUE = 1e-14
TOL_LENGTH = 1e-15
#: central-difference step of the Lagrangian Hessian [rad]; the Hessian only sets the
#: convergence rate, the converged point is fixed by MuJoCo's residual
HESS_STEP = 1e-6
MAX_ITER = 30
#: largest joint-angle update per Newton iteration [rad] (damping far from the solution)
MAX_STEP = 0.1


@dataclass(frozen=True, slots=True)
class MjState:
    """MuJoCo's static state at one slider position.

    Attributes
    ----------
    x : float
        Slider position, the slide joint's qpos [m].
    qpos : ndarray (nq,)
        Joint positions [rad, m].
    lam : ndarray (2 n_cut,)
        Loop-closure multipliers (in-plane connect forces) [N].
    nu : ndarray (n_contacts,)
        Normal contact forces [N] (zero for open contacts).
    gap : ndarray (n_contacts,)
        MuJoCo's contact distances [m].
    force : float
        Actuator force on the slide joint [N].
    iterations : int
        Newton iterations used.
    """

    x: float
    qpos: np.ndarray
    lam: np.ndarray
    nu: np.ndarray
    gap: np.ndarray
    force: float
    iterations: int


class MujocoStatics:
    """The MuJoCo model of a design with an optional disk, solved for rigid static equilibrium.

    Parameters
    ----------
    design : GripperDesign
    disk_center : tuple of float or None
        Disk centre [m]; None for no object.
    disk_radius : float or None
        Disk radius [m].
    """

    def __init__(self, design: GripperDesign, disk_center: tuple[float, float] | None = None,
                 disk_radius: float | None = None) -> None:
        self.design = design
        self.mjcf: MjcfModel = build_mjcf(design, disk_center, disk_radius)
        self.model = mujoco.MjModel.from_xml_string(self.mjcf.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.slide = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, self.mjcf.slide_joint)]
        self.free = np.array([i for i in range(m.nv) if i != self.slide], int)
        self.n_closure = 2 * m.neq  # x and y rows of every connect (z is identically zero in the plane)
        self.contact_geoms = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, c.geom) for c in self.mjcf.contacts]
        self.contact_bodies = [int(m.geom_bodyid[g]) for g in self.contact_geoms]
        self.n_contacts = len(self.contact_geoms)
        self.contact_finger = np.array([0 if c.finger == "r" else 1 for c in self.mjcf.contacts], int)
        #: degrees of freedom of one finger at a fixed slider position
        self.dof_per_finger = (self.free.size - self.n_closure) // 2
        self._jacp = np.zeros((3, m.nv))
        self._hess: np.ndarray | None = None  # last Lagrangian Hessian (reused by the chord Newton)

    # -- MuJoCo evaluations --------------------------------------------------------------------

    def evaluate(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """MuJoCo's forces and constraints at ``qpos`` (qvel = 0).

        Returns
        -------
        spring : ndarray (nv,)
            qfrc_spring, the generalised spring force -dU/dq [N m, N].
        closure : ndarray (n_closure,)
            Loop-closure residuals (connect efc_pos, x and y rows) [m].
        closure_jac : ndarray (n_closure, nv)
            Their Jacobian (efc_J rows) [m/rad, 1].
        gap : ndarray (n_contacts,)
            Contact distances [m].
        gap_jac : ndarray (n_contacts, nv)
            d gap / d q from the contact normal and the contact-point Jacobian [m/rad, 1].
        """
        m, d = self.model, self.data
        d.qpos[:] = qpos
        d.qvel[:] = 0.0
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        spring = d.qfrc_spring.copy()
        eq_rows = np.flatnonzero(d.efc_type[:d.nefc] == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY))
        # connect rows come in (x, y, z) triples in equality order; the plane keeps x and y
        keep = eq_rows.reshape(-1, 3)[:, :2].ravel()
        efc_j = d.efc_J.reshape(d.nefc, m.nv) if d.nefc else np.zeros((0, m.nv))
        closure, closure_jac = d.efc_pos[keep].copy(), efc_j[keep].copy()
        gap = np.full(self.n_contacts, np.inf)
        gap_jac = np.zeros((self.n_contacts, m.nv))
        for con in d.contact[:d.ncon]:
            j = self.contact_geoms.index(con.geom1) if con.geom1 in self.contact_geoms else \
                self.contact_geoms.index(con.geom2)
            sign = 1.0 if con.geom1 == self.contact_geoms[j] else -1.0
            normal = con.frame[:3]  # from geom1 to geom2; the disk (world) does not move
            mujoco.mj_jac(m, d, self._jacp, None, con.pos, self.contact_bodies[j])
            gap[j] = con.dist
            gap_jac[j] = -sign * (normal @ self._jacp)
        return spring, closure, closure_jac, gap, gap_jac

    def _lagrangian_gradient(self, qpos: np.ndarray, lam: np.ndarray, nu: np.ndarray) -> np.ndarray:
        spring, _, cj, _, gj = self.evaluate(qpos)
        return -spring + cj.T @ lam - gj.T @ nu

    # -- Newton ------------------------------------------------------------------------------

    def solve(self, x: float, qpos: np.ndarray, lam: np.ndarray, nu: np.ndarray,
              active: np.ndarray) -> MjState:
        """Static equilibrium at slider position ``x`` with the contacts ``active`` closed.

        Parameters
        ----------
        x : float
            Slider position [m].
        qpos, lam, nu : ndarray
            Starting guess.
        active : ndarray of bool (n_contacts,)
            Closed contacts (gap held at zero, force free); the others carry no force.

        Raises
        ------
        ConvergenceError
            Newton did not reach the tolerances.
        """
        q = np.array(qpos, dtype=float)
        q[self.slide] = x
        lam = np.array(lam, dtype=float)
        nu = np.where(active, nu, 0.0)
        free, na = self.free, int(active.sum())
        nf, nl = free.size, self.n_closure
        fresh = self._hess is None
        last = np.inf
        for it in range(MAX_ITER):
            spring, c, cj, g, gj = self.evaluate(q)
            grad = -spring + cj.T @ lam - gj.T @ nu
            res = np.concatenate([grad[free], c, g[active]])
            if (np.max(np.abs(grad[free]), initial=0.0) < TOL_TORQUE
                    and np.max(np.abs(np.concatenate([c, g[active]])), initial=0.0) < TOL_LENGTH):
                return MjState(x=x, qpos=q, lam=lam, nu=nu, gap=g, force=float(grad[self.slide]), iterations=it)
            size = float(np.max(np.abs(res)))
            # Chord Newton: the Lagrangian Hessian of an earlier, nearby point is reused while
            # the residual keeps falling fast; it is rebuilt (2 nf MuJoCo calls) when it does not.
            if self._hess is None or (not fresh and size > 1e-2 * last):
                self._hess = self._hessian(q, lam, nu)
                fresh = True
            else:
                fresh = False
            last = size
            hess = self._hess
            ga = gj[active][:, free]
            kkt = np.zeros((nf + nl + na, nf + nl + na))
            kkt[:nf, :nf] = hess
            kkt[:nf, nf:nf + nl] = cj[:, free].T
            kkt[:nf, nf + nl:] = -ga.T
            kkt[nf:nf + nl, :nf] = cj[:, free]
            kkt[nf + nl:, :nf] = ga
            try:
                step = np.linalg.solve(kkt, -res)
            except np.linalg.LinAlgError:
                raise ConvergenceError(f"MuJoCo statics of {self.design.name!r}: singular KKT matrix at "
                                       f"X = {x / MM:.6g} mm (a loop at a toggle position)") from None
            dq = step[:nf]
            scale = min(1.0, MAX_STEP / max(float(np.max(np.abs(dq))), 1e-300))
            q[free] += scale * dq
            lam = lam + scale * step[nf:nf + nl]
            nu = nu.copy()
            nu[active] += scale * step[nf + nl:]
        raise ConvergenceError(f"MuJoCo statics of {self.design.name!r}: Newton did not converge at "
                               f"X = {x / MM:.6g} mm in {MAX_ITER} iterations (residual {np.max(np.abs(res)):.3g})")

    def _hessian(self, q: np.ndarray, lam: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """Hessian of the Lagrangian in the free joints, central differences of MuJoCo's gradient."""
        free = self.free
        hess = np.empty((free.size, free.size))
        for col, i in enumerate(free):
            qp, qm = q.copy(), q.copy()
            qp[i] += HESS_STEP
            qm[i] -= HESS_STEP
            hess[:, col] = (self._lagrangian_gradient(qp, lam, nu)[free]
                            - self._lagrangian_gradient(qm, lam, nu)[free]) / (2 * HESS_STEP)
        return 0.5 * (hess + hess.T)

    def at_rest(self) -> MjState:
        """The as-built pose: stress-free, every loop closed, the equilibrium at X = 0."""
        return self.solve(0.0, np.zeros(self.model.nq), np.zeros(self.n_closure), np.zeros(self.n_contacts),
                          np.zeros(self.n_contacts, bool))


@dataclass(frozen=True, slots=True)
class MjEvent:
    """A contact change found on MuJoCo's sweep.

    Attributes
    ----------
    x : float
        Slider position [m].
    finger : str
        ``"r"`` or ``"l"``.
    contact : int
        Index of the segment in ``design.contacts``.
    kind : str
        ``"touch"``, ``"lift_off"`` or ``"lock"``.
    """

    x: float
    finger: str
    contact: int
    kind: str


@dataclass(frozen=True, slots=True)
class MjSweep:
    """MuJoCo's static answers along a slider grid (rows up to a rigid lock).

    Attributes
    ----------
    x : ndarray (N,)
        Slider positions [m].
    force : ndarray (N,)
        Actuator force [N].
    stiffness : ndarray (N,)
        Drive stiffness, central difference of the force on the row's contact branch [N/m].
    contact_force : ndarray (N, n_contacts)
        Normal contact forces in the order of ``MjcfModel.contacts`` [N].
    gap : ndarray (N, n_contacts)
        Contact distances [m].
    events : tuple of MjEvent
    lock : MjState or None
        The state where the grasp locked (None if it did not).
    lock_active : ndarray of bool or None
        Closed contacts at the lock.
    """

    x: np.ndarray
    force: np.ndarray
    stiffness: np.ndarray
    contact_force: np.ndarray
    gap: np.ndarray
    events: tuple[MjEvent, ...]
    lock: MjState | None = None
    lock_active: np.ndarray | None = None


#: slider step of the drive-stiffness central difference [m]: truncation ~ h^2 K''/6 is
#: negligible, rounding ~ 1e-13 N / h = 1e-7 N/m
STIFFNESS_STEP = 1e-6
#: event location stops when the located gap or force is below these [m], [N]
EVENT_GAP_TOL = 1e-14
EVENT_FORCE_TOL = 1e-12


def sweep_statics(solver: MujocoStatics, x: np.ndarray) -> MjSweep:
    """Follow the equilibrium along increasing slider positions ``x``, locating contact events.

    Starting from the as-built pose at X = 0, each grid point is solved from a secant
    predictor; an open contact whose gap turns negative (or a closed one whose force turns
    negative) between two grid points is located by a secant search on X, the contact set
    switches there (both fingers together when the gripper is symmetric), and the sweep
    stops when a finger has more closed contacts than degrees of freedom (a rigid lock), as
    sensgrip's sweep does without ``f_max``.
    """
    x = np.asarray(x, dtype=float)
    active = np.zeros(solver.n_contacts, bool)
    prev = solver.at_rest()
    older: MjState | None = None
    rows: list[tuple[MjState, np.ndarray]] = []
    events: list[MjEvent] = []
    lock: MjState | None = None
    i = 0
    while i < x.size:
        target = float(x[i])
        if target == prev.x:
            state = prev
        else:
            state = solver.solve(target, *_predict(prev, older, target), active)
        bad = (~active & (state.gap < 0.0)) | (active & (state.nu < 0.0))
        if not np.any(bad):
            rows.append((state, active.copy()))
            older, prev = (prev if prev.x != state.x else older), state
            i += 1
            continue
        event_state, switch = _locate(solver, prev, state, active, bad)
        for j in np.flatnonzero(switch):
            events.append(MjEvent(x=event_state.x, finger=solver.mjcf.contacts[j].finger,
                                  contact=solver.mjcf.contacts[j].index, kind="lift_off" if active[j] else "touch"))
        active = active ^ switch
        prev, older = event_state, None
        per_finger = np.bincount(solver.contact_finger[active], minlength=2)
        if np.any(per_finger > solver.dof_per_finger):
            for f in np.flatnonzero(per_finger > solver.dof_per_finger):
                events.append(MjEvent(x=event_state.x, finger="rl"[f], contact=-1, kind="lock"))
            lock = event_state
            break
    states = [r[0] for r in rows]
    stiffness = np.array([_stiffness(solver, s, a) for s, a in rows])
    return MjSweep(x=np.array([s.x for s in states]), force=np.array([s.force for s in states]),
                   stiffness=stiffness, contact_force=np.array([s.nu for s in states]).reshape(len(states), -1),
                   gap=np.array([s.gap for s in states]).reshape(len(states), -1), events=tuple(events),
                   lock=lock, lock_active=active.copy() if lock is not None else None)


def locked_contact_forces(solver: MujocoStatics, state: MjState, active: np.ndarray,
                          forces: np.ndarray) -> np.ndarray:
    """Normal contact forces of a locked rigid grasp held at actuator forces ``forces`` [N].

    At the lock the pose is frozen (rigid object, rigid links), so MuJoCo's statics at
    ``state.qpos`` are linear in the multipliers: the free joints' balance
    ``-qfrc_spring + J^T lam - G_active^T nu = 0`` and the slide joint's
    ``-qfrc_spring[slide] + (J^T lam - G^T nu)[slide] = F``.  Two locked fingers on one slider
    are statically indeterminate (how they split the force); the minimum-norm solution is the
    mirror-symmetric split, which is sensgrip's rule (extra force shared equally) for a
    symmetric gripper.

    Returns
    -------
    ndarray (n_forces, n_contacts)
        Normal forces [N]; negative entries mean the grasp cannot hold that force (lift-off).
    """
    spring, _, cj, _, gj = solver.evaluate(state.qpos)
    a = np.concatenate([cj.T, -gj[active].T], axis=1)  # (nv, n_closure + n_active)
    rhs = np.tile(spring, (forces.size, 1))
    rhs[:, solver.slide] += forces
    sol = np.linalg.lstsq(a, rhs.T, rcond=None)[0].T
    nu = np.zeros((forces.size, solver.n_contacts))
    nu[:, active] = sol[:, solver.n_closure:]
    return nu


def _predict(prev: MjState, older: MjState | None, target: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Secant (linear) extrapolation of the state from the last two solutions."""
    if older is None or older.x == prev.x:
        return prev.qpos, prev.lam, prev.nu
    t = (target - prev.x) / (prev.x - older.x)
    return (prev.qpos + t * (prev.qpos - older.qpos), prev.lam + t * (prev.lam - older.lam),
            prev.nu + t * (prev.nu - older.nu))


def _locate(solver: MujocoStatics, a: MjState, b: MjState, active: np.ndarray,
            bad: np.ndarray) -> tuple[MjState, np.ndarray]:
    """The first event in (a.x, b.x]: secant search on X of the earliest violated quantity."""
    def value(s: MjState) -> np.ndarray:
        return np.where(active, s.nu, s.gap)

    va, vb = value(a), value(b)
    cand = np.flatnonzero(bad)
    frac = va[cand] / (va[cand] - vb[cand])
    j = int(cand[np.argmin(frac)])
    lo, hi = a, b
    xs, vs = [a.x, b.x], [va[j], vb[j]]
    state = b
    for _ in range(60):
        xn = xs[-1] - vs[-1] * (xs[-1] - xs[-2]) / (vs[-1] - vs[-2])
        if not (min(lo.x, hi.x) < xn < max(lo.x, hi.x)):  # secant left the bracket: bisect
            xn = 0.5 * (lo.x + hi.x)
        state = solver.solve(xn, lo.qpos + (xn - lo.x) / (hi.x - lo.x) * (hi.qpos - lo.qpos), lo.lam, lo.nu, active)
        vn = value(state)[j]
        tol = EVENT_FORCE_TOL if active[j] else EVENT_GAP_TOL
        if abs(vn) < tol or hi.x - lo.x < 1e-15:
            break
        if vn > 0:
            lo = state
        else:
            hi = state
        xs.append(xn)
        vs.append(vn)
    else:
        raise ConvergenceError(f"MuJoCo statics of {solver.design.name!r}: could not locate the contact event "
                               f"between X = {a.x / MM:.6g} and {b.x / MM:.6g} mm")
    v = value(state)
    # contacts at their event here switch together: the mirrored finger of a symmetric gripper
    switch = np.abs(v) <= 1e3 * np.where(active, EVENT_FORCE_TOL, EVENT_GAP_TOL)
    switch[j] = True
    if np.any(~active & switch):  # a touching contact closes with zero force
        state = MjState(x=state.x, qpos=state.qpos, lam=state.lam, nu=np.where(active & ~switch, state.nu, 0.0),
                        gap=state.gap, force=state.force, iterations=state.iterations)
    return state, switch


def _stiffness(solver: MujocoStatics, s: MjState, active: np.ndarray) -> float:
    """dF/dX on the contact branch of ``s`` [N/m]: central differences at h and 2h, Richardson-combined.

    ``(4 D(h) - D(2h)) / 3`` cancels the h^2 truncation term of the central difference D, leaving
    O(h^4) and the rounding of the force (~1e-13 N / h).
    """
    h = STIFFNESS_STEP
    f = {k: solver.solve(s.x + k * h, s.qpos, s.lam, s.nu, active).force for k in (-2, -1, 1, 2)}
    d1 = (f[1] - f[-1]) / (2 * h)
    d2 = (f[2] - f[-2]) / (4 * h)
    return (4 * d1 - d2) / 3
