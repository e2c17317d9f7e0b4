"""The warm 401-step sweep's work (issue 8 §2, <= 5 ms), counted, not timed, and the shortcuts it
takes equal to the long way.

A warm sweep of the benchmark (nylon, rigid centred 92 mm disk, 401 steps 0-8 mm, f_max = 4 N)
takes its rows up to the first touch from the model's free motion, locates the touch, follows one
branch in a coarse and a fine pass, locates the lock and solves the locked statics.  Its cost is
set by the Newton assemblies of the KKT system (each a few dozen array operations); their number
is deterministic, so it is pinned here instead of a time.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.mechanics import solver as solver_module
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.events import locate_event
from sensgrip.mechanics.sweep import GripperModel
from sensgrip.units import MM

GRID = np.linspace(0.0, 8 * MM, 401)
#: Newton assemblies of the warm benchmark sweep: touch (1: the event solve, whose Jacobian also
#: gives the new branch's tangent), coarse pass (2: one step and the final correction), fine pass
#: (2: one iteration and the final correction), lock (1).  Before: 8 (a second coarse iteration, a
#: re-assembly for the tangent after the touch).
WARM_ASSEMBLIES = 6


@pytest.fixture(scope="module")
def model():
    return GripperModel(load_design("nylon"))


def test_the_warm_benchmark_sweep_assembles_six_times(model, monkeypatch):
    disk = Disk(92 * MM)
    model.sweep(GRID, disk, f_max=4.0)  # warm: solver, as-built pose, free motion
    calls = []
    assemble = solver_module.Solver.assemble

    def counted(self, x, *args, **kwargs):
        calls.append(np.shape(x)[0])
        return assemble(self, x, *args, **kwargs)

    monkeypatch.setattr(solver_module.Solver, "assemble", counted)
    result = model.sweep(GRID, disk, f_max=4.0)
    assert [e.kind.value for e in result.events_of(finger="r")] == ["touch", "touch", "lock"]
    assert len(calls) <= WARM_ASSEMBLIES, calls


#: the new branch's tangent from the event solve's Jacobian against a fresh assembly at the event:
#: the two Jacobians differ by the event solve's last step (<= solver.CONTACT_REUSE_STEP = 1e-12
#: rad) and the fresh one's final correction (round-off), so tangents agree to ~1e-12 relative;
#: 1e-9 relative would still catch a row left unswitched (the tangent then differs at O(1))
SWITCH_RTOL = 1e-9


@pytest.mark.parametrize("d_mm", [88.0, 92.0, 94.0])
def test_the_tangent_after_a_touch_equals_a_fresh_assembly(model, d_mm):
    """Solver.switched_branch (the event solve's Jacobian, the touching contact's row switched)
    gives the tangent, drive stiffness and d gap / dX of Solver.refresh (assembled again)."""
    disk = Disk(d_mm * MM)
    solver = model.solver(disk)
    rows = model.sweep(GRID, disk, f_max=4.0)
    touch = rows.onsets("proximal")[0]
    k = int(np.searchsorted(GRID, touch))
    free = solver.with_open_contacts(model._free_motion[(True, GRID.tobytes())].rows)
    active = np.zeros(solver.nc, bool)
    located, new_active, _, _ = locate_event(solver, free.take(k - 1), free.take(k), active)
    j = int(np.flatnonzero(new_active != active)[0])
    event, ok, jac = solver.solve_event(located, active, j)  # from the event itself: converged at once
    assert ok and jac is not None
    event = dataclasses.replace(event, nu=np.where(new_active, event.nu[0], 0.0)[None])
    switched = solver.switched_branch(event, jac, active, new_active)
    fresh = solver.refresh(event, new_active)
    assert np.abs(switched.d_delta - event.d_delta).max() > 1.0  # (the event state has no tangent)
    for name in ("d_delta", "d_nu", "d_gap", "stiffness", "gap", "force"):
        a, b = getattr(switched, name), getattr(fresh, name)
        assert np.allclose(a, b, rtol=SWITCH_RTOL, atol=SWITCH_RTOL * np.abs(b).max()), name


@pytest.mark.parametrize("symmetric", [True, False])
def test_a_batch_of_one_active_set_assembles_as_row_by_row(model, symmetric):
    """Solver.assemble's shortcut for a batch whose rows share one active set (a zero-stride view,
    as every sweep batch): the set's Jacobian template, its contacts as slices where consecutive
    (one or two contacts) or index arrays (the two-finger model's proximal contacts, 0 and 2).
    Residual and Jacobian must equal those of the same set given row by row, exactly: both write
    the same numbers, the shortcut only where the other selects them."""
    disk = Disk(92 * MM)
    solver = model.solver(disk, symmetric)
    rows = model.sweep(GRID[:200], disk, symmetric=symmetric)
    eq = rows.body_rotation[120:140]  # past the proximal touch: one contact per finger closed
    x = rows.x[120:140]
    lam = np.zeros((x.size, solver.m))
    nu = np.full((x.size, solver.nc), 0.3)
    for closed in ([0], [0, 1], [1], []) if symmetric else ([0, 2], [0, 1], [1, 3], [0, 1, 2, 3]):
        active = np.zeros(solver.nc, bool)
        active[closed] = True
        uniform = np.broadcast_to(active, (x.size, solver.nc))
        res_a, jac_a, _ = solver.assemble(x, eq, lam, nu, uniform)
        res_b, jac_b, _ = solver.assemble(x, eq, lam, nu, uniform.copy())  # (strides: read row by row)
        assert np.array_equal(res_a, res_b) and np.array_equal(jac_a, jac_b), closed


#: linkage evaluations (solver.phasors: every evaluation of the loops or contact starts) of the warm
#: benchmark sweep: its six Newton assemblies and the coarse nodes' gaps after their final
#: correction.  Before: 9 (the free rows' contact starts again for every disk, the coarse nodes'
#: whole contact state, the lock's pose again for the locked statics)
WARM_EVALUATIONS = 7


def test_the_warm_benchmark_sweep_evaluates_the_linkage_seven_times(model, monkeypatch):
    disk = Disk(92 * MM)
    model.sweep(GRID, disk, f_max=4.0)  # warm
    calls = []
    phasors = solver_module.phasors

    def counted(delta):
        calls.append(np.shape(delta)[0])
        return phasors(delta)

    monkeypatch.setattr(solver_module, "phasors", counted)
    result = model.sweep(GRID, disk, f_max=4.0)
    assert [e.kind.value for e in result.events_of(finger="r")] == ["touch", "touch", "lock"]
    assert len(calls) <= WARM_EVALUATIONS, calls


#: the locked statics from the lock's event-solve Jacobian against a fresh evaluation of the pose:
#: the Jacobian was assembled before the event solve's last step (<= solver.CONTACT_REUSE_STEP =
#: 1e-12 rad), so its blocks lag by ~1e-12 relative and the (linear) statics by as much times the
#: conditioning of the 6 x 6 system; 1e-9 would still catch a wrong block (off at O(1))
LOCKED_RTOL = 1e-9


@pytest.mark.parametrize("d_mm, f_max", [(92.0, 4.0), (95.5, 8.0)])
def test_locked_statics_from_the_lock_jacobian_equal_a_fresh_evaluation(model, monkeypatch, d_mm, f_max):
    """The sweep hands the lock's event-solve Jacobian to locked_statics, which takes the frozen
    pose's loop and gap Jacobians from it (Solver.jacobians(kkt=...)): the same statics as
    evaluating the pose again, including the lift-off of 95.5 mm at 8 N."""
    from sensgrip.mechanics import locked as locked_module
    from sensgrip.mechanics import sweep as sweep_module
    seen = []
    statics = locked_module.locked_statics

    def capture(solver, eq, active, forces, kkt=None):
        seen.append((solver, eq, active, forces, kkt))
        return statics(solver, eq, active, forces, kkt=kkt)

    monkeypatch.setattr(sweep_module, "locked_statics", capture)
    model.sweep(GRID, Disk(d_mm * MM), f_max=f_max)
    (solver, eq, active, forces, kkt), = seen
    assert kkt is not None  # the lock's event solve kept its Jacobian
    for a, b in zip(solver.jacobians(eq.x, eq.delta, kkt), solver.jacobians(eq.x, eq.delta)):
        assert np.allclose(a, b, rtol=LOCKED_RTOL, atol=LOCKED_RTOL * np.abs(b).max())
    kept, fresh = statics(solver, eq, active, forces, kkt=kkt), statics(solver, eq, active, forces)
    assert [e.kind for e in kept.events] == [e.kind for e in fresh.events]
    assert np.allclose(kept.forces, fresh.forces, rtol=LOCKED_RTOL)
    for name in ("nu", "lam"):
        a, b = getattr(kept, name), getattr(fresh, name)
        assert np.allclose(a, b, rtol=LOCKED_RTOL, atol=LOCKED_RTOL * np.abs(b).max()), name


def test_the_free_rows_with_their_kept_contact_starts_equal_a_fresh_evaluation(model):
    """The model keeps the contact starts of its free motion (FreeMotion.starts, no object in
    them); the free rows' contacts to a disk from them are those evaluated from the rotations,
    bit for bit (the same operations on the same numbers)."""
    disk = Disk(92 * MM)
    model.sweep(GRID, disk, f_max=4.0)
    solver = model.solver(disk)
    motion = model._free_motion[(True, GRID.tobytes())]
    assert motion.starts is not None
    kept = solver.with_open_contacts(motion.rows, until_gap=-1e-12, starts=motion.starts)
    fresh = solver.with_open_contacts(motion.rows, until_gap=-1e-12)
    for name in ("gap", "d_gap", "contact_point", "delta"):
        assert np.array_equal(getattr(kept, name), getattr(fresh, name)), name


#: a coarse node's d gap / dX from the gradients of its last assembly, before its final correction
#: (<= 1e-3 rad, continuation.NODE_STOP_RIGID): they lag by about that times the gap's curvature
#: over its gradient (~1 per rad), so ~1e-3 relative; 1e-2 still catches a sign or a wrong contact
NODE_D_GAP_RTOL = 1e-2


@pytest.mark.parametrize("d_mm", [88.0, 92.0, 94.0])
def test_coarse_nodes_have_the_gaps_of_their_pose(model, monkeypatch, d_mm):
    """Coarse nodes (Solver.solve(nodes=True)) evaluate only their gaps after the final correction:
    exactly those of a full evaluation (they decide whether a node is past an event), while d gap
    / dX, only a start for an event solve, comes from the last assembly's gradients."""
    from sensgrip.mechanics import continuation
    seen = []
    solve_nodes = continuation._solve_nodes

    def capture(solver, cur, xs, active, stop):
        out = solve_nodes(solver, cur, xs, active, stop)
        seen.append((solver, out))
        return out

    monkeypatch.setattr(continuation, "_solve_nodes", capture)
    model.sweep(GRID, Disk(d_mm * MM), f_max=4.0)
    assert seen
    for solver, nodes in seen:
        cs, d_gap = solver._contacts_of(nodes.x, nodes.delta, nodes.d_delta)
        assert np.array_equal(nodes.gap, cs.gap)
        assert np.allclose(nodes.d_gap, d_gap, rtol=NODE_D_GAP_RTOL, atol=NODE_D_GAP_RTOL * np.abs(d_gap).max())


def test_the_violation_rule_is_the_gap_and_force_bounds():
    """events.violations (one comparison against each contact's bound) flags a row exactly where an
    open contact's gap is below -GAP_TOL or a closed one's force below -FORCE_TOL: checked on the
    bounds themselves, one ulp either side, and NaN (which flags nothing, as before)."""
    from types import SimpleNamespace

    from sensgrip.mechanics.events import FORCE_TOL, GAP_TOL, violations
    edge = lambda b: [b, np.nextafter(b, -1.0), np.nextafter(b, 1.0), 0.0, np.nan, -1.0, 1.0]
    gaps, forces = edge(-GAP_TOL), edge(-FORCE_TOL)
    grid = np.array([(g, f) for g in gaps for f in forces])
    eq = SimpleNamespace(x=np.zeros(grid.shape[0]), gap=grid, nu=grid[:, ::-1].copy())
    solver = SimpleNamespace(n_multipliers=2)
    for active in ([False, False], [True, False], [False, True], [True, True]):
        active = np.array(active)
        want = ((~active & (eq.gap < -GAP_TOL)) | (active & (eq.nu < -FORCE_TOL))).any(axis=1)
        assert np.array_equal(violations(solver, eq, active), want), active


def test_the_fine_pass_guess_is_exact_on_a_cubic_path():
    """continuation._hermite_guess: a path whose rotations are a cubic in X on each node interval
    (values and tangents from the cubic) and whose multipliers are linear is reproduced at every X,
    to round-off (1e-13 rad on rotations of ~1 rad, 1e-12 N on forces of ~10 N)."""
    from sensgrip.mechanics import continuation
    from sensgrip.mechanics.solver import Equilibrium
    rng = np.random.default_rng(3)
    xn = np.sort(rng.uniform(0.0, 8 * MM, 7))
    coef = rng.standard_normal((4, 3)) * np.array([[1.0], [1e2], [1e4], [1e6]])  # delta = sum c_p x^p
    delta = lambda x: sum(coef[p] * x[:, None] ** p for p in range(4))
    d_delta = lambda x: sum(p * coef[p] * x[:, None] ** (p - 1) for p in range(1, 4))
    lam_c, nu_c = rng.standard_normal((2, 4)), rng.standard_normal((2, 2))
    lam = lambda x: lam_c[0] + x[:, None] * 1e3 * lam_c[1]
    nu = lambda x: nu_c[0] + x[:, None] * 1e3 * nu_c[1]
    n = xn.size
    nodes = Equilibrium(xn, delta(xn), lam(xn), nu(xn), np.zeros(n), np.zeros(n), d_delta(xn), np.zeros((n, 2)),
                        np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2, 2)), 0)
    xs = np.sort(rng.uniform(xn[0], xn[-1], 50))
    d0, lam0, nu0 = continuation._hermite_guess(nodes, xs)
    assert np.abs(d0 - delta(xs)).max() < 1e-13
    assert np.abs(lam0 - lam(xs)).max() < 1e-12 and np.abs(nu0 - nu(xs)).max() < 1e-12
