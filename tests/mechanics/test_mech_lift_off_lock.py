"""A lift-off in the locked grasp whose remaining contact blocks the slider by itself."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.design import load_design
from sensgrip.estimation.contact_forces import contact_force_table
from sensgrip.mechanics import Disk, EventKind, GripperModel, Pose
from sensgrip.units import MM


@pytest.fixture(scope="module")
def model() -> GripperModel:
    return GripperModel(load_design("nylon"))


# 95.5 mm on six more grids (found by the sweep helper of stop 25): the rows after the lift-off ran on to the
# end of the stroke, on another solution.  Near the block the force rises as 1/(X_block - X) (27 N at
# 2.518 mm, 47 N at 2.532 mm: the block near 2.55 mm), and a grid row there landed on a solution 0.07 rad
# away whose force then falls (66 N, then 4 N at 10 mm), within the branch tolerance of a tangent
# prediction that reached towards it (continuation.CORRECTOR_SLACK)
@pytest.mark.parametrize(("diameter_mm", "steps"), [(d, n) for d in (95.5, 96.0, 96.2, 96.4) for n in (401, 402, 801)]
                         + [(95.5, n) for n in (399, 400, 403, 450, 700, 1001)])
def test_a_pose_that_cannot_be_followed_after_the_lift_off_ends_the_rows(model: GripperModel, diameter_mm: float,
                                                                         steps: int) -> None:
    """On 95.5-96.5 mm the proximal phalanx lifts off the locked grasp at 7-8 N, and the distal phalanx alone
    blocks the slider within ~0.15 mm (drive stiffness ~1e16 N/m there); on some grids the solver instead fails
    to locate an event in that span.  Either used to raise and lose every row.  The rows now end at the last
    equilibrium solved: every locked row is kept, the rows before the lock are exactly those of a sweep whose
    f_max stops short of the lift-off, and any row after the lift-off is an X-controlled row of the distal-only
    pose, within 0.2 mm of the lock (the block lies 0.11-0.15 mm beyond it)."""
    grid = np.linspace(0.0, 10.0 * MM, steps)
    result = model.sweep(grid, Disk(diameter_mm * MM), f_max=10.0)
    lift = [e for e in result.events if e.kind == EventKind.LIFT_OFF]
    assert lift and lift[0].contact == "proximal"
    locked = result.force_controlled
    assert np.all(np.diff(result.force[locked]) > 0)  # the locked rows, rising to the lift-off
    assert result.force[locked][-1] == pytest.approx(lift[0].force, rel=1e-9)
    after = np.arange(result.n) > np.flatnonzero(locked)[-1]
    assert np.all(result.pose[after] == Pose.DISTAL_ONLY) and np.all(np.diff(result.x[after]) > 0)
    # the block lies 0.11-0.15 mm beyond the lift-off (95.5 mm: lift-off 2.390 mm, blocked at 2.541 mm)
    assert np.all(result.x[after] < lift[0].x + 0.2 * MM)
    short = model.sweep(grid, Disk(diameter_mm * MM), f_max=0.999 * lift[0].force)
    before = ~locked & ~after
    np.testing.assert_array_equal(result.x[before], short.x[~short.force_controlled])  # exact: the same solves
    np.testing.assert_array_equal(result.force[before], short.force[~short.force_controlled])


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
