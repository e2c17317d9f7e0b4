"""A model lock in the stroke's last grid steps still gives the locked statics (lab walkthrough: one 88 mm
grasp in four lost its contact forces, "the locked grasp ... lifts off at once", while in half contact
throughout: the 88 mm disk locks 50-130 um before the nylon stroke's end, and the diameter's +-0.05 mm
neighbour tables, which the sigma reads, left one or two locked rows on the 25 um grid)."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.design import load_design
from sensgrip.estimation.contact_forces import contact_force_table
from sensgrip.mechanics import GripperModel
from sensgrip.units import MM


@pytest.fixture(scope="module")
def nylon():
    return GripperModel(load_design("nylon"))


def test_tables_near_the_stroke_end_lock_and_vary_smoothly(nylon):
    """87.90-88.10 mm in 10 um steps: every table has its lock inside the stroke and its locked statics;
    the lock's proximal force and gain change by little between neighbours (the statics are smooth in d:
    a table read off too few rows would jump)."""
    diameters = np.arange(87.90, 88.101, 0.01) * MM
    tables = [contact_force_table(nylon, float(d)) for d in diameters]
    assert all(t.locks for t in tables)
    assert all(t.x_lock < nylon.design.slider.stroke for t in tables)
    lock_p = np.array([t.lock_proximal for t in tables])
    gain_d = np.array([t.gain_distal for t in tables])
    assert np.all(np.isfinite(lock_p)) and np.all(np.isfinite(gain_d))
    # 10 um of diameter moves them by 0.05 % (proximal) and 0.08 % (distal gain) of their size here: a table
    # read off too few rows would jump by more than the 1 % allowed
    assert np.max(np.abs(np.diff(lock_p))) < 0.01 * np.max(np.abs(lock_p))
    assert np.max(np.abs(np.diff(gain_d))) < 0.01 * np.max(np.abs(gain_d))
