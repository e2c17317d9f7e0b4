"""Contact laws are classes behind one protocol; a new force law runs without solver changes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import InputError, SolverError
from sensgrip.mechanics.contact import ContactLaw, Disk, PenaltyContact, RigidContact, penalty_force
from sensgrip.mechanics.sweep import GripperModel

MM = 1e-3


@dataclass(frozen=True, slots=True)
class HertzLikeLaw:
    """F = c (-g)^(3/2) for g < 0: a C1 force law written only against the protocol."""

    c: float
    unilateral: ClassVar[bool] = False

    def normal_force(self, gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pen = np.maximum(-np.asarray(gap, dtype=float), 0.0)
        return self.c * pen**1.5, -1.5 * self.c * np.sqrt(pen)

    def describe(self) -> str:
        return f"Hertz-like c = {self.c:g} N/m^1.5"


def test_shipped_laws_implement_the_protocol():
    assert isinstance(RigidContact(), ContactLaw) and isinstance(PenaltyContact(1e5), ContactLaw)
    assert RigidContact.unilateral and not PenaltyContact.unilateral
    assert Disk(0.09).law == RigidContact() and Disk(0.09, stiffness=1e5).law == PenaltyContact(1e5)


def test_penalty_law_is_eq21_with_its_slope():
    """PenaltyContact is eq 21 of the penetration -g; its slope is dF/dg by central differences
    (h = 1e-9 m against the 1 um transition: truncation ~1e-6 relative inside it; rtol 1e-5)."""
    law = PenaltyContact(2e5, transition=1e-6)
    gap = np.array([1e-6, -0.3e-6, -0.7e-6, -2e-6, -10e-6])
    force, slope = law.normal_force(gap)
    np.testing.assert_array_equal(force, penalty_force(-gap, 2e5, 1e-6)[0])
    h = 1e-9
    fd = (law.normal_force(gap + h)[0] - law.normal_force(gap - h)[0]) / (2 * h)
    np.testing.assert_allclose(slope, fd, rtol=1e-5, atol=1e-6)
    assert force[0] == 0.0 and np.all(np.diff(force) > 0)  # open: no force; then growing with penetration


def test_rigid_law_has_no_force_function():
    with pytest.raises(SolverError, match="Lagrange multiplier"):
        RigidContact().normal_force(np.zeros(2))


def test_a_new_force_law_runs_through_the_sweep():
    """A law class alone (no solver edit) gives a finite, consistent sweep: the contact forces
    equal the law at the swept gaps (1e-12 N: the same function evaluated), the phalanx that
    penetrates carries force, and the drive stiffness is dF/dX by central differences
    (1e-5 relative: h = 1 um away from the onset, where the law is smooth)."""
    model = GripperModel(load_design("nylon"))
    disk = Disk(92 * MM, law=HertzLikeLaw(5e7))
    assert not disk.rigid and "Hertz-like" in disk.describe()
    h = 1e-6
    at = np.array([4.0, 5.0]) * MM
    x = np.sort(np.concatenate([np.linspace(0, 3 * MM, 31), at - h, at, at + h]))
    r = model.sweep(x, disk)
    assert np.all(np.isfinite(r.force)) and r.events == ()
    law_force, _ = disk.law.normal_force(r.segment_gap)
    np.testing.assert_allclose(r.segment_force, law_force, rtol=0, atol=1e-12)
    i = np.searchsorted(r.x, at)
    assert np.all(r.contact_force[i, 0, 0] > 0)
    np.testing.assert_allclose(r.stiffness[i], (r.force[i + 1] - r.force[i - 1]) / (2 * h), rtol=1e-5)


def test_disk_rejects_two_laws_or_a_non_law():
    with pytest.raises(InputError, match="either a contact law or an eq 21 stiffness"):
        Disk(0.09, stiffness=1e5, law=RigidContact())
    with pytest.raises(InputError, match="law must implement"):
        Disk(0.09, law="rigid")  # type: ignore[arg-type]
