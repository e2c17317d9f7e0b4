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
    free = solver.with_open_contacts(model._free_motion[(True, GRID.tobytes())])
    active = np.zeros(solver.nc, bool)
    located, new_active, _ = locate_event(solver, free.take(k - 1), free.take(k), active)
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
