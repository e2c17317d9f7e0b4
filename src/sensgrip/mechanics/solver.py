"""Quasi-static equilibrium of a compiled :class:`Mechanism`: batched Newton on the KKT system.

At slider position X the mechanism minimises its energy

    U(delta) = 0.5 delta^T K delta  (+ penalty contact energy)

subject to loop closure ``c(delta, X) = 0`` and, for a rigid object, the active contact
constraints ``g_j(delta) = 0`` (how a contact enters is decided by its
:class:`~sensgrip.mechanics.contact.ContactLaw`, in :meth:`Solver.assemble` only).  With the
Lagrangian ``L = U + lam^T c - nu^T g`` the unknowns ``y = (delta, lam, nu)`` solve

    r_delta = grad U + J^T lam - G^T nu = 0,   c = 0,   g_active = 0,   nu_inactive = 0.

``nu_j`` is the normal contact force [N] (g is a distance).  The actuator force is the
derivative of the equilibrium energy, ``F = dU*/dX = lam . c_X`` (envelope theorem), and the
drive stiffness follows by implicit differentiation of the KKT system, ``K_drive = dF/dX =
c_X . dlam/dX`` with ``[KKT] dy/dX = -(0, c_X, 0)`` — no force differencing.

Everything is batched over N configurations (axis 0): one Newton iteration is a handful of
array products and one batched ``numpy.linalg.solve``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from sensgrip.errors import ConvergenceError, SolverError
from sensgrip.mechanics.contact import ContactLaw, Disk
from sensgrip.mechanics.linkage import SINGLE_PRODUCT_MAX, Mechanism, as_xy, evaluate_complex, phasors
from sensgrip.units import MM

#: Newton stops iterating when every angle update is below this [rad] and the force update is
#: below FORCE_STEP_LIMIT.  The final assembly then applies one more Newton correction, so with
#: quadratic convergence the remaining errors are of the order of the product of the last
#: steps (benchmarks/mechanics_reproduction.py measures the force residual: ~1e-14 N against
#: the 1e-6 N the issue asks for).
TOL_ANGLE = 1e-5
#: force step allowed in the last Newton iteration before the final correction [N]; loose,
#: because the multipliers enter the equations linearly
FORCE_STEP_LIMIT = 1e-3
#: force step [N] below which the event solve (X unknown) stops
TOL_FORCE = 1e-5
#: slider step [m] below which the event solve stops (1 nm: far below any grid spacing, and
#: with quadratic convergence the next step would be at round-off)
TOL_EVENT_X = 1e-9
#: floor of the angle-step norm in the damping ratio [rad]; only avoids a division by zero
TINY_STEP = 1e-300
#: largest angle update per Newton iteration [rad]; bigger steps are scaled down (damping).
MAX_STEP = 0.2
#: largest last Newton step [rad] (over a batch) after which :meth:`Solver._finish` and
#: :meth:`Solver.solve_event` keep the contact state of their last assembly, moved to first order
#: (:func:`_moved_contacts`), instead of evaluating the contacts again: the gradients, d gap / dX and
#: closest points then lag by a relative ~1e-12 at most (a converged batch's final correction is
#: ~1e-15 rad, an event solve's last step 1e-16-1e-13; a coarse pass's nodes, ~1e-7, are evaluated again)
CONTACT_REUSE_STEP = 1e-12
#: Newton iterations before a row counts as failed (then the sweep falls back to continuation);
#: rows converge in a few iterations (even a cold start from the as-built pose at X = 4 mm
#: takes 4), so 40 leaves ample room for steps damped by MAX_STEP
MAX_ITER = 40


@dataclass(frozen=True, slots=True)
class ContactState:
    """Contact quantities of a batch: gaps [m], their gradients, and closest points [m].

    ``hess`` holds every gap's Hessian (N, nc, nb, nb) when it was asked for (zeros where it
    was not needed); ``weighted_hess`` holds instead their sum weighted by the contact forces
    the caller passed, (N, nb, nb) [N m/rad^2 per N of weight], the only form the KKT system
    uses (``hess`` is then an empty (N, nc, 0, 0) array).
    """

    gap: np.ndarray  # (N, nc)
    grad: np.ndarray  # (N, nc, nb)
    hess: np.ndarray  # (N, nc, nb, nb)
    point: np.ndarray  # (N, nc, 2)
    weighted_hess: np.ndarray | None = None  # (N, nb, nb)


def contact_state(mech: Mechanism, disk: Disk, cos: np.ndarray, sin: np.ndarray, pts: np.ndarray,
                  prx: np.ndarray, pry: np.ndarray, need_hess: bool | None = None,
                  need_point: bool = True) -> ContactState:
    """Gap of every contact segment to ``disk`` with first and second derivatives.

    Parameters
    ----------
    mech : Mechanism
    disk : Disk
    cos, sin : ndarray (N, nb)
        Body rotation cosines and sines.
    pts, prx, pry : ndarray
        Values (N, nc, 2) and rotated terms (N, nb, nc) of ``mech.contact_starts`` from
        :func:`~sensgrip.mechanics.linkage.evaluate`.
    need_hess : bool or None
        Whether second derivatives are needed; None: only where some gap is negative.
    need_point : bool
        Whether the closest points are needed (else ``point`` is an empty (N, nc, 0) array).

    Notes
    -----
    Derivatives are taken with respect to every body rotation at once, (N, nc, nb): a gap
    depends only on the bodies of its start point's chain (whose rotated chain vectors are
    zero for the other bodies, so their entries vanish exactly) and on its own body (the
    masks ``mech.contact_masks``), which adds the rotation of the segment's normal.
    """
    z = np.empty(cos.shape, complex)
    z.real, z.imag = cos, sin
    pz = pts[..., 0] + 1j * pts[..., 1]
    rz = np.swapaxes(prx, 1, 2) + 1j * np.swapaxes(pry, 1, 2)
    return _contact_state(mech, disk, z, pz, rz, need_hess, need_point)


def _contact_state(mech: Mechanism, disk: Disk, z: np.ndarray, pz: np.ndarray, rz: np.ndarray | None,
                   need_hess: bool | None = None, need_point: bool = True, hess_weights: np.ndarray | None = None,
                   need_grad: bool = True, centre: complex | None = None) -> ContactState:
    """:func:`contact_state` in complex numbers (a 2-vector (a, b) is a + ib), for the solver.

    ``z`` (N, nb) are the body phasors (:func:`~sensgrip.mechanics.linkage.phasors`), ``pz``
    (N, nc) the segments' start points and ``rz`` (N, nc, nb) their rotated terms from
    :func:`~sensgrip.mechanics.linkage.evaluate_complex` (``d p1 / d delta_k = i rz_k``).  A
    rotation by 90 degrees is a product with i, and ``conj(a) b`` holds both the dot product
    (real part) and the cross product (imaginary part) of a and b, so each pair of
    derivative terms is one product.

    With ``hess_weights`` (N, nc) (and second derivatives needed), the Hessians come summed
    with those weights, ``sum_j w_j d2 g_j``, in ``weighted_hess`` (N, nb, nb) (see
    :func:`_weighted_hessian`).  Without ``need_grad`` only the gaps (and points) are computed
    (``grad`` and ``hess`` empty; ``rz`` may be None).  ``centre``: the disk's centre as a
    complex number, if the caller keeps it (else taken from ``disk``).
    """
    nc = mech.contact_body.size
    nb = z.shape[1]
    n_rows = z.shape[0]
    if centre is None:
        centre = complex(*disk.centre_xy)
    ez = z[:, mech.contact_body] * mech.contact_e0z  # (N, nc) segment directions
    cnz = np.conj(ez * mech.contact_nz)  # conj of the normal towards the object, -i side e
    dz = centre - pz  # from the start point to the centre
    t = (np.conj(ez) * dz).real  # position of the centre along the segment [m]
    wn = cnz * dz  # real: the signed distance (c - p1) . n; imaginary: (c - p1) . (i n), its change as n turns
    sdist = wn.real
    length = mech.contact_length
    interior = (t >= 0.0) & (t <= length)
    at_body, diag, both = mech.contact_masks  # (1, nc, nb), (1, 1, nb, nb), (1, nc, nb, nb)
    all_interior = bool(interior.all())
    if need_point:
        point = as_xy(pz + np.minimum(np.maximum(t, 0.0), length) * ez)  # (np.clip's wrapper costs more)
    else:
        point = np.empty((n_rows, nc, 0))

    # Line case: gap = (c - p1) . n - R with n rotating with the body (dn/ddelta_b = i n).
    g_line = sdist - disk.radius
    if all_interior:
        gap = g_line
    else:
        # End-point case: q = p1 + tau e, tau in {0, L}; gap = |c - q| - R.
        tau = np.where(t > length, length, 0.0)
        qz = centre - (pz + tau * ez)  # from the end point to the centre
        dist = np.abs(qz)
        dist_safe = np.where(dist > 0, dist, 1.0)
        uz = qz / dist_safe
        gap = np.where(interior, g_line, dist - disk.radius)
    if not need_grad:
        return ContactState(gap, np.empty((n_rows, nc, 0)), np.empty((n_rows, nc, 0, 0)), point)
    # d gap / d delta_k = -(dp1_k . n) + [own body] (c - p1) . dn = Im(conj(n) r_k) + a_k Im(conj(n) (c - p1))
    nr = cnz[..., None] * rz  # (N, nc, nb); its real part is -cross below
    gr_line = nr.imag + at_body * wn.imag[..., None]
    if all_interior:
        grad = gr_line
    else:
        qj = 1j * (rz + at_body * (tau * ez)[..., None])  # d q / d delta
        uq = np.conj(uz)[..., None] * qj  # real: u . dq (the gradient's negative); imaginary: the perpendicular part
        grad = np.where(interior[..., None], gr_line, -uq.real)
    if need_hess is None:
        need_hess = bool((gap < 0.0).any())
    if not need_hess:  # only nu * hess enters the equations, and every nu is zero here
        if hess_weights is not None:
            return ContactState(gap, grad, np.empty((n_rows, nc, 0, 0)), point, np.zeros((n_rows, nb, nb)))
        return ContactState(gap, grad, np.zeros((n_rows, nc, nb, nb)), point)

    # cross = -(dp1_k . dn_b) = -(r_k . n); the diagonal second derivative of the line gap,
    # -(d2p1_k . n) = r_k . n, is its negative
    cross = -nr.real
    end = None
    if not all_interior:
        perp = uq.imag
        end_diag = (np.conj(uz)[..., None] * rz).real  # -(d2q_k . u) = r_k . u
        end = (perp, dist_safe, end_diag, tau * (np.conj(ez) * uz).real)
    if hess_weights is not None:
        return ContactState(gap, grad, np.empty((n_rows, nc, 0, 0)), point,
                            _weighted_hessian(mech, hess_weights, interior, all_interior, cross, sdist, end))
    h_line = diag * (-cross)[..., None]
    h_line = h_line + cross[..., :, None] * at_body[..., None, :] + at_body[..., :, None] * cross[..., None, :]
    h_line = h_line - both * sdist[..., None, None]
    if all_interior:
        h_sub = h_line
    else:
        perp, dist_safe, end_diag, tau_eu = end
        h_end = perp[..., :, None] * perp[..., None, :] / dist_safe[..., None, None]
        h_end = h_end + diag * end_diag[..., None]
        h_end = h_end + both * tau_eu[..., None, None]
        h_sub = np.where(interior[..., None, None], h_line, h_end)
    return ContactState(gap, grad, h_sub, point)


def _weighted_hessian(mech: Mechanism, w: np.ndarray, interior: np.ndarray, all_interior: bool, cross: np.ndarray,
                      sdist: np.ndarray, end: tuple | None) -> np.ndarray:
    """``sum_j w_j d2 g_j`` (N, nb, nb) from the terms of :func:`_contact_state`.

    A gap's Hessian (line case) is ``-diag(cross) + cross a^T + a cross^T - sdist a a^T`` with
    ``a`` the one-hot of its own body; at an end point it is ``perp perp^T / dist +
    diag(end_diag) + tau (e . u) a a^T``.  Weighted and summed over the contacts, the own-body
    terms are products with the one-hot matrix A (nc, nb), the diagonal a weighted sum (``a a^T``
    is the single diagonal entry of the own body: its weighted sum is a product with A too).
    """
    a = mech.contact_onehot  # (nc, nb)
    w_line = w if all_interior else np.where(interior, w, 0.0)
    wc = w_line[..., None] * cross  # (N, nc, nb)
    n_rows, nc, nb = wc.shape
    # (N, nb, nb): sum_j w_j cross_j a_j^T; as one 2-D product where it is small (a stacked product
    # makes a BLAS call per row; a large 2-D one can wake OpenBLAS's threads, see SINGLE_PRODUCT_MAX)
    if n_rows * nb * nc * nb <= SINGLE_PRODUCT_MAX:
        m = (np.swapaxes(wc, 1, 2).reshape(n_rows * nb, nc) @ a).reshape(n_rows, nb, nb)
    else:
        m = np.swapaxes(wc, 1, 2) @ a
    # the diagonal's terms negated, so that no array is negated: the diagonal is -d_neg (N, nb), the
    # weights of a_j a_j^T are -own_neg (N, nc) (negation is exact, so the sums are those of the
    # terms themselves); einsum: a sum over a short middle axis is ~5x cheaper than .sum
    d_neg = np.einsum("njk->nk", wc)
    own_neg = w_line * sdist
    if end is not None:
        perp, dist_safe, end_diag, tau_eu = end
        w_end = np.where(interior, 0.0, w)
        d_neg = d_neg - (w_end[:, None, :] @ end_diag)[:, 0]
        own_neg = own_neg - w_end * tau_eu
    out = m + np.swapaxes(m, 1, 2)
    _diagonal(out, out.shape[1])[...] -= d_neg + own_neg @ a
    if end is not None:
        wp = (w_end / dist_safe)[..., None] * perp
        out += np.swapaxes(wp, 1, 2) @ perp
    return out


@dataclass(frozen=True, slots=True)
class Equilibrium:
    """Converged equilibria of a batch (axis 0) at fixed contact active set.

    Attributes
    ----------
    x : (N,) slider position [m]
    delta : (N, nb) body rotations [rad]
    lam : (N, m) loop-closure multipliers [N]
    nu : (N, nc) contact normal forces [N] (rigid: multipliers; penalty: eq 21 force)
    force : (N,) actuator force F = dU/dX [N]
    stiffness : (N,) drive stiffness dF/dX [N/m]
    d_delta : (N, nb) d delta / dX [rad/m]
    d_nu : (N, nc) d nu / dX [N/m]
    gap : (N, nc) contact gaps [m]
    d_gap : (N, nc) d gap / dX [1]
    contact_point : (N, nc, 2) closest points on the segments [m]
    iterations : int

    The tracked points of the result are evaluated once, from ``delta``, when the result is
    built (:func:`~sensgrip.mechanics.result.build_result`), not for every batch.
    """

    x: np.ndarray
    delta: np.ndarray
    lam: np.ndarray
    nu: np.ndarray
    force: np.ndarray
    stiffness: np.ndarray
    d_delta: np.ndarray
    d_nu: np.ndarray
    gap: np.ndarray
    d_gap: np.ndarray
    contact_point: np.ndarray
    iterations: int

    @staticmethod
    def array_fields() -> tuple[str, ...]:
        """Names of the per-row array fields (every field but ``iterations``)."""
        return _EQ_ARRAY_FIELDS

    def take(self, idx: np.ndarray | slice | int) -> "Equilibrium":
        """Rows ``idx`` of every array (an int keeps the row axis)."""
        if isinstance(idx, (int, np.integer)):
            idx = slice(idx, idx + 1) if idx != -1 else slice(-1, None)
        return Equilibrium(*[getattr(self, f)[idx] for f in _EQ_ARRAY_FIELDS], iterations=self.iterations)

    @staticmethod
    def concat(parts: "list[Equilibrium]") -> "Equilibrium":
        """Rows of ``parts`` one after the other."""
        return Equilibrium(*[np.concatenate([getattr(p, f) for p in parts]) for f in _EQ_ARRAY_FIELDS],
                           iterations=max(p.iterations for p in parts))


#: the per-row array fields of Equilibrium, in declaration order (its constructor's order)
_EQ_ARRAY_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Equilibrium) if f.name != "iterations")


class Solver:
    """Batched equilibrium solver for one mechanism and one object (or none).

    The object's :class:`~sensgrip.mechanics.contact.ContactLaw` decides how contacts enter
    the KKT system, in one place (:meth:`assemble`): a unilateral law adds one multiplier per
    contact (``n_multipliers = nc``) held by an active set; a force law adds its force and
    slope to the energy gradient and Hessian (``n_multipliers = 0``).  Arrays of contact
    forces ``nu`` and active flags passed in are (N, nc); a force law ignores them.
    """

    def __init__(self, mech: Mechanism, disk: Disk | None) -> None:
        self.mech = mech
        self.disk = disk
        self.law: ContactLaw | None = None if disk is None else disk.law
        self.nb = mech.n_bodies
        self.m = mech.n_constraints
        self.nc = len(mech.contacts) if disk is not None else 0
        #: contact multipliers among the unknowns: nc for a unilateral law, else 0
        self.n_multipliers = self.nc if self.law is not None and self.law.unilateral else 0
        self.n = self.nb + self.m + self.n_multipliers
        cx = mech.constraints.xcoef[:, None] * mech.slider_direction[None, :]
        self.c_x = cx.reshape(-1)  # (m,)  d c / d X
        self._at_rest: Equilibrium | None = None  # cache of at_rest()
        #: no contact segment moves with X at fixed rotations (no start point rides the slider)
        self._contacts_fixed_in_x = not np.any(mech.contact_starts.xcoef)
        #: the disk clears the open gripper (checked once by the sweep, then kept)
        self.object_checked = False
        #: the disk's centre as a complex number [m]
        self._centre = None if disk is None else complex(*disk.centre_xy)
        #: constant part of the Jacobian per active set (the same on every row): the spring
        #: matrix in the rotation block, 1 on the diagonal of the open contacts' rows
        self._templates: dict[bytes, tuple] = {}

    def _template(self, active_row: np.ndarray) -> tuple:
        """(template Jacobian (n, n), whether any contact is closed, then the closed contacts, the
        open contacts and the rows of both in the KKT system) of one active set.  The last four
        are slices where the contacts are consecutive (every set of one or two contacts), index
        arrays otherwise: a slice's view costs a fraction of a gather or scatter."""
        key = active_row.tobytes()
        if key not in self._templates:
            t = np.zeros((self.n, self.n))
            t[:self.nb, :self.nb] = self.mech.spring_matrix
            closed, open_ = np.flatnonzero(active_row), np.flatnonzero(~active_row)
            k0 = self.nb + self.m
            t[k0 + open_, k0 + open_] = 1.0
            self._templates[key] = (t, closed.size > 0, _as_slice(closed), _as_slice(open_), _as_slice(k0 + closed),
                                    _as_slice(k0 + open_))
        return self._templates[key]

    def multipliers(self, nu: np.ndarray) -> np.ndarray:
        """The contact-multiplier columns of a (N, nc) array: all for a unilateral law, none else."""
        return np.asarray(nu)[..., :self.n_multipliers]

    # -- assembly -------------------------------------------------------------------------
    def assemble(self, x: np.ndarray, delta: np.ndarray, lam: np.ndarray, nu: np.ndarray,
                 active: np.ndarray, need_contacts: bool = False,
                 need_point: bool = False) -> tuple[np.ndarray, np.ndarray, dict]:
        """Residual (N, n) and Jacobian (N, n, n) of the KKT system, plus evaluated extras.

        ``nu`` and ``active`` hold the multiplier columns only (see :meth:`multipliers`).  With
        a unilateral law and no closed contact, the contacts do not enter the equations (their
        rows say nu = 0) and are not evaluated unless ``need_contacts``.  ``need_point``: the
        contact state in the extras holds the closest points too.
        """
        mech, nb, m = self.mech, self.nb, self.m
        n_rows = delta.shape[0]
        z = phasors(delta)
        u = mech.slider_direction
        # the constant part of the Jacobian from a template: that of the active set when every
        # row has the same (a sweep's batch), else that of all contacts open (rows then set below)
        uniform = self.n_multipliers and (n_rows == 1 or active.strides[0] == 0)
        if uniform:
            tmpl, closed, *rows = self._template(np.asarray(active[0], bool))
        else:
            tmpl, rows = self._template(np.zeros(self.n_multipliers, bool))[0], None
            closed = bool(active.any()) if self.n_multipliers else False
        # the contacts enter unless a unilateral law has them all open (their rows say nu = 0)
        with_contacts = self.disk is not None and (not self.n_multipliers or need_contacts or closed)
        e = mech.constraints.n
        # loops and contact start points in one evaluation, sliced apart
        val, r = evaluate_complex(mech.kkt_exprs if with_contacts else mech.constraints, z, x, u)
        cr = r[:, :e]  # (N, e, nb) rotated terms of the loop closures
        res = np.empty((n_rows, self.n))
        jac = np.empty((n_rows, self.n, self.n))
        jac[...] = tmpl
        # loop closure: rows (x, y) of each cut joint; d c / d delta_k = i r_k = (-Im r_k, Re r_k)
        res[:, nb:nb + m] = val[:, :e].view(np.float64)  # (x, y) interleaved
        jmat = jac[:, nb:nb + m, :nb]
        np.negative(cr.imag, out=jmat[:, 0::2, :])
        jmat[:, 1::2, :] = cr.real
        jac[:, :nb, nb:nb + m] = np.swapaxes(jmat, 1, 2)
        # (the contact rows of res, if any, are all written below: by _open_constraint_rows or _constraint_rows)
        # springs and constraint curvature, written straight into the Jacobian's first block:
        # with lam_e = lam_x + i lam_y, sum_e conj(lam_e) r_ek holds -(J^T lam)_k in its imaginary
        # part and -(d2c/d delta_k^2 . lam) in its real part
        lr = (np.conj(np.ascontiguousarray(lam).view(complex))[:, None, :] @ cr)[:, 0]  # (N, nb)
        grad = res[:, :nb]  # the energy gradient, in place: the contact terms below subtract from it
        np.subtract(delta @ mech.spring_matrix.T, lr.imag, out=grad)
        hess = jac[:, :nb, :nb]  # the spring matrix, from the template
        _diagonal(jac, nb)[...] -= lr.real  # the rotation block's diagonal
        extras: dict = {}
        if self.disk is not None:
            if not with_contacts:
                self._open_constraint_rows(res, jac, nu)
            else:
                pz, pr = val[:, e:], r[:, e:]
                if self.n_multipliers:
                    # only the force-weighted sum of the gap Hessians enters the equations
                    cs = _contact_state(mech, self.disk, z, pz, pr, need_hess=closed, need_point=need_point,
                                        hess_weights=nu, centre=self._centre)
                    extras["contact"] = cs
                    self._constraint_rows(cs, nu, active, res, jac, grad, hess, rows)
                else:
                    cs = _contact_state(mech, self.disk, z, pz, pr, need_hess=None, need_point=need_point,
                                        centre=self._centre)
                    extras["contact"] = cs
                    extras["penalty_force"] = self._force_law_terms(cs, grad, hess)
        return res, jac, extras

    def jacobians(self, x: np.ndarray, delta: np.ndarray,
                  kkt: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The loop-closure Jacobian (N, m, nb) and the contact gaps' gradients (N, nc, nb) [m/rad]
        at the configurations: the first-order blocks of :meth:`assemble`'s Jacobian, without
        the rest of the KKT system (the statics of a frozen pose need only these).

        ``kkt``: a unilateral law's KKT Jacobian (N, n, n) already assembled there with the
        contacts evaluated, as :meth:`solve_event` returns it (within
        :data:`CONTACT_REUSE_STEP` of the configurations): its blocks are returned (views),
        instead of evaluating the linkage again; they lag by a relative ~1e-12 at most."""
        if kkt is not None:
            return kkt[:, self.nb:self.nb + self.m, :self.nb], _last_gradients(kkt, self.nb, self.nb + self.m, self.nc)
        mech, e = self.mech, self.mech.constraints.n
        z = phasors(delta)
        val, r = evaluate_complex(mech.kkt_exprs if self.disk is not None else mech.constraints, z, x,
                                  mech.slider_direction)
        jmat = np.empty((delta.shape[0], self.m, self.nb))
        np.negative(r[:, :e].imag, out=jmat[:, 0::2, :])
        jmat[:, 1::2, :] = r[:, :e].real
        if self.disk is None:
            return jmat, np.zeros((delta.shape[0], 0, self.nb))
        cs = _contact_state(mech, self.disk, z, val[:, e:], r[:, e:], need_hess=False, need_point=False,
                            centre=self._centre)
        return jmat, cs.grad

    def _open_constraint_rows(self, res: np.ndarray, jac: np.ndarray, nu: np.ndarray) -> None:
        """Unilateral law, every contact open: the multiplier rows say nu = 0."""
        k0 = self.nb + self.m
        _diagonal(jac, self.nc, k0)[...] = 1.0
        res[:, k0:k0 + self.nc] = nu

    def _constraint_rows(self, cs: ContactState, nu: np.ndarray, active: np.ndarray, res: np.ndarray,
                         jac: np.ndarray, grad: np.ndarray, hess: np.ndarray, rows: list | None = None) -> None:
        """Unilateral law: -G^T nu in the gradient, g_active = 0 and nu_inactive = 0 rows.

        ``rows``: when every row has the same active set, the closed and open contacts and
        their rows in the KKT system (from :meth:`_template`, which also holds the open rows'
        diagonal); None: the active set is read row by row."""
        nb, k0 = self.nb, self.nb + self.m
        grad -= _contract_rows(nu, cs.grad)
        hess -= cs.weighted_hess
        np.negative(np.swapaxes(cs.grad, 1, 2), out=jac[:, :nb, k0:k0 + self.nc])
        if rows is not None:
            closed, open_, closed_rows, open_rows = rows
            jac[:, closed_rows, :nb] = cs.grad[:, closed]
            res[:, closed_rows] = cs.gap[:, closed]
            res[:, open_rows] = nu[:, open_]
            return
        jac[:, k0:k0 + self.nc, :nb] = np.where(active[:, :, None], cs.grad, 0.0)
        _diagonal(jac, self.nc, k0)[...] = np.where(active, 0.0, 1.0)
        res[:, k0:k0 + self.nc] = np.where(active, cs.gap, nu)

    def _force_law_terms(self, cs: ContactState, grad: np.ndarray, hess: np.ndarray) -> np.ndarray:
        """Force law: the contact energy's gradient -G^T F(g) and Hessian -dF/dg G^T G - F g''."""
        force, slope = self.law.normal_force(cs.gap)
        grad -= np.einsum("njk,nj->nk", cs.grad, force)
        hess -= np.einsum("nj,njk,njl->nkl", slope, cs.grad, cs.grad)
        hess -= np.einsum("njkl,nj->nkl", cs.hess, force)
        return force

    # -- Newton ---------------------------------------------------------------------------
    def solve(self, x: np.ndarray, delta0: np.ndarray, lam0: np.ndarray | None = None,
              nu0: np.ndarray | None = None, active: np.ndarray | None = None,
              raise_on_failure: bool = True, anchor: tuple[float, np.ndarray] | None = None,
              stop_angle: float = TOL_ANGLE, stop_force: float = FORCE_STEP_LIMIT,
              max_iter: int = MAX_ITER, max_correction: float = TOL_ANGLE,
              nodes: bool = False) -> tuple[Equilibrium, np.ndarray]:
        """Solve the batch from the initial guess; return the equilibria and a converged mask.

        Newton's method on the KKT system, damped only by a cap on the angle update
        (:data:`MAX_STEP`).  A row has converged when its angle update is below
        :data:`TOL_ANGLE` and its actuator force moved by less than :data:`FORCE_STEP_LIMIT`;
        the final assembly then yields the tangent dy/dX (and one more Newton correction) from
        the same factorisation.

        Parameters
        ----------
        x : (N,) slider positions [m]
        delta0 : (N, nb) initial body rotations [rad]
        lam0 : (N, m) initial loop multipliers [N] (zeros if None)
        nu0 : (N, nc) initial contact forces [N] (zeros if None; a force law ignores them)
        active : (N, nc) bool, unilateral contacts held closed (a force law ignores it)
        raise_on_failure : bool
            Raise :class:`ConvergenceError` if any row fails; else report it in the mask.
        anchor : (float, (N, nb) ndarray) or None
            A spring of this stiffness [N m/rad] on every body towards these rotations [rad],
            added to the energy: the solution is then not an equilibrium of the mechanism but a
            start for one (:func:`~sensgrip.mechanics.continuation.follow_branch` uses it to
            pass a corner of the path where the loop forces must jump from zero).
        stop_angle, stop_force : float
            The angle update [rad] and actuator-force update [N] below which Newton stops and
            the final correction follows: :data:`TOL_ANGLE` and :data:`FORCE_STEP_LIMIT` unless
            the rows are only starting points (a coarse pass's nodes,
            :data:`~sensgrip.mechanics.continuation.NODE_STOP`).
        max_iter : int
            Newton iterations before the rows not yet converged count as failed:
            :data:`MAX_ITER`, or fewer for a coarse pass's nodes
            (:data:`~sensgrip.mechanics.continuation.NODE_MAX_ITER`).
        max_correction : float
            The final correction [rad] below which a row counts as an equilibrium:
            :data:`TOL_ANGLE`, or looser for a coarse pass's nodes
            (:data:`~sensgrip.mechanics.continuation.NODE_STOP_RIGID`).
        nodes : bool
            The rows are only a coarse pass's nodes (starting points and event brackets, never
            rows of a result): after the final correction their gaps are evaluated again, while
            the gap gradients and closest points are those of the last assembly (see
            :meth:`_finish`).
        """
        x = np.asarray(x, dtype=float)
        n_rows = x.shape[0]
        nm = self.n_multipliers
        delta = np.array(delta0, dtype=float, copy=True)
        lam = np.zeros((n_rows, self.m)) if lam0 is None else np.array(lam0, dtype=float, copy=True)
        nu = np.zeros((n_rows, nm)) if nu0 is None else np.array(self.multipliers(nu0), dtype=float, copy=True)
        act = np.zeros((n_rows, nm), bool) if active is None else np.asarray(self.multipliers(active), bool)
        converged = np.zeros(n_rows, bool)
        it = 0
        for it in range(1, max_iter + 1):
            res, jac, _ = self.assemble(x, delta, lam, nu, act)
            if anchor is not None:
                self._add_anchor(res, jac, delta, anchor)
            step = _solve(jac, -res)
            # (the whole batch checked first: one reduction, not one per row, in the common case)
            all_finite = bool(np.isfinite(step).all())
            if not all_finite:
                finite = np.isfinite(step).all(axis=1)
                step[~finite] = 0.0
            big = np.abs(step[:, :self.nb]).max(axis=1)
            damped = big.max() > MAX_STEP  # (NaN-free here: the bad rows' steps are zeroed)
            if damped:
                scale = np.where(big > MAX_STEP, MAX_STEP / np.maximum(big, TINY_STEP), 1.0)
                step *= scale[:, None]
            self._apply(step, delta, lam, nu)
            d_force = np.abs(step[:, self.nb:self.nb + self.m] @ self.c_x)
            # The multipliers enter the equations linearly: once the angle step is small, the
            # final correction in _finish leaves a force error of order (angle step x force
            # step), so the force step may be looser than the target here.
            converged = (big < stop_angle) & (d_force < stop_force)
            if not all_finite:
                converged &= finite
            if damped:
                converged &= scale == 1.0
            if converged.all():
                break
        eq, correction = self._finish(x, delta, lam, nu, act, it, anchor, nodes)
        # Residual check on every row: the final Newton correction of a converged row is of the
        # order of the square of the last step, far below TOL_ANGLE; a larger one means the row
        # stopped on a step criterion without being an equilibrium.
        ok = converged & (correction < max_correction)
        if not (np.isfinite(eq.delta).all() and np.isfinite(eq.stiffness).all()):
            ok &= np.isfinite(eq.delta).all(axis=1) & np.isfinite(eq.stiffness)
        if raise_on_failure and not ok.all():
            bad_x = x[~ok]
            raise ConvergenceError(
                f"equilibrium did not converge in {max_iter} Newton iterations at {bad_x.size} slider position(s), "
                f"first at X = {bad_x[0] / MM:.6g} mm; the linkage may be near a singular (toggle) position there"
            )
        return eq, ok

    def _add_anchor(self, res: np.ndarray, jac: np.ndarray, delta: np.ndarray,
                    anchor: tuple[float, np.ndarray]) -> None:
        """The anchor spring of :meth:`solve` (stiffness k [N m/rad] towards rotations d0 [rad]):
        its torque k (delta - d0) in the residual, k on the Jacobian's rotation diagonal."""
        k, d0 = anchor
        res[:, :self.nb] += k * (delta - d0)
        _diagonal(jac, self.nb)[...] += k

    def _apply(self, step: np.ndarray, delta: np.ndarray, lam: np.ndarray, nu: np.ndarray) -> None:
        delta += step[:, :self.nb]
        lam += step[:, self.nb:self.nb + self.m]
        if nu.shape[1]:
            nu += step[:, self.nb + self.m:]

    def at_rest(self) -> Equilibrium:
        """The as-built pose at X = 0 (zero rotations and forces) with its tangent.

        The same for every sweep of this solver, so it is solved once and kept, its arrays
        read-only (nothing downstream writes into an equilibrium).
        """
        if self._at_rest is None:
            nm = self.n_multipliers
            eq = self._finish(np.zeros(1), np.zeros((1, self.nb)), np.zeros((1, self.m)), np.zeros((1, nm)),
                              np.zeros((1, nm), bool), 0)[0]
            for f in _EQ_ARRAY_FIELDS:
                getattr(eq, f).setflags(write=False)
            self._at_rest = eq
        return self._at_rest

    def refresh(self, eq: Equilibrium, active: np.ndarray) -> Equilibrium:
        """Re-evaluate a converged state with another active set (new tangent, same point)."""
        nu = self.multipliers(eq.nu).copy()
        act = np.broadcast_to(self.multipliers(active), nu.shape)
        return self._finish(eq.x.copy(), eq.delta.copy(), eq.lam.copy(), nu, act, eq.iterations)[0]

    def _finish(self, x: np.ndarray, delta: np.ndarray, lam: np.ndarray, nu: np.ndarray, act: np.ndarray,
                iterations: int, anchor: tuple[float, np.ndarray] | None = None,
                nodes: bool = False) -> tuple[Equilibrium, np.ndarray]:
        """Final assembly: one more Newton correction, the tangent dy/dX, force, stiffness.

        Returns the equilibria and the (N,) size of that correction's angle part [rad] (inf
        where it is not finite), the residual measure of :meth:`solve`.

        The contacts of the result: where the correction is round-off (below
        :data:`CONTACT_REUSE_STEP`), those of the assembly moved to first order; for ``nodes``
        (a coarse pass's, see :meth:`solve`), the gaps evaluated at the corrected rotations and the
        gradients and closest points of the assembly: a node's correction is up to ~1e-3 rad, so
        its d gap / dX lags by a relative ~1e-3, which only moves the starting guess of an event
        solve bracketed by the node (:func:`~sensgrip.mechanics.events.locate_event`), never its
        converged result; its gap, which decides whether the node is past an event, is exact, as
        before (the full evaluation costs ~2.5x the gaps' on the benchmark's 31 nodes); else they
        are evaluated again.
        """
        res, jac, extras = self.assemble(x, delta, lam, nu, act, need_point=True)
        if anchor is not None:
            self._add_anchor(res, jac, delta, anchor)
        rhs = np.zeros((x.shape[0], self.n, 2))
        rhs[:, :, 0] = -res
        rhs[:, self.nb:self.nb + self.m, 1] = -self.c_x
        sol = _solve(jac, rhs)
        corr = sol[:, :, 0]
        size = np.abs(corr[:, :self.nb]).max(axis=1, initial=0.0)
        if np.isfinite(corr).all():
            self._apply(corr, delta, lam, nu)
        else:
            size = np.where(np.isfinite(corr).all(axis=1), size, np.inf)
            self._apply(np.nan_to_num(corr), delta, lam, nu)
        tang = sol[:, :, 1]
        cs = extras.get("contact")
        if cs is not None:
            if size.max(initial=0.0) < CONTACT_REUSE_STEP:  # the correction moved them by round-off only
                cs = _moved_contacts(cs, corr[:, :self.nb])
            elif nodes:
                cs = ContactState(self._gaps_of(x, delta), cs.grad, cs.hess, cs.point)
            else:
                cs = None
        return self.package(x, delta, lam, nu, act, tang, iterations, contacts=cs), size

    def package(self, x: np.ndarray, delta: np.ndarray, lam: np.ndarray, nu: np.ndarray, act: np.ndarray,
                tang: np.ndarray, iterations: int = 0, contacts: ContactState | None = None) -> Equilibrium:
        """Build an :class:`Equilibrium` from a solution and its tangent dy/dX (with the gaps,
        gradients and closest points ``contacts`` of the solution if the caller has them, else
        they are evaluated here)."""
        d_delta = tang[:, :self.nb]
        d_lam = tang[:, self.nb:self.nb + self.m]
        mult = self.mech.multiplicity
        force = mult * (lam @ self.c_x)
        stiffness = mult * (d_lam @ self.c_x)
        n_rows = x.shape[0]
        if self.disk is None:
            zeros = np.zeros((n_rows, 0))
            return Equilibrium(x, delta, lam, zeros, force, stiffness, d_delta, zeros, zeros, zeros,
                               np.zeros((n_rows, 0, 2)), iterations)
        if contacts is None:
            cs, d_gap = self._contacts_of(x, delta, d_delta)
        else:
            cs, d_gap = contacts, _apply_rows(contacts.grad, d_delta)
        if self.n_multipliers:
            nu_out = nu.copy()
            d_nu = tang[:, self.nb + self.m:]
        else:
            nu_out, slope = self.law.normal_force(cs.gap)
            d_nu = slope * d_gap
        return Equilibrium(x, delta, lam, nu_out, force, stiffness, d_delta, d_nu, cs.gap, d_gap, cs.point,
                           iterations)

    def _contacts_of(self, x: np.ndarray, delta: np.ndarray, d_delta: np.ndarray,
                     starts: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> tuple[ContactState, np.ndarray]:
        """Contact state (gaps, gradients, closest points) of a solved batch and d gap / dX;
        ``starts``: the batch's :func:`contact_starts`, if the caller keeps them."""
        z, pz, pr = contact_starts(self.mech, x, delta) if starts is None else starts
        cs = _contact_state(self.mech, self.disk, z, pz, pr, need_hess=False, centre=self._centre)
        return cs, _apply_rows(cs.grad, d_delta)

    def _gaps_of(self, x: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """Contact gaps (N, nc) [m] of configurations, without their derivatives or points."""
        z = phasors(delta)
        pz = evaluate_complex(self.mech.contact_starts, z, x, self.mech.slider_direction, terms=False)[0]
        return _contact_state(self.mech, self.disk, z, pz, None, need_point=False, need_grad=False,
                              centre=self._centre).gap

    def with_open_contacts(self, free: Equilibrium, until_gap: float | None = None,
                           starts: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Equilibrium:
        """Rows of the free motion (solved without an object, same mechanism) as rows of this
        solver's branch with every unilateral contact open: the same equations (open contacts
        carry no force and do not enter them), plus the gaps to this object.

        With ``until_gap`` [m], the rows end at the first one where some gap is below it (that
        row included; every row if none is).  ``starts``: the :func:`contact_starts` of the rows,
        if the caller keeps them (they do not depend on the object: a model keeps them with its
        free motion, see :func:`~sensgrip.mechanics.sweep.free_motion`).
        """
        if not self.n_multipliers or free.nu.shape[1]:
            raise SolverError("with_open_contacts: needs a unilateral contact law and rows solved without an object")
        # the contacts of every row in one evaluation (cheaper than the gaps first, then the rest
        # for the rows kept: the call count, not the row count, sets the cost of a few hundred rows)
        cs, d_gap = self._contacts_of(free.x, free.delta, free.d_delta, starts)
        if until_gap is not None:
            hit = np.flatnonzero((cs.gap < until_gap).any(axis=1))
            if hit.size:
                k = int(hit[0]) + 1
                free = free.take(slice(0, k))
                cs, d_gap = ContactState(cs.gap[:k], cs.grad[:k], cs.hess[:k], cs.point[:k]), d_gap[:k]
        zeros = np.zeros((free.x.size, self.nc))
        return Equilibrium(free.x, free.delta, free.lam, zeros, free.force, free.stiffness, free.d_delta, zeros.copy(),
                           cs.gap, d_gap, cs.point, free.iterations)

    def solve_event(self, guess: Equilibrium, active: np.ndarray,
                    j: int) -> tuple[Equilibrium, bool, np.ndarray | None]:
        """Locate a contact event: the equilibrium where contact ``j`` switches, X unknown.

        Unilateral law only.  For an open contact the extra equation is ``g_j = 0`` (it just
        touches, with zero force); for a closed one it is ``nu_j = 0`` (it is about to lift
        off).  The slider position becomes an unknown (column ``dr/dX``: ``c_X`` in the loop
        rows), so one Newton solve of size n + 1 finds the event to machine precision.

        Parameters
        ----------
        guess : Equilibrium
            One row near the event.
        active : (nc,) bool
            Closed contacts on the branch being followed.
        j : int
            The switching contact.

        Returns
        -------
        Equilibrium, bool, ndarray or None
            The event state (without tangent: see :meth:`refresh` and :meth:`switched_branch`),
            whether Newton converged, and the KKT Jacobian (1, n, n) of ``active`` at the event
            for :meth:`switched_branch` (that of the last assembly, where the last step moved the
            state by round-off only, see :data:`CONTACT_REUSE_STEP`; else None).
        """
        if not self.n_multipliers:
            raise SolverError("contact events exist only for a unilateral contact law (a rigid object)")
        nb, m, n = self.nb, self.m, self.n
        x = guess.x.copy()
        delta, lam = guess.delta.copy(), guess.lam.copy()
        nu = guess.nu.copy()
        act = active[None]
        ok = False
        for _ in range(MAX_ITER):
            res, jac, extras = self.assemble(x, delta, lam, nu, act, need_contacts=True, need_point=True)
            big = np.zeros((1, n + 1, n + 1))
            big[:, :n, :n] = jac
            big[:, nb:nb + m, n] = self.c_x
            r = np.zeros((1, n + 1))
            r[:, :n] = res
            if active[j]:
                big[0, n, nb + m + j] = 1.0
                r[0, n] = nu[0, j]
            else:
                cs = extras["contact"]
                big[0, n, :nb] = cs.grad[0, j]
                r[0, n] = cs.gap[0, j]
            step = _solve(big, -r)
            if not np.isfinite(step).all():
                break
            big_angle = np.abs(step[0, :nb]).max()
            if big_angle > MAX_STEP:
                step *= MAX_STEP / big_angle
            self._apply(step[:, :n], delta, lam, nu)
            x = x + step[:, n]
            if (big_angle < TOL_ANGLE and abs(step[0, n]) < TOL_EVENT_X
                    and abs(step[0, nb:nb + m] @ self.c_x) < TOL_FORCE):
                ok = True
                break
        # the contacts of the last assembly, if the last step moved them by round-off only (and X
        # moves no contact segment at fixed rotations, else the step in X would move them too)
        contacts = (_moved_contacts(extras["contact"], step[:, :nb])
                    if ok and self._contacts_fixed_in_x and big_angle < CONTACT_REUSE_STEP else None)
        # no tangent here: the caller re-evaluates with the active set of the new branch
        return (self.package(x, delta, lam, nu, act, np.zeros((1, n)), 0, contacts=contacts), ok,
                None if contacts is None else jac)

    def switched_branch(self, eq: Equilibrium, jac: np.ndarray, active: np.ndarray,
                        new_active: np.ndarray) -> Equilibrium:
        """The event state ``eq`` (from :meth:`solve_event`, the switching contacts' forces zero)
        on the branch of ``new_active``, with its tangent: :meth:`refresh` without assembling again.

        ``jac`` is the event's KKT Jacobian (1, n, n) of ``active``, from :meth:`solve_event`.  The
        switching contacts carry zero force, so they weigh nothing in the rotation block and the
        branches' Jacobians differ only in those contacts' rows: a closing contact's row becomes
        its gap gradient (g_j = 0), an opening one's the identity row (nu_j = 0).  The state is an
        equilibrium of both branches (the event solve converged), so no correction is due.
        """
        nb, k0 = self.nb, self.nb + self.m
        grad = _last_gradients(jac, nb, k0, self.nc)
        jac = jac.copy()
        for jj in np.flatnonzero(new_active != active):
            row = jac[0, k0 + jj]
            row[:] = 0.0
            if new_active[jj]:
                row[:nb] = grad[0, jj]
            else:
                row[k0 + jj] = 1.0
        rhs = np.zeros((1, self.n))
        rhs[:, nb:k0] = -self.c_x
        tang = _solve(jac, rhs)
        cs = ContactState(eq.gap, grad, np.empty((1, self.nc, 0, 0)), eq.contact_point)
        act = np.asarray(new_active, bool)[None]
        return self.package(eq.x, eq.delta, eq.lam, self.multipliers(eq.nu), act, tang, eq.iterations, contacts=cs)


def contact_starts(mech: Mechanism, x: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The body phasors (N, nb) of configurations and their contact segments' start points (N, nc)
    with the rotated terms (N, nc, nb), complex (:func:`~sensgrip.mechanics.linkage.evaluate_complex`):
    what the contact state of any object is evaluated from."""
    z = phasors(delta)
    pz, pr = evaluate_complex(mech.contact_starts, z, x, mech.slider_direction)
    return z, pz, pr


def _last_gradients(jac: np.ndarray, nb: int, k0: int, nc: int) -> np.ndarray:
    """The contacts' gap gradients (N, nc, nb) [m/rad] held in a unilateral KKT Jacobian: its
    contact columns of the rotation rows are -G^T for every contact, closed or open."""
    return -np.swapaxes(jac[:, :nb, k0:k0 + nc], 1, 2)


def _moved_contacts(cs: ContactState, step: np.ndarray) -> ContactState:
    """The contact state ``cs`` (with points) after a rotation step (N, nb) [rad] of at most
    :data:`CONTACT_REUSE_STEP`, instead of evaluating the contacts again there: the gaps move by
    grad . step (exact to the square of the step, far below round-off), the gradients and closest
    points are kept (they lag by a relative ~1e-12 at most)."""
    return ContactState(cs.gap + _apply_rows(cs.grad, step), cs.grad, cs.hess, cs.point)


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """The sorted indices ``idx`` as a slice where they are consecutive, else themselves."""
    if idx.size and idx[-1] - idx[0] == idx.size - 1:
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


def _apply_rows(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row by row matrix-vector products ``a[i] @ v[i]``, (N, p, q) and (N, q) -> (N, p): einsum, ~3x
    cheaper than a stacked matmul (one BLAS call per row) on the solver's batches of 2 x 5 matrices."""
    return np.einsum("npq,nq->np", a, v)


def _contract_rows(v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Row by row vector-matrix products ``v[i] @ a[i]``, (N, p) and (N, p, q) -> (N, q) (as
    :func:`_apply_rows`)."""
    return np.einsum("np,npq->nq", v, a)


def _diagonal(a: np.ndarray, k: int, start: int = 0) -> np.ndarray:
    """View (N, k) of the diagonal entries ``start .. start + k - 1`` of a C-contiguous batch of
    square matrices ``a`` (N, n, n): a strided view, where indexing with index arrays would
    gather the entries and scatter them back."""
    if not a.flags.c_contiguous:  # a reshape would copy, and writes to the view be lost
        raise ValueError("_diagonal: the batch of matrices must be C-contiguous")
    n = a.shape[1]
    return a.reshape(a.shape[0], n * n)[:, start * (n + 1):(start + k) * (n + 1):n + 1]


def _solve(jac: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Batched solve; singular rows come back as NaN instead of failing the whole batch."""
    vec = rhs.ndim == jac.ndim - 1
    b = rhs[..., None] if vec else rhs
    try:
        out = np.linalg.solve(jac, b)
    except np.linalg.LinAlgError:
        out = np.full(b.shape, np.nan)
        for i in range(jac.shape[0]):
            try:
                out[i] = np.linalg.solve(jac[i], b[i])
            except np.linalg.LinAlgError:
                pass
    return out[..., 0] if vec else out
