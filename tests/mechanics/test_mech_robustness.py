"""Sweeps on designs the presets do not cover must not trip (issue 8, section 3 and the spike of
section 5).  Each test failed before the fix it guards; the docstring says how.

Fixtures:

* ``FOURBAR``: a two-phalanx finger driven through a four-bar by one slider link (three
  bodies, four hinges; the crosscheck design ``tests/data/fourbar_finger.toml`` of the MuJoCo
  helper with the tip moved to (58, 18) mm and a 30 mm stroke).  With the proximal phalanx on
  a 45 mm disk, the distal phalanx's nearest point to the disk is its hinge H5, which the
  proximal contact holds still: the distal gap's slope in X is exactly zero at proximal touch,
  so no event is predicted and the batch runs on, past the distal touch (lock at 10.74 mm),
  into the penetrating continuation of the half-contact branch, which toggles at 18.1 mm.
* ``LEVER`` of test_mech_topology.py with a 30 mm stroke: its free motion toggles at
  X = 27.64 mm (coupler folded onto the lever: |S - H1| = 50 - 20 mm).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import DesignError, ObjectSizeError
from sensgrip.mechanics.contact import Disk, Pose, diameter_from_proximal_angle, gripper_pose
from sensgrip.mechanics.sweep import GripperModel, graspable_diameters
from sensgrip.units import MM

from .test_mech_topology import LEVER

# the four-bar family's text (tests/fourbar_design.py), loaded by path: importlib mode, no sys.path
_spec = importlib.util.spec_from_file_location("fourbar_design", Path(__file__).parents[1] / "fourbar_design.py")
fourbar_design = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fourbar_design)

FOURBAR = fourbar_design.fourbar_text("fourbar_zero_slope", {"H1": 0.03, "H5": 0.05, "D": 0.02, "S": 0.025},
                                      stroke_mm=30.0, material=True)


def _load(tmp_path, text: str, name: str):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return load_design(path)


@pytest.fixture()
def fourbar(tmp_path) -> GripperModel:
    return GripperModel(_load(tmp_path, FOURBAR, "fourbar"))


def _events(r):
    return [(e.kind, e.contact, e.finger) for e in r.events]


def test_fourbar_events_do_not_depend_on_the_grid(fourbar):
    """Before the fix the 401-step sweep raised "cannot follow the slider beyond X = 18.07 mm"
    (the toggle of the penetrating branch) while 601 steps locked at 10.74 mm.  Both grids, and
    a coarse one, must give the same events (1e-9 m, 1e-9 N: event solves converge to 1e-9 m in
    X) and the same contact forces after the lock (1e-9 N: the locked statics are linear)."""
    disk = Disk(45 * MM)  # locks at 10.19 N: f_max above it, so every run ends at the same force
    runs = [fourbar.sweep(np.linspace(0, 30 * MM, n), disk, f_max=15.0) for n in (401, 601, 97)]
    kinds = [(e.kind.value, e.contact) for e in runs[0].events if e.finger == "r"]
    assert kinds == [("touch", "proximal"), ("touch", "distal"), ("lock", "all")]
    for other in runs[1:]:
        assert _events(other) == _events(runs[0])
        assert np.allclose([e.x for e in other.events], [e.x for e in runs[0].events], rtol=0, atol=1e-9)
        assert np.allclose([e.force for e in other.events], [e.force for e in runs[0].events], rtol=0, atol=1e-9)
        assert other.contact_force[-1] == pytest.approx(runs[0].contact_force[-1], abs=1e-9)
    # the zero slope that hid the distal touch from the prediction
    r = runs[0]
    touch = r.onsets("proximal")[0]
    first = np.flatnonzero(r.x > touch)[:2]  # the two rows after it (0.075 mm apart)
    assert np.ptp(r.gap[first, 0, 1]) < 1e-12  # distal gap constant: H5 held by the proximal contact


def test_free_motion_is_not_solved_beyond_the_requested_range(tmp_path):
    """Before the fix the too-small check closed the gripper freely to the end of the stroke
    first, so a lever that toggles at 27.6 mm of its 30 mm stroke failed a 0-8 mm sweep."""
    model = GripperModel(_load(tmp_path, LEVER.replace("stroke_mm = 10.0", "stroke_mm = 30.0"), "lever30"))
    d = float(diameter_from_proximal_angle(np.pi / 2 - 0.25, 0.010))
    r = model.sweep(np.linspace(0, 8 * MM, 81), Disk(d), f_max=2.0)
    assert [e.kind for e in r.events if e.finger == "r"] == ["touch", "lock"]
    free = model.sweep(np.linspace(0, 8 * MM, 81))
    assert free.n == 81


def test_disk_away_from_the_palm_reached_by_the_distal_phalanx(tmp_path):
    """A 60 mm disk on the centre line, centre 80 mm from the palm: the fingertips reach it
    (distal touch near 5 mm) although a 60 mm disk touching the palm is below the graspable
    80.4 mm.  Before the fix it was refused as too small, and a distal-only contact was
    reported as no contact."""
    model = GripperModel(load_design("nylon"))
    r = model.sweep(np.linspace(0, 10 * MM, 401), Disk(60 * MM, center=(80 * MM, 0.0)), f_max=4.0)
    kinds = [(e.kind.value, e.contact) for e in r.events if e.finger == "r"]
    assert kinds == [("touch", "distal")]
    touched = r.x > r.onsets("distal")[0]
    assert np.all(r.finger_pose[touched] == Pose.DISTAL_ONLY) and np.all(r.pose[touched] == Pose.DISTAL_ONLY)
    assert np.all(r.pose[~touched] == Pose.NO_CONTACT)
    assert np.all(r.contact_force[touched, :, 1] > 0) and np.all(r.contact_force[:, :, 0] == 0)


def test_too_small_still_refused_where_nothing_touches():
    """A centred 60 mm disk touching the palm is touched neither by the sweep nor by the
    gripper closed to the end of its stroke: refused, with the graspable range."""
    model = GripperModel(load_design("nylon"))
    lo, hi = graspable_diameters(model)  # the preset's range (76.8-96.5 mm since the issue-8 refit)
    with pytest.raises(ObjectSizeError, match=rf"too small for design 'nylon'.* must be {lo / MM:.1f} to {hi / MM:.1f} mm"):
        model.sweep(np.linspace(0, 10 * MM, 101), Disk(60 * MM))


def test_gripper_pose_is_the_least_advanced_finger():
    """Codes are labels: the gripper pose orders by stage (no < distal only < half < full)."""
    fp = np.array([[Pose.FULL_CONTACT, Pose.DISTAL_ONLY], [Pose.HALF_CONTACT, Pose.DISTAL_ONLY],
                   [Pose.FULL_CONTACT, Pose.HALF_CONTACT], [Pose.NO_CONTACT, Pose.DISTAL_ONLY]])
    assert gripper_pose(fp).tolist() == [Pose.DISTAL_ONLY, Pose.DISTAL_ONLY, Pose.HALF_CONTACT, Pose.NO_CONTACT]
    assert [int(p) for p in (Pose.NO_CONTACT, Pose.HALF_CONTACT, Pose.FULL_CONTACT)] == [0, 1, 2]


def test_every_row_of_a_stiff_penalty_sweep_is_on_the_branch():
    """``sensgrip simulate --diameter-mm 92.5 --object-stiffness 1e6``: before the fix the row at
    X = 5.18 mm converged onto another equilibrium (F = 1013.5 N between rows of 1.97 N,
    theta_d 1.616 instead of 1.093 rad, distal force 2311 N).  Every row must continue its
    neighbours: over one 0.02 mm step theta_d moves ~3e-4 rad here (0.01 rad bound), and the
    force at 5.18 mm lies between its neighbours."""
    model = GripperModel(load_design("nylon"))
    x = np.linspace(0, 8 * MM, 401)
    r = model.sweep(x, Disk(92.5 * MM, stiffness=1e6), f_max=4.0)
    assert np.max(np.abs(np.diff(r.theta_d[:, 0]))) < 0.01
    i = int(np.argmin(np.abs(r.x - 5.18 * MM)))
    assert r.force[i - 1] < r.force[i] < r.force[i + 1]
    # theta_d continues its neighbours (the spurious row was 0.5 rad off; the curvature over 0.02 mm is ~1e-5 rad)
    assert r.theta_d[i, 0] == pytest.approx(0.5 * (r.theta_d[i - 1, 0] + r.theta_d[i + 1, 0]), abs=1e-3)
    # and each row is an equilibrium: Newton restarted from it stays put.  Tolerances: 1e-6 rad
    # and 1e-4 N, because in eq 21's 1 um transition (rows at X = 2.00-2.06 mm) the force law's
    # slope has kinks, Newton converges only linearly there and stops on its 1e-5 rad step
    # criterion (measured: 7e-7 rad, 1.5e-5 N); everywhere else the restart agrees to 1e-14.
    solver = model.solver(r.disk)
    eq, ok = solver.solve(r.x, r.body_rotation[:, :solver.nb], raise_on_failure=False)
    assert np.all(ok)
    assert np.max(np.abs(eq.delta - r.body_rotation[:, :solver.nb])) < 1e-6
    assert np.max(np.abs(eq.force - r.force)) < 1e-4


def test_free_pin_enters_as_zero_stiffness(tmp_path):
    """The lever of test_mech_topology.py with hinge A a free pin: K(X=0) = 2 (k1 + kA) / r^2
    with kA = 0, i.e. 2 * 0.01 / 0.02^2 = 50 N/m (1e-9 relative: exact derivative).  Before the
    fix the loader refused the zero stiffness."""
    free_a = LEVER.replace('name = "A"\nbodies = ["lever", "coupler"]\nstiffness_nm_per_rad = 0.01',
                           'name = "A"\nbodies = ["lever", "coupler"]\nstiffness_nm_per_rad = 0.0')
    assert free_a != LEVER
    r = GripperModel(_load(tmp_path, free_a, "free_a")).sweep(np.array([0.0, 1e-3]))
    assert r.stiffness[0] == pytest.approx(50.0, rel=1e-9)


def test_free_pins_that_leave_an_unsprung_motion_are_refused(tmp_path):
    """Every hinge of the four-bar a free pin: its one motion at fixed X bends no spring, so the
    equilibrium is not unique; refused when compiled, naming the pins."""
    import re

    text = re.sub(r"stiffness_nm_per_rad = [0-9.]+", "stiffness_nm_per_rad = 0.0", FOURBAR)
    design = _load(tmp_path, text, "all_free")
    with pytest.raises(DesignError, match=r"free pins \['D', 'H1', 'H5', 'S'\] \(zero stiffness\) leave a motion"):
        GripperModel(design)
