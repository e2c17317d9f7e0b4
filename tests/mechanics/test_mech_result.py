"""Contracts of the typed sweep result: validated shapes, read-only arrays, enums that compare
equal to the strings earlier code used, labelled contact axes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.design.model import PhalanxRole
from sensgrip.errors import InputError
from sensgrip.mechanics.contact import Disk, Pose
from sensgrip.mechanics.result import ALL_CONTACTS, ContactEvent, EventKind, SweepResult
from sensgrip.mechanics.sweep import GripperModel

MM = 1e-3


@pytest.fixture(scope="module")
def result() -> SweepResult:
    return GripperModel(load_design("nylon")).sweep(np.linspace(0, 8 * MM, 81), Disk(92 * MM), f_max=4.0)


def test_event_kinds_and_roles_compare_as_strings(result):
    """Callers written against the string API keep working: kind and contact equal their strings."""
    kinds = [(e.kind, e.contact) for e in result.events if e.finger == "r"]
    assert kinds == [("touch", "proximal"), ("touch", "distal"), ("lock", "all")]
    assert [type(k) for k, _ in kinds] == [EventKind] * 3
    assert isinstance(kinds[0][1], PhalanxRole)
    assert result.onsets("proximal") == result.onsets(PhalanxRole.PROXIMAL)
    assert len(result.onsets("proximal")) == 1


def test_per_phalanx_arrays_are_the_labelled_segments(result):
    """On nylon (one segment per phalanx) the phalanx axis equals the contact axis, in role order."""
    assert [(c.index, c.name, c.role) for c in result.contacts] == [(0, "proximal", "proximal"),
                                                                   (1, "distal", "distal")]
    np.testing.assert_array_equal(result.contact_force, result.segment_force)
    np.testing.assert_array_equal(result.gap, result.segment_gap)
    np.testing.assert_array_equal(result.phalanx_force("distal", "l"), result.contact_force[:, 1, 1])
    full = result.pose == Pose.FULL_CONTACT
    assert full.any() and np.all(result.segment_in_contact[full])


def test_result_arrays_are_read_only(result):
    with pytest.raises(ValueError, match="read-only"):
        result.force[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.force = np.zeros(3)  # type: ignore[misc]


def test_a_result_copies_the_arrays_it_is_given_unless_they_are_given_away(result):
    """SweepResult copies its arrays (a caller's array never becomes the result's, nor read-only);
    with ``arrays_given`` (build_result's new arrays) it keeps them, made read-only, and validates
    them alike."""
    fields = {f.name: getattr(result, f.name) for f in dataclasses.fields(result)}
    mine = {k: (np.array(v) if isinstance(v, np.ndarray) else v) for k, v in fields.items()}
    copied = SweepResult(**mine)
    assert copied.force is not mine["force"] and mine["force"].flags.writeable
    given = SweepResult(**mine, arrays_given=True)
    assert given.force is mine["force"] and not mine["force"].flags.writeable
    assert np.array_equal(given.points, copied.points)
    with pytest.raises(InputError, match="force must have shape"):
        SweepResult(**{**mine, "force": np.zeros(3)}, arrays_given=True)


@pytest.mark.parametrize("field, bad, match", [
    ("force", np.zeros(3), r"force must have shape \(81,\), got \(3,\)"),
    ("contact_force", np.zeros((81, 2, 3)), r"contact_force must have shape \(81, 2, 2\)"),
    ("segment_force", np.zeros((81, 2, 1)), r"segment_force must have shape \(81, 2, 2\)"),
    ("finger_pose", np.full((81, 2), 7), r"finger_pose holds codes \[7\] that are no Pose"),
    ("x", np.linspace(1, 0, 81), r"x must not decrease"),
])
def test_result_rejects_inconsistent_arrays(result, field, bad, match):
    with pytest.raises(InputError, match=match):
        dataclasses.replace(result, **{field: bad})


def test_contact_event_validates_its_labels():
    ev = ContactEvent(x=0.001, force=0.5, finger="r", contact="proximal", kind="touch", theta_p=0.3, theta_d=1.0)
    assert ev.kind is EventKind.TOUCH and ev.contact is PhalanxRole.PROXIMAL
    with pytest.raises(InputError, match="event kind must be one of .*'slip'"):
        ContactEvent(0.0, 0.0, "r", "proximal", "slip", 0.0, 0.0)
    with pytest.raises(InputError, match="event contact must be a phalanx role .*'pad'"):
        ContactEvent(0.0, 0.0, "r", "pad", "touch", 0.0, 0.0)
    with pytest.raises(InputError, match="event finger must be one of"):
        ContactEvent(0.0, 0.0, "x", "proximal", "touch", 0.0, 0.0)
    with pytest.raises(InputError, match="a lock event"):
        ContactEvent(0.0, 0.0, "r", ALL_CONTACTS, "touch", 0.0, 0.0)


def test_queries_refuse_names_that_are_not_roles(result):
    """Asking for a segment name where a role is expected is an error, not an empty answer
    (the silent "no contact" of a name-keyed lookup)."""
    with pytest.raises(InputError, match=r"contact must be a phalanx role .*got 'pad'"):
        result.onsets("pad")
    with pytest.raises(InputError, match="kind must be one of"):
        result.events_of(kind="slip")
    with pytest.raises(InputError, match="finger must be one of"):
        result.phalanx_force("proximal", finger="left")
    assert result.events_of(contact="all", finger="r")[0].kind == "lock"
