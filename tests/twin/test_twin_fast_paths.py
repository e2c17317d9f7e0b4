"""The twin's speed-ups: the fingers cache and the table lookup change no result, the coarse
pass's Newton cap changes the load table at round-off only.

The before/after check of whole logs (three grasps, calibration, repeatability, a softer disk,
every channel) is benchmarks/twin_log_identity.py; these tests hold the contracts that make it
bitwise: a cached finger pair is the one a fresh preparation gives, and the fast lookup is the
numpy formula it replaced, to the last bit.
"""

from __future__ import annotations

import dataclasses
import importlib

import numpy as np
import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.design.loader import load_design
from sensgrip.errors import StrokeError
from sensgrip.experiments import Grasp, run
from sensgrip.mechanics.contact import Disk
from sensgrip.twin.gripper_load import tabulate_gripper_load
from sensgrip.twin.imperfections import Imperfections
from sensgrip.units import MM

# the package re-exports the function simulate under the module's name: fetch the module itself
simulate_module = importlib.import_module("sensgrip.twin.simulate")
NYLON = load_design("nylon")


def test_cached_fingers_are_those_a_fresh_preparation_gives() -> None:
    """Equal design and imperfections (new objects) hit the cache; the hit equals a preparation
    with the cache emptied, and other imperfections get their own fingers."""
    first = simulate_module.prepare_fingers(load_design("nylon"), Imperfections())
    again = simulate_module.prepare_fingers(load_design("nylon"), Imperfections())
    assert again is first  # a hit: no sweep solved again
    saved = list(simulate_module._fingers_cache)
    simulate_module._fingers_cache.clear()
    try:
        fresh = simulate_module.prepare_fingers(load_design("nylon"), Imperfections())
    finally:
        simulate_module._fingers_cache[:] = saved
    assert fresh is not first
    assert fresh == first  # bitwise: the rotation angle and every design number
    other = simulate_module.prepare_fingers(NYLON, Imperfections(finger_onset_spread=0.5 * MM))
    assert other.left_rotation != first.left_rotation


def test_fingers_cache_is_bounded() -> None:
    for k in range(simulate_module.FINGERS_CACHE_SIZE + 3):
        simulate_module.prepare_fingers(NYLON, Imperfections(finger_onset_spread=0.0, hinge_stiffness_scale=1.0 + k / 100))
    assert len(simulate_module._fingers_cache) == simulate_module.FINGERS_CACHE_SIZE


def test_log_with_cached_fingers_equals_the_log_without() -> None:
    """A fresh backend on a prepared design writes the same log, bit for bit, as one that has to
    prepare the fingers itself (every channel, ground truth included)."""
    grasp = Grasp(diameter=92 * MM, periods=0.1)
    warm = run(grasp, TwinBackend(), seed=5)
    saved = list(simulate_module._fingers_cache)
    simulate_module._fingers_cache.clear()
    try:
        cold = run(grasp, TwinBackend(), seed=5)
    finally:
        simulate_module._fingers_cache[:] = saved
    for name in warm.measured_names:
        assert np.array_equal(warm.channel(name), cold.channel(name)), name
    for name in warm.ground_truth_names:
        assert np.array_equal(warm.ground_truth(name), cold.ground_truth(name)), name


@pytest.fixture(scope="module")
def table():
    return tabulate_gripper_load(NYLON, Disk(92 * MM, stiffness=3e4), x_min=-2 * MM, x_max=8 * MM, step=20e-6)


def test_locate_is_the_array_formula_to_the_last_bit(table) -> None:
    """locate() on lists returns exactly the doubles of the numpy expression it replaced
    (seeded random positions, the grid points and both ends)."""
    rng = np.random.default_rng(11)
    xs = np.concatenate([rng.uniform(table.x_min, table.x_max, 500), table.x[::37], [table.x_min, table.x_max]])
    for x in xs.tolist():
        j = min(int((x - table.x_min) / table.step), table.slope.size - 1)
        k = float(table.slope[j])
        expected = (float(table.force[j]) + k * (x - float(table.x[j])), k)
        assert table.locate(x) == expected


@pytest.mark.parametrize("x", [-2.0001 * MM, 8.0001 * MM, float("nan")])
def test_locate_outside_the_table_raises(table, x: float) -> None:
    with pytest.raises(StrokeError, match=r"outside the tabulated load"):
        table.locate(x)


def test_replace_keeps_the_lookup_in_step(table) -> None:
    """A table rebuilt with dataclasses.replace recomputes its lists from the new arrays."""
    shifted = dataclasses.replace(table, force=table.force + 1.0)
    assert shifted.locate(float(table.x[10]))[0] == float(table.force[10]) + 1.0


def test_coarse_node_cap_changes_the_load_table_at_round_off_only(monkeypatch) -> None:
    """The twin's 92 mm table (seed 3's disk, the default fingers) with the coarse pass capped at
    NODE_MAX_ITER Newton iterations and with the old 40: its coarse passes deep in the contact
    hold nodes that never converge, so the cap changes which nodes are reached by continuation.
    Rows agree to round-off: 1e-11 N on forces up to 20 N (1e-12 relative; measured 6e-13 N)
    and 1e-5 N/m on drive stiffnesses up to ~3e4 N/m (measured 1e-7 N/m), pose codes equal."""
    continuation = importlib.import_module("sensgrip.mechanics.continuation")
    assert continuation.NODE_MAX_ITER < 40  # else this test compares a table with itself
    backend = TwinBackend()
    fingers = backend.fingers
    disk = simulate_module.twin_disk(Grasp(diameter=92 * MM).profile(), backend.config, 3)
    capped = tabulate_gripper_load(fingers.right, disk, left=fingers.left)
    monkeypatch.setattr(continuation, "NODE_MAX_ITER", 40)
    full = tabulate_gripper_load(fingers.right, disk, left=fingers.left)
    assert np.array_equal(capped.x, full.x) and np.array_equal(capped.pose, full.pose)
    np.testing.assert_allclose(capped.force, full.force, rtol=0, atol=1e-11)
    np.testing.assert_allclose(capped.contact_force, full.contact_force, rtol=0, atol=1e-11)
    np.testing.assert_allclose(capped.stiffness, full.stiffness, rtol=0, atol=1e-5)
