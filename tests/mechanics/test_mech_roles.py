"""The solver keys on the roles a design file declares, never on names.

Fixture: the nylon preset with every name changed that a name-keyed solver could read: the
contact segments are "pad" (proximal) and "tip" (distal), declared in the reverse order
(distal first), and the bodies carrying them are renamed.  Physics is untouched, so every
per-phalanx result must equal nylon's, and the per-contact arrays must be nylon's with the
contact axis reversed.
"""

from __future__ import annotations

import copy
import tomllib
from importlib import resources

import numpy as np
import pytest

from sensgrip.design.loader import load_design, parse_design
from sensgrip.design.model import PhalanxRole
from sensgrip.mechanics.contact import Disk, Pose
from sensgrip.mechanics.sweep import GripperModel

MM = 1e-3
X = np.linspace(0, 8 * MM, 161)
BODY_NAMES = {"proximal": "phalanx_a", "distal": "phalanx_b"}


def _nylon_raw() -> dict:
    return tomllib.loads((resources.files("sensgrip.design") / "data" / "nylon.toml").read_text())


def _renamed_raw() -> dict:
    raw = copy.deepcopy(_nylon_raw())
    for body in raw["bodies"]:
        body["name"] = BODY_NAMES.get(body["name"], body["name"])
    for hinge in raw["hinges"]:
        hinge["bodies"] = [BODY_NAMES.get(b, b) for b in hinge["bodies"]]
        hinge["orientation"] = BODY_NAMES.get(hinge["orientation"], hinge["orientation"])
    for ph in raw["phalanges"].values():
        ph["body"] = BODY_NAMES[ph["body"]]
    prox, dist = raw["contacts"]
    prox.update(name="pad", body=BODY_NAMES["proximal"])
    dist.update(name="tip", body=BODY_NAMES["distal"])
    raw["contacts"] = [dist, prox]  # reversed declaration order
    return raw


@pytest.fixture(scope="module")
def pair():
    nylon = GripperModel(load_design("nylon"))
    renamed = GripperModel(parse_design(_renamed_raw(), "renamed nylon"))
    return nylon, renamed


@pytest.mark.parametrize("disk, f_max", [(Disk(92 * MM), 4.0), (Disk(94 * MM, stiffness=1e5), None),
                                         (Disk(92 * MM, center=(46 * MM, 1 * MM)), 4.0)],
                         ids=["rigid", "penalty", "off-centre"])
def test_renamed_contacts_give_nylon_results(pair, disk, f_max):
    """Same physics, other names and order: equal results.  Tolerance 1e-12 relative and
    absolute (SI units): the two solves run the same arithmetic on permuted contact columns,
    so only the rounding of a few sums may differ (seen: 8e-15 relative on the stiffness)."""
    a, b = (m.sweep(X, disk, f_max=f_max) for m in pair)
    for name in ("x", "force", "stiffness", "theta_p", "theta_d", "contact_force", "contact_point", "gap",
                 "body_rotation", "points"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-12, atol=1e-12, err_msg=name)
    np.testing.assert_array_equal(b.pose, a.pose)
    np.testing.assert_array_equal(b.finger_pose, a.finger_pose)
    assert Pose.FULL_CONTACT in b.finger_pose  # the comparison covers both phalanges in contact
    assert [(e.kind, e.finger, e.contact) for e in b.events] == [(e.kind, e.finger, e.contact) for e in a.events]
    np.testing.assert_allclose([e.x for e in b.events], [e.x for e in a.events], rtol=0, atol=1e-12)
    # the contact axis follows the file: tip (distal) first, then pad (proximal)
    assert [(c.name, c.role) for c in b.contacts] == [("tip", PhalanxRole.DISTAL), ("pad", PhalanxRole.PROXIMAL)]
    np.testing.assert_allclose(b.segment_force, a.segment_force[:, :, ::-1], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(b.segment_in_contact, a.segment_in_contact[:, :, ::-1])


def test_renamed_events_name_the_segment(pair):
    """Events say which phalanx (the role) and which segment (the name) switched."""
    r = pair[1].sweep(X, Disk(92 * MM), f_max=4.0)
    touch = {(e.contact, e.segment) for e in r.events_of(kind="touch", finger="r")}
    assert touch == {(PhalanxRole.PROXIMAL, "pad"), (PhalanxRole.DISTAL, "tip")}
    assert r.onsets("proximal") == [e.x for e in r.events_of("touch", "r", "proximal")]
    assert r.contact_index("pad") == 1
    np.testing.assert_array_equal(r.phalanx_force("proximal"), r.segment_force[:, 0, 1])


def test_two_segments_on_one_phalanx_add_their_forces():
    """A phalanx may carry several segments: nylon's proximal surface split at its midpoint
    into two segments.  The per-phalanx force is their sum and equals nylon's (same surface,
    same contact point); 1e-9 N relative covers the changed contact-solve arithmetic."""
    raw = _nylon_raw()
    h1, h5 = np.array(raw["points"]["H1"]), np.array(raw["points"]["H5"])
    raw["points"]["M"] = list(0.5 * (h1 + h5))
    raw["bodies"][0]["points"].append("M")
    prox = raw["contacts"][0]
    raw["contacts"][0:1] = [dict(prox, name="inner", to="M"), dict(prox, name="outer", **{"from": "M"})]
    split = GripperModel(parse_design(raw, "split proximal"))
    base = GripperModel(load_design("nylon"))
    disk = Disk(92 * MM)
    a, b = base.sweep(X, disk, f_max=4.0), split.sweep(X, disk, f_max=4.0)
    np.testing.assert_allclose(b.force, a.force, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(b.contact_force, a.contact_force, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.contact_force[:, :, 0], b.segment_force[:, :, :2].sum(axis=2), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(b.pose, a.pose)
