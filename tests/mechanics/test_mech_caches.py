"""What a compiled model keeps between sweeps (issue 8 §2, speed) changes no answer.

A model keeps the as-built pose of each solver, the object check of each disk, and the free
closing motion of the last few grids (:func:`sensgrip.mechanics.sweep.free_motion`): a sweep on
a rigid disk takes its rows up to the first touch from that motion.  The answers must be those
of the sweep that follows the branch itself, to round-off, and a repeated sweep must repeat its
answer exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.mechanics import sweep as sweep_module
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.sweep import FREE_MOTION_GRIDS, GripperModel
from sensgrip.units import MM

GRID = np.linspace(0.0, 8 * MM, 401)
#: the two paths converge each row to round-off from different Newton starts (other batch
#: boundaries): ~1e-14 relative measured (benchmarks/mechanics_reproduction.py); 1e-11 leaves room
RTOL = 1e-11


@pytest.fixture(scope="module")
def design():
    return load_design("nylon")


def _close(a, b, scale: float) -> None:
    assert np.allclose(a, b, rtol=RTOL, atol=RTOL * scale)


@pytest.mark.parametrize("d_mm", [90.0, 92.0, 94.0])
def test_rows_from_the_free_motion_equal_the_branch_solve(design, monkeypatch, d_mm):
    disk = Disk(d_mm * MM)
    cached = GripperModel(design).sweep(GRID, disk, f_max=4.0)
    monkeypatch.setattr(sweep_module, "free_motion", lambda model, solver, x: None)
    direct = GripperModel(design).sweep(GRID, disk, f_max=4.0)
    assert cached.x.shape == direct.x.shape
    assert [(e.kind, e.contact, e.finger) for e in cached.events] == [(e.kind, e.contact, e.finger) for e in direct.events]
    _close([e.x for e in cached.events], [e.x for e in direct.events], 1e-2)
    _close(cached.force, direct.force, np.abs(direct.force).max())
    finite = np.isfinite(direct.stiffness)
    assert np.array_equal(finite, np.isfinite(cached.stiffness))
    _close(cached.stiffness[finite], direct.stiffness[finite], np.abs(direct.stiffness[finite]).max())
    _close(cached.body_rotation, direct.body_rotation, 1.0)
    _close(cached.contact_force, direct.contact_force, np.abs(direct.contact_force).max())
    assert np.array_equal(cached.pose, direct.pose)


def test_a_repeated_sweep_repeats_its_answer_exactly(design):
    """The second sweep reads every cache the first one filled; same numbers, bit for bit."""
    model = GripperModel(design)
    disk = Disk(92 * MM)
    first = model.sweep(GRID, disk, f_max=4.0)
    again = model.sweep(GRID, disk, f_max=4.0)
    for name in ("x", "force", "stiffness", "body_rotation", "contact_force", "points"):
        assert np.array_equal(getattr(first, name), getattr(again, name)), name
    assert first.events == again.events


def test_free_sweep_from_the_cache_equals_the_branch_solve(design, monkeypatch):
    cached = GripperModel(design).sweep(GRID)
    monkeypatch.setattr(sweep_module, "free_motion", lambda model, solver, x: None)
    direct = GripperModel(design).sweep(GRID)
    _close(cached.force, direct.force, np.abs(direct.force).max())
    _close(cached.stiffness, direct.stiffness, np.abs(direct.stiffness).max())


def test_the_free_motion_cache_is_bounded(design):
    model = GripperModel(design)
    for k in range(FREE_MOTION_GRIDS + 3):
        model.sweep(GRID * (1 - 1e-3 * k), Disk(92 * MM))
    assert len(model._free_motion) == FREE_MOTION_GRIDS


def test_the_kept_as_built_pose_cannot_be_written(design):
    """Nothing may write into the cached start of every sweep: its arrays are read-only."""
    model = GripperModel(design)
    rest = model.solver(Disk(92 * MM)).at_rest()
    with pytest.raises(ValueError, match="read-only"):
        rest.delta[0, 0] = 1.0


def test_a_long_grid_solves_only_its_first_branch(design, monkeypatch):
    """Beyond FREE_MOTION_MAX_ROWS the whole grid's free motion is not solved (nor kept)
    before the first touch is known; the answer is the same."""
    disk = Disk(92 * MM)
    short = GripperModel(design).sweep(GRID, disk, f_max=4.0)
    monkeypatch.setattr(sweep_module, "FREE_MOTION_MAX_ROWS", GRID.size - 1)
    model = GripperModel(design)
    long = model.sweep(GRID, disk, f_max=4.0)
    assert model._free_motion == {}
    _close(long.force, short.force, np.abs(short.force).max())


# -- the contact state a batch keeps from its last assembly ------------------------------------
#: gaps after a step of rotations s: first order in s, so the moved gaps miss the fresh ones by
#: ~0.5 |d2 gap| s^2 (|d2 gap| ~ 0.1 m/rad^2 on a 5 cm finger): below 1e-16 m at s = 1e-8 rad,
#: where a missing or wrongly signed first-order term would be off by |grad| s ~ 1e-10 m
MOVED_GAP_ATOL = 1e-15
#: a row's gaps and closest points against a fresh evaluation from its rotations: the kept state
#: lags by at most solver.CONTACT_REUSE_STEP (1e-12 rad) times a lever of < 0.1 m (the closest
#: point) and its square (the gap); the gaps of a compliant disk also carry the solve's round-off
ROW_POINT_ATOL = 1e-13
ROW_GAP_ATOL = 1e-15


def _fresh_contacts(mech, disk, delta, x):
    from sensgrip.mechanics.linkage import evaluate
    from sensgrip.mechanics.solver import contact_state
    cos, sin = np.cos(delta), np.sin(delta)
    pts, prx, pry = evaluate(mech.contact_starts, cos, sin, x, mech.slider_direction)
    return contact_state(mech, disk, cos, sin, pts, prx, pry, need_hess=False)


def test_moved_contacts_are_the_contacts_after_the_step(design):
    """solver._moved_contacts: the kept gaps moved by grad . step equal the gaps evaluated at the
    stepped rotations (to second order in the step)."""
    from sensgrip.mechanics import solver as solver_module
    model = GripperModel(design)
    disk = Disk(92 * MM)
    rows = model.sweep(GRID, disk, f_max=4.0)
    solver = model.solver(disk)
    moving = ~rows.force_controlled
    delta, x = rows.body_rotation[moving], rows.x[moving]
    step = 1e-8 * np.random.default_rng(0).standard_normal(delta.shape)
    kept = _fresh_contacts(solver.mech, disk, delta, x)
    moved = solver_module._moved_contacts(kept, step)
    fresh = _fresh_contacts(solver.mech, disk, delta + step, x)
    assert np.abs(moved.gap - fresh.gap).max() < MOVED_GAP_ATOL
    assert np.abs(kept.gap - fresh.gap).max() > 100 * MOVED_GAP_ATOL  # the step does move the gaps


@pytest.mark.parametrize("disk", [Disk(92 * MM), Disk(94 * MM), Disk(94 * MM, stiffness=3e3)],
                         ids=["rigid-92", "rigid-94", "compliant-94"])
def test_every_row_has_the_contacts_of_its_pose(design, disk):
    """Rows whose contacts come from the last assembly of their batch (or of an event solve) hold
    the gaps and closest points of their own rotations, locked rows those of the lock's pose."""
    model = GripperModel(design)
    rows = model.sweep(GRID, disk, f_max=4.0 if disk.rigid else None)
    mech = model.solver(disk).mech
    fresh = _fresh_contacts(mech, disk, rows.body_rotation, rows.x)
    assert np.abs(rows.segment_gap[:, 0] - fresh.gap).max() < ROW_GAP_ATOL
    assert np.abs(rows.segment_point[:, 0] - fresh.point).max() < ROW_POINT_ATOL
