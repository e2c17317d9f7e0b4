"""A lift-off in the locked grasp whose remaining contact blocks the slider by itself."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.design import load_design
from sensgrip.estimation.contact_forces import contact_force_table
from sensgrip.mechanics import Disk, EventKind, GripperModel
from sensgrip.units import MM


@pytest.fixture(scope="module")
def model() -> GripperModel:
    return GripperModel(load_design("nylon"))


@pytest.mark.parametrize("diameter_mm", [95.5, 96.0, 96.4])
def test_a_geometric_lock_after_the_lift_off_ends_the_rows_there(model: GripperModel, diameter_mm: float) -> None:
    """On 95.5-96.5 mm the proximal phalanx lifts off the locked grasp near 7-8 N and the distal phalanx alone
    leaves the slider no position beyond (drive stiffness ~1e16 N/m): the sweep used to raise there, losing
    every row.  It now ends at the lift-off, whose row is the last, with every locked row kept: the same rows
    as a sweep whose f_max stops just short of the lift-off (exact: the same statics on the same grid)."""
    grid = np.linspace(0.0, 10.0 * MM, 401)
    result = model.sweep(grid, Disk(diameter_mm * MM), f_max=10.0)
    lift = [e for e in result.events if e.kind == EventKind.LIFT_OFF]
    assert lift and lift[0].contact == "proximal"
    assert result.force_controlled[-1] and result.x[-1] == pytest.approx(lift[0].x, abs=0)
    assert result.force[-1] == pytest.approx(lift[0].force, rel=1e-9)
    assert np.all(np.diff(result.force[result.force_controlled]) > 0)  # the locked rows, rising to the lift-off
    short = model.sweep(grid, Disk(diameter_mm * MM), f_max=0.999 * lift[0].force)
    locked = result.force_controlled
    np.testing.assert_array_equal(result.x[~locked], short.x[~short.force_controlled])
    np.testing.assert_array_equal(result.force[~locked], short.force[~short.force_controlled])


@pytest.mark.parametrize("diameter_mm", [95.5, 96.2, 96.4])
def test_the_contact_force_table_of_a_large_disk(model: GripperModel, diameter_mm: float) -> None:
    """The estimator's table of such a disk (analyze gave "no contact forces" on 95.5-96.5 mm): it locks, and
    its locked law is the sweep's own (the gains from two locked rows of an independent sweep, 1e-9: the same
    affine statics)."""
    table = contact_force_table(model, diameter_mm * MM)
    assert table.locks and table.x[-1] == pytest.approx(table.x_lock, abs=1e-12)
    own = model.sweep(np.linspace(0.0, 10.0 * MM, 263), Disk(diameter_mm * MM), f_max=2.0)
    rows = np.flatnonzero(own.force_controlled)
    a, b = rows[0], rows[-1]
    gain = (own.contact_force[b, 0] - own.contact_force[a, 0]) / (own.force[b] - own.force[a])
    assert gain == pytest.approx([table.gain_proximal, table.gain_distal], rel=1e-9)
