"""Following one branch of equilibria (a fixed set of closed contacts) along the slider.

:func:`solve_from` solves a batch of slider positions warm-started from a known state;
rows whose batch Newton fails, or lands on another branch, are followed by
:func:`follow_branch`, single-configuration continuation with step halving.  Contact
multipliers and active flags are passed as (nc,) / (N, nc) arrays; the solver keeps only the
columns its contact law needs (:meth:`~sensgrip.mechanics.solver.Solver.multipliers`).

Every returned row is checked, not only the rows whose Newton failed: a converged row must lie
on the branch of the row before it (within :data:`BRANCH_TOL` of that row's tangent
prediction), else it is re-solved by continuation from there.  A batch that converges onto
another equilibrium (a penetrating pose of a stiff penalty law, say) therefore never reaches
the result.

A branch ends at its first contact event.  Callers pass ``stop`` (a row mask of "an event has
happened here", :func:`sensgrip.mechanics.events.violations`); once a row is flagged, nothing
beyond it is solved, so a loop that toggles *past* an event (on the continuation of the branch
into penetration, which the sweep never uses) cannot fail the sweep, whatever the grid.  The
flagged row ends the batch; it may lie between grid points when continuation flagged one of
its intermediate steps.

Where the step halvings of :func:`follow_branch` run out, one more kind of step is tried
before the branch is declared lost: a corner of the path (a sub-chain of free pins reaching
full stretch, where the loop forces jump from zero), passed by a step solved first with the
bodies weakly anchored to the current pose (:func:`_corner_step`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from sensgrip.errors import LinkageClosureError
from sensgrip.mechanics.solver import Equilibrium, Solver
from sensgrip.units import MM

#: stride of the coarse pass of a long batch (see solve_from)
COARSE = 8
#: Newton's stopping steps for the coarse pass's rows, angle [rad] and actuator force [N], and
#: the largest final correction [rad] a node may have: those rows are only nodes of the fine
#: pass's starting guess (and brackets of the event location), never rows of the result.  With a
#: force law (a compliant object), after steps below (1e-3 rad, 0.1 N) the final correction is
#: ~1e-7 rad and ~1e-4 N and leaves a node ~1e-13 rad from the equilibrium, while the fine pass
#: starts ~1e-9 rad from it (the cubic interpolation between nodes 8 rows apart) and converges to
#: solver.TOL_ANGLE / FORCE_STEP_LIMIT (this saved a coarse iteration, 3 -> 2).  A force law keeps
#: these, not NODE_STOP_RIGID's: its Newton contraction grows with the object stiffness, and its
#: rows' last digits depend on the fine pass's start (NODE_STOP_RIGID moved the drive stiffness of
#: tests/mechanics' pinned 1e6 N/m, 92.5 mm sweep by a relative 7e-6 on two rows, beyond its 1e-9).
NODE_STOP = (1e-3, 0.1, 1e-5)
#: ... and without an object or with a rigid one (no force law): one Newton step, then the final
#: correction.  On the benchmark sweeps the first step is <= 0.04 rad and the final correction
#: <= 6e-4 rad, so a node is ~3e-7 rad from its equilibrium (the error after a Newton step is
#: ~0.8 x the step squared there) and its tangent off by a relative ~1e-3; the fine pass then
#: starts <= 2.3e-7 rad off (<< solver.TOL_ANGLE: it still converges in one iteration) and ends
#: 1e-14 rad off before its final correction, as before.  Where a node's final correction exceeds
#: 1e-3 rad the batch is solved again under NODE_STOP (:func:`_solve_nodes`), so a fine pass never
#: starts further off than ~1e-5 rad.  The force step is no criterion: the multipliers enter
#: linearly, the final correction sets them.  Saves one Newton assembly of the coarse pass (2 -> 1
#: iterations on the 401-step benchmark sweep, and on the free motion it starts from).
NODE_STOP_RIGID = (0.05, np.inf, 1e-3)
#: Newton iterations of the coarse pass before its nodes not yet converged count as failed (and
#: are reached by continuation from the last good node, as every failed row is).  Nodes start
#: from the tangent prediction: in the mechanics and twin tests every coarse pass that converges
#: does so in 1-6 iterations (one in 11), while the 49 that ran to solver.MAX_ITER (40) held
#: nodes that never converge - deep in a compliant contact, 1.6-2.6 mm beyond the start, where
#: the prediction is far off.  Those 30 iterations more were 40 % of the twin's 92 mm load table.
#: Changes the nodes, so the rows, at round-off only: the fine pass converges to the same
#: tolerances from either start (the twin's 92 mm load tables: forces within 2e-12 N, drive
#: stiffness within 2e-7 N/m, 1e-13 and 1e-11 relative, pose codes equal; 88, 94 and 95 mm
#: bitwise equal; benchmarks/twin_log_identity.py: ground truth within 2e-12 N and 2e-16 m,
#: measured channels bitwise).
NODE_MAX_ITER = 15
#: largest distance [rad] of a batch row's rotations from the tangent prediction of the
#: previous row for it to count as the same branch.  The two circle-intersection branches of
#: a loop are a large fraction of a radian apart, a branch's tangent prediction over one grid
#: step is off by ~1e-4 rad: 0.05 rad separates them with margin on both sides.
BRANCH_TOL = 0.05
#: the same test in continuation, widened in proportion to the step [rad/m]: a long first
#: step (the whole interval) may curve away from its tangent by more than BRANCH_TOL
BRANCH_TOL_PER_M = 10.0
#: the corrector's distance from the tangent prediction may exceed the prediction's own reach only up
#: to this [rad]: on a branch the tangent's error over a step is second order, well below its reach
#: (~1e-4 rad over a 25 um grid step, BRANCH_TOL's comment), while a row on another solution lies
#: as far from the prediction as the other solution is.  Near a fold in X (95.5 mm, nylon: the distal
#: phalanx alone blocking the slider, the force rising as 1/(X_block - X)) such a solution 0.07 rad
#: away fell within BRANCH_TOL of a prediction that reached 0.03 rad towards it, and the rows ran on
#: to the end of the stroke on 6 of 32 grids; with this bound the steps shorten into the fold instead
CORRECTOR_SLACK = 1e-3
#: step halvings of the continuation before it declares the branch lost
MAX_HALVINGS = 30
#: stiffness of the anchor of a corner step (see _corner_step), relative to the stiffest hinge:
#: it must hold the folding mode that zero loop forces leave unsprung, and leave the start
#: close to the equilibrium past the corner (1e-8 to 1e-4 N m/rad all pass the corner of
#: test_three_free_pins_stretch_found_by_the_random_test, whose one spring is 0.0625 N m/rad)
CORNER_ANCHOR = 1e-3
#: steps a corner step tries, as fractions of what is left of the interval
CORNER_FRACTIONS = (1.0, 1e-1, 1e-2, 1e-3, 1e-4)

#: rows (N,) of an Equilibrium -> (N,) bool: "a contact event has happened by this row"
StopRule = Callable[[Equilibrium], np.ndarray]


def solve_from(solver: Solver, cur: Equilibrium, xs: np.ndarray, active: np.ndarray,
               stop: StopRule | None = None) -> Equilibrium:
    """Batch-solve ``xs`` warm-started from ``cur``; fall back to continuation where needed.

    Long batches are solved in two passes: every ``COARSE``-th row from the tangent predictor of
    ``cur`` (Newton stopped at :data:`NODE_STOP_RIGID` or, with a force law, :data:`NODE_STOP`:
    these rows are only nodes), then all rows from the cubic Hermite interpolation of those
    solutions and their tangents, which is accurate enough for Newton to converge in about one
    iteration.

    Returns the rows of ``xs`` in order, all on the branch of ``cur``.  With ``stop``, the rows
    may end early, at the first row that ``stop`` flags (possibly off the grid, see the module
    docstring); without it (or with no flagged row) every row of ``xs`` is returned.
    """
    if xs.size > 2 * COARSE:
        idx = np.arange(COARSE - 1, xs.size, COARSE)  # every COARSE-th row and the last
        if idx[-1] != xs.size - 1:
            idx = np.append(idx, xs.size - 1)
        coarse = _solve_nodes(solver, cur, xs[idx], active, stop)
        flagged = _flagged(stop, coarse)
        if flagged is None:
            nodes = Equilibrium.concat([cur, coarse])
            return _solve_rows(solver, nodes, xs, active, *_hermite_guess(nodes, xs), fallback_from=cur, stop=stop)
        # An event lies before coarse row c: solve the grid rows before it, end with row c.
        c = flagged
        nodes = Equilibrium.concat([cur, coarse.take(slice(0, c + 1))])
        xs_fine = xs[xs < coarse.x[c]]
        if xs_fine.size == 0:
            return coarse.take(c)
        fine = _solve_rows(solver, nodes, xs_fine, active, *_hermite_guess(nodes, xs_fine), fallback_from=cur,
                           stop=stop)
        if _flagged(stop, fine) is not None:
            return fine
        return Equilibrium.concat([fine, coarse.take(c)])
    return _solve_rows(solver, cur, xs, active, *_linear_guess(cur, xs), stop=stop)


def _solve_nodes(solver: Solver, cur: Equilibrium, xs: np.ndarray, active: np.ndarray,
                 stop: StopRule | None) -> Equilibrium:
    """The coarse pass's nodes at ``xs`` from the tangent predictor of ``cur``: without an object
    or with a rigid one, first by :data:`NODE_STOP_RIGID` alone; where a node fails it or leaves
    the branch (a design the benchmark does not cover), the batch is solved again under
    :data:`NODE_STOP`, with continuation for the nodes that still fail, as a force law's always is
    (continuation right away, single rows with step halving, took ~2x the assemblies of the
    random-linkage family of tests/mechanics)."""
    guess = _linear_guess(cur, xs)
    if solver.law is None or solver.law.unilateral:
        angle, force, correction = NODE_STOP_RIGID
        eq, ok = solver.solve(xs, *guess, np.broadcast_to(active, (xs.size, active.size)), raise_on_failure=False,
                              stop_angle=angle, stop_force=force, max_correction=correction, max_iter=NODE_MAX_ITER,
                              nodes=True)
        if ok.all() and _continuous(cur.take(0), eq, _rigid(solver)).all():
            return eq
    return _solve_rows(solver, cur, xs, active, *guess, stop=stop, node_stop=NODE_STOP)


def _flagged(stop: StopRule | None, eq: Equilibrium) -> int | None:
    """First row of ``eq`` that ``stop`` flags; None if none (or no rule)."""
    if stop is None:
        return None
    rows = np.flatnonzero(stop(eq))
    return int(rows[0]) if rows.size else None


def _linear_guess(cur: Equilibrium, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tangent predictor from ``cur``; multipliers held."""
    dx = xs - cur.x[0]
    delta0 = cur.delta + dx[:, None] * cur.d_delta
    lam0 = cur.lam.repeat(xs.size, axis=0)  # (the solver copies its start anyway; repeat is cheaper than a view)
    nu0 = cur.nu.repeat(xs.size, axis=0)
    return delta0, lam0, nu0


def _hermite_guess(nodes: Equilibrium, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic Hermite interpolation of the rotations (values and tangents at the nodes),
    linear interpolation of the multipliers, at ``xs``."""
    xn = nodes.x
    k = np.searchsorted(xn, xs, side="right") - 1
    k = np.minimum(np.maximum(k, 0), xn.size - 2)  # (np.clip's wrapper costs more)
    # Each node interval's cubic in t = (x - x_lo) / h, d_lo + t (h d'_lo + t (c2 + t c3)), and its
    # multipliers' line, as coefficients computed on the intervals and gathered for the rows in one
    # take each; then every row operation is on contiguous (rows, nb) arrays: an operand broadcast
    # along the short last axis (t as (rows, 1)) or a column slice of a wider table makes numpy loop
    # over the rows in inner loops of nb elements, which cost ~2x this whole evaluation (the same
    # polynomial as the Hermite basis h00..h11, to round-off of the guess)
    x_lo, h = xn[:-1], np.diff(xn)
    d_lo, d_hi = nodes.delta[:-1], nodes.delta[1:]
    s_lo, s_hi = h[:, None] * nodes.d_delta[:-1], h[:, None] * nodes.d_delta[1:]
    rise = d_hi - d_lo
    coef = np.stack([d_lo, s_lo, 3 * rise - 2 * s_lo - s_hi, s_lo + s_hi - 2 * rise]).take(k, axis=1)
    mult = np.concatenate([nodes.lam, nodes.nu], axis=1)
    line = np.stack([mult[:-1], np.diff(mult, axis=0)]).take(k, axis=1)
    t = (xs - x_lo[k]) / h[k]
    tb = t[:, None].repeat(coef.shape[2], axis=1)
    delta0 = coef[3] * tb  # Horner, in place
    delta0 += coef[2]
    delta0 *= tb
    delta0 += coef[1]
    delta0 *= tb
    delta0 += coef[0]
    mult0 = line[1] * t[:, None].repeat(mult.shape[1], axis=1)
    mult0 += line[0]
    m = nodes.lam.shape[1]
    return delta0, mult0[:, :m], mult0[:, m:]


def _solve_rows(solver: Solver, cur: Equilibrium, xs: np.ndarray, active: np.ndarray, delta0: np.ndarray,
                lam0: np.ndarray, nu0: np.ndarray, fallback_from: Equilibrium | None = None,
                stop: StopRule | None = None, node_stop: tuple[float, float, float] | None = None) -> Equilibrium:
    """Newton on ``xs`` from the given guess (with Newton's stopping steps and largest final
    correction ``node_stop`` if the rows are only nodes, see :data:`NODE_STOP`); rows that fail
    or leave the branch are followed by continuation (up to the first row ``stop`` flags)."""
    act = np.broadcast_to(active, (xs.size, active.size))
    kw = {} if node_stop is None else {"stop_angle": node_stop[0], "stop_force": node_stop[1],
                                       "max_correction": node_stop[2], "max_iter": NODE_MAX_ITER, "nodes": True}
    eq, ok = solver.solve(xs, delta0, lam0, nu0, act, raise_on_failure=False, **kw)
    first = fallback_from if fallback_from is not None else cur.take(0)
    if ok.all() and _continuous(first, eq, _rigid(solver)).all():
        return eq
    # Continuation: walk row by row from the last good point with halving steps.
    good = []
    prev = first
    for r in range(xs.size):
        if ok[r] and on_branch(prev, eq.take(r), _rigid(solver)):
            prev = eq.take(r)
        else:
            prev = follow_branch(solver, prev.x[0], xs[r], prev.delta[0], prev.lam[0], prev.nu[0], active,
                                 start_eq=prev, stop=stop)
        good.append(prev)
        if stop is not None and stop(prev)[0]:
            break  # an event: the branch ends here
    return Equilibrium.concat(good)


def _rigid(solver: Solver) -> bool:
    """Does the corrector bound (:data:`CORRECTOR_SLACK`) apply: no object, or a rigid one?  A penalty
    law's contact stiffens the path within a step, where the corrector may legitimately travel
    further than the tangent's reach."""
    return solver.law is None or solver.law.unilateral


def _continuous(first: Equilibrium, eq: Equilibrium, rigid: bool = True) -> np.ndarray:
    """(N,) bool: each row of ``eq`` within the branch tolerance of the tangent prediction from
    the row before it (from ``first`` for row 0) and, ``rigid``, no further from it than the
    prediction's own reach plus :data:`CORRECTOR_SLACK`."""
    prev_x = np.concatenate([first.x, eq.x[:-1]])
    prev_d = np.concatenate([first.delta, eq.delta[:-1]])
    prev_t = np.concatenate([first.d_delta, eq.d_delta[:-1]])
    dx = eq.x - prev_x
    move = dx[:, None] * prev_t  # the tangent prediction's step
    err = np.abs(prev_d + move - eq.delta).max(axis=1)
    if not rigid:
        return err < branch_tolerance(dx)
    reach = np.abs(move).max(axis=1)
    return (err < branch_tolerance(dx)) & (err <= reach + CORRECTOR_SLACK)


def branch_tolerance(dx: np.ndarray | float) -> np.ndarray | float:
    """Largest distance [rad] of a row from the tangent prediction over a step ``dx`` [m] for
    it to count as the same branch (:data:`BRANCH_TOL`, widened by :data:`BRANCH_TOL_PER_M`)."""
    return BRANCH_TOL + BRANCH_TOL_PER_M * np.abs(dx)


def on_branch(a: Equilibrium, b: Equilibrium, rigid: bool = True) -> bool:
    """Did the batch row ``b`` land on the branch of ``a`` (not on another solution)?"""
    return bool(_continuous(a, b, rigid)[0])


def follow_branch(solver: Solver, x_from: float, x_to: float, delta: np.ndarray, lam: np.ndarray,
                  nu: np.ndarray, active: np.ndarray, start_eq: Equilibrium | None = None,
                  max_halvings: int = MAX_HALVINGS, stop: StopRule | None = None) -> Equilibrium:
    """Single-configuration path following from ``x_from`` to ``x_to`` with step halving.

    With ``stop``, the path ends early at the first step that ``stop`` flags (an event lies
    before it): the state returned then has ``x`` short of ``x_to``.

    Raises
    ------
    LinkageClosureError
        No equilibrium at ``x_from``, or the branch cannot be followed (a toggle or singular
        position): the message names the slider position.
    """
    act = active[None]
    rigid = _rigid(solver)
    if start_eq is None:
        start_eq, ok = solver.solve(np.array([x_from]), delta[None], lam[None], nu[None], act,
                                    raise_on_failure=False)
        if not ok[0]:
            raise LinkageClosureError(
                f"design {solver.mech.design.name!r}: no equilibrium at X = {x_from / MM:.6g} mm; the linkage "
                "loops cannot close there")
    cur = start_eq
    step = x_to - x_from
    halvings = 0
    while cur.x[0] != x_to:
        target = x_to if abs(x_to - cur.x[0]) <= abs(step) else cur.x[0] + step
        pred = cur.delta + (target - cur.x[0]) * cur.d_delta
        eq, ok = solver.solve(np.array([target]), pred, cur.lam, cur.nu, act, raise_on_failure=False)
        err = np.max(np.abs(eq.delta - pred)) if ok[0] else math.inf
        if err < branch_tolerance(target - cur.x[0]) and (
                not rigid or err <= np.max(np.abs(pred - cur.delta)) + CORRECTOR_SLACK):
            cur = eq
            if stop is not None and stop(cur)[0]:
                return cur
            continue
        step *= 0.5
        halvings += 1
        if halvings > max_halvings:
            corner = _corner_step(solver, cur, x_to, act)
            if corner is not None:  # a corner of the path, passed: carry on from beyond it
                cur, step, halvings = corner, x_to - corner.x[0], 0
                if stop is not None and stop(cur)[0]:
                    return cur
                continue
            closed = np.flatnonzero(solver.multipliers(active))
            if closed.size:
                # the contact constraints take part in the singularity: the rigid object, not a
                # loop alone, leaves the slider no position beyond here
                names = ", ".join(f"{solver.mech.contacts[j].role.value} phalanx (contact "
                                  f"{solver.mech.contacts[j].name!r}, finger {solver.mech.contacts[j].finger})"
                                  for j in closed)
                raise LinkageClosureError(
                    f"design {solver.mech.design.name!r}: the rigid object blocks the slider at X = "
                    f"{cur.x[0] / MM:.6g} mm: with the {names} on it the linkage has no position beyond (the "
                    f"drive stiffness reaches {cur.stiffness[0]:.4g} N/m there); "
                    "sweep to below that position, or use a compliant object", x_reached=float(cur.x[0]))
            raise LinkageClosureError(
                f"design {solver.mech.design.name!r}: the linkage cannot follow the slider beyond "
                f"X = {cur.x[0] / MM:.6g} mm (no equilibrium on the branch: a loop reaches a toggle or singular "
                "position there)", x_reached=float(cur.x[0]))
    return cur


def _corner_step(solver: Solver, cur: Equilibrium, x_to: float, act: np.ndarray) -> Equilibrium | None:
    """A step past a corner of the path of equilibria, or None.

    At a corner the tangent predictor fails however short the step: where a sub-chain of free
    pins reaches full stretch, the loop forces are zero on one side (the chain moves freely,
    its angles go like the square root of the distance to the corner) and finite on the other
    (the straight chain is pulled).  Newton started with the zero loop forces has no stiffness
    in the chain's folding mode (only the loop-force curvature holds it there), so it cannot
    reach the pulled equilibrium, although that is a regular solution.  Here each step is first
    solved with the bodies anchored to the current pose by a weak spring (stiffness
    :data:`CORNER_ANCHOR` times the stiffest hinge), which holds the folding mode and yields
    loop forces; the mechanism's own equilibrium is then solved from there.  The step counts
    if that converges within the branch tolerance of the current pose (a zero-order test: the
    tangent at a corner is no guide).
    """
    k = CORNER_ANCHOR * max(float(np.abs(np.diag(solver.mech.spring_matrix)).max()), 1e-300)
    for frac in CORNER_FRACTIONS:
        target = np.array([cur.x[0] + frac * (x_to - cur.x[0])])
        start, ok = solver.solve(target, cur.delta, cur.lam, cur.nu, act, raise_on_failure=False,
                                 anchor=(k, cur.delta))
        if not ok[0]:
            continue
        eq, ok = solver.solve(target, start.delta, start.lam, start.nu, act, raise_on_failure=False)
        if ok[0] and np.max(np.abs(eq.delta - cur.delta)) < branch_tolerance(target[0] - cur.x[0]):
            return eq
    return None
