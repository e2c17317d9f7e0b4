"""The solver is not tied to the thesis's 5-bar finger: a different linkage from a design file.

Fixture: a one-phalanx finger (lever hinged to the palm at H1, arm r = 20 mm up to A) pushed by a
coupler from the slider (S -> A, horizontal as built).  Pushing the slider by X turns the lever
by -X / r (towards the object) to first order while the coupler stays horizontal, so only the hinges at H1 and A bend:
U = (k1 + kA) (X / r)^2 / 2 per finger, and the drive stiffness at X = 0 of the two mirrored
fingers is K = 2 (k1 + kA) / r^2.
"""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import DesignError
from sensgrip.mechanics.contact import Disk, Pose, diameter_from_proximal_angle
from sensgrip.mechanics.sweep import GripperModel

LEVER = """
name = "lever"
palm_half_width_mm = 10.0
[material]
name = "test"
youngs_modulus_gpa = 1.0
yield_strength_mpa = 10.0
[points]
H1 = [0.0, 10.0]
A = [0.0, 30.0]
S = [-50.0, 30.0]
[[bodies]]
name = "lever"
points = ["H1", "A"]
[[bodies]]
name = "coupler"
points = ["A", "S"]
[[hinges]]
name = "H1"
bodies = ["ground", "lever"]
stiffness_nm_per_rad = 0.01
[[hinges]]
name = "A"
bodies = ["lever", "coupler"]
stiffness_nm_per_rad = 0.01
[[hinges]]
name = "S"
bodies = ["coupler", "slider"]
stiffness_nm_per_rad = 0.02
[slider]
direction = [1.0, 0.0]
stroke_mm = 10.0
[[contacts]]
name = "pad"
role = "proximal"
body = "lever"
from = "H1"
to = "A"
[phalanges]
proximal = { body = "lever", from = "H1", to = "A" }
distal = { body = "lever", from = "H1", to = "A" }
"""


@pytest.fixture()
def lever(tmp_path):
    path = tmp_path / "lever.toml"
    path.write_text(LEVER)
    return load_design(path)


def test_lever_drive_stiffness_matches_small_motion_analysis(lever):
    """K(X=0) = 2 (k1 + kA) / r^2 = 2 * 0.02 / 0.02^2 = 100 N/m; 1e-9 relative (exact derivative)."""
    r = GripperModel(lever).sweep(np.array([0.0, 1e-3]))
    assert r.stiffness[0] == pytest.approx(100.0, rel=1e-9)
    # first order: the lever turns by -X / r (closing towards the centre line)
    assert r.theta_p[1, 0] - r.theta_p[0, 0] == pytest.approx(-1e-3 / 0.02, rel=2e-2)


def test_zero_dof_finger_locks_on_first_contact(lever):
    """A finger with no free motion at fixed X is locked by its first contact."""
    model = GripperModel(lever)
    x = np.linspace(0, 8e-3, 81)
    d = float(diameter_from_proximal_angle(np.pi / 2 - 0.25, 0.010))  # eq 17: touched after 0.25 rad
    res = model.sweep(x, Disk(d), f_max=2.0)
    kinds = [e.kind for e in res.events if e.finger == "r"]
    assert kinds == ["touch", "lock"]
    assert res.pose[-1] == Pose.HALF_CONTACT  # only the proximal segment exists
    assert res.force_controlled.any() and res.force[-1] == pytest.approx(2.0)


def test_over_constrained_design_is_rejected(tmp_path):
    text = LEVER.replace('[[contacts]]', '[[hinges]]\nname = "X"\nbodies = ["lever", "slider"]\n'
                         'stiffness_nm_per_rad = 0.01\n[[contacts]]')
    text = text.replace('points = ["H1", "A"]\n[[bodies]]', 'points = ["H1", "A", "X"]\n[[bodies]]', 1)
    text = text.replace('S = [-50.0, 30.0]', 'S = [-50.0, 30.0]\nX = [0.0, 20.0]')
    path = tmp_path / "over.toml"
    path.write_text(text)
    with pytest.raises(DesignError, match="over-constrain"):
        GripperModel(load_design(path))
