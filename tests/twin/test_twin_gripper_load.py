"""The gripper load table: the kinetostatic sweep on a grid, linear in between, rigid objects refused."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import InputError, StrokeError
from sensgrip.mechanics.contact import Disk
from sensgrip.mechanics.sweep import GripperModel
from sensgrip.twin.gripper_load import tabulate_gripper_load
from sensgrip.units import MM

NYLON = load_design("nylon")


@pytest.fixture(scope="module")
def table():
    return tabulate_gripper_load(NYLON, Disk(92 * MM, stiffness=3e4), x_min=-2 * MM, x_max=8 * MM, step=20e-6)


def test_rigid_disk_is_refused() -> None:
    with pytest.raises(InputError, match=r"is rigid; the twin integrates the load in time"):
        tabulate_gripper_load(NYLON, Disk(92 * MM))


def test_table_is_the_sweep_on_its_grid(table) -> None:
    """The table holds exactly what GripperModel.sweep returns at its grid points."""
    sweep = GripperModel(NYLON).sweep(table.x[::50], Disk(92 * MM, stiffness=3e4))
    np.testing.assert_allclose(table.force[::50], sweep.force, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(table.contact_force[::50], sweep.contact_force, rtol=1e-9, atol=1e-9)


def test_locate_is_linear_between_grid_points(table) -> None:
    j = 123
    x = table.x[j] + 0.25 * table.step
    f, k = table.locate(float(x))
    assert k == pytest.approx((table.force[j + 1] - table.force[j]) / table.step, rel=1e-12)
    assert f == pytest.approx(0.75 * table.force[j] + 0.25 * table.force[j + 1], rel=1e-12)


def test_contact_order_and_pose(table) -> None:
    """Proximal before distal; pose codes 0 -> 1 -> 2 in that order along X up to the thesis's
    full-scale 4 N (III.B; the stage has ~3.7 N left for the gripper at X = 5.6 mm, 1.45 A).
    Pressed deeper into the compliant disk (5.9 N), the refitted preset's proximal phalanx unloads
    and lifts off (pose 3, distal only; docs/linkage-fit.md)."""
    assert table.x_min < table.onset_proximal < table.onset_distal < table.x_max
    reach = table.force <= 4.0
    assert np.all(np.diff(table.pose[reach]) >= 0)
    assert table.pose[0] == 0 and table.pose[reach][-1] == 2


def test_outside_the_table_is_a_stroke_error(table) -> None:
    with pytest.raises(StrokeError, match=r"outside the tabulated load"):
        table.locate(9 * MM)
    with pytest.raises(StrokeError, match=r"X = -3 mm"):
        table.evaluate(np.array([0.0, -3 * MM]))


def test_free_gripper_has_no_contact() -> None:
    free = tabulate_gripper_load(NYLON, None, x_min=0.0, x_max=2 * MM, step=0.1 * MM)
    assert np.all(free.pose == 0) and np.all(free.contact_force == 0)
    assert free.onset_proximal == np.inf


def test_oversized_disk_is_an_object_size_error() -> None:
    """A disk the open gripper already overlaps is refused with the graspable range, not with a
    linkage-toggle message from continuing into it."""
    from sensgrip.errors import ObjectSizeError

    with pytest.raises(ObjectSizeError, match=r"too large for design 'nylon'.* must be [\d.]+ to [\d.]+ mm"):
        tabulate_gripper_load(NYLON, Disk(150 * MM, stiffness=3e4))


def test_table_ends_where_the_linkage_folds_beyond_the_rigs_reach() -> None:
    """94 mm, 3e4 N/m, the twin's fingers: pressed on past the lock, the refitted linkage folds
    (X = 4.77 mm at ~27 N); the table then ends at the rigid lock + FORCE_REACH / k_disk, where the
    force is already beyond what the rig can push (7.2 N: 1.45 A x ~5 N/A), and is the model's sweep."""
    from sensgrip.twin.gripper_load import FORCE_REACH
    from sensgrip.twin.imperfections import Imperfections
    from sensgrip.twin.simulate import prepare_fingers

    fingers = prepare_fingers(NYLON, Imperfections())
    disk = Disk(94 * MM, stiffness=3e4)
    load = tabulate_gripper_load(fingers.right, disk, left=fingers.left)
    lock = GripperModel(fingers.right, left=fingers.left).sweep(np.linspace(0, 8 * MM, 161), Disk(94 * MM),
                                                                 symmetric=False)
    # the table finds the lock on its own 10 um grid, this sweep on a 50 um one: equal to one step here
    assert load.x_max == pytest.approx(float(np.max(lock.x)) + FORCE_REACH / 3e4, abs=0.05 * MM)
    assert load.x_max < NYLON.slider.stroke and load.force[-1] > 7.2
    assert load.x_min == -NYLON.slider.stroke  # the open side is whole
