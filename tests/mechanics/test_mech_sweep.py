"""Physics and contract tests of the kinetostatic model (sensgrip.mechanics)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import InputError, ObjectSizeError, StrokeError
from sensgrip.mechanics.contact import Disk, Pose, distal_contact_flexion, proximal_contact_angle
from sensgrip.mechanics.statics import pivot_statics_at
from sensgrip.mechanics.sweep import GripperModel

MM = 1e-3


@pytest.fixture(scope="module")
def nylon():
    return load_design("nylon")


@pytest.fixture(scope="module")
def model(nylon):
    return GripperModel(nylon)


@pytest.fixture(scope="module")
def former():
    """The nylon preset with its pre-refit linkage points (tests/data/nylon_pre_refit_points.toml):
    its proximal contact force grows in full contact (dF_p/dF = +0.17 on 92 mm), which the tests of
    the locked-grasp statics need; the refitted preset's falls with F and, with the hinges softened
    to pivots, is negative (docs/linkage-fit.md), so a locked grasp there has no proximal force."""
    import tomllib
    from importlib import resources
    from pathlib import Path

    from sensgrip.design.loader import parse_design

    raw = tomllib.loads((resources.files("sensgrip.design") / "data" / "nylon.toml").read_text())
    points = Path(__file__).resolve().parents[1] / "data" / "nylon_pre_refit_points.toml"
    raw["points"].update(tomllib.loads(points.read_text()))
    return parse_design(raw, "nylon (pre-refit geometry)")


def _scaled(design, factor):
    return dataclasses.replace(design, hinges=tuple(dataclasses.replace(h, stiffness=h.stiffness * factor)
                                                    for h in design.hinges))


@pytest.mark.parametrize("d_mm", [90, 91, 92, 93, 94])
def test_proximal_onset_is_eq17_geometry(model, nylon, d_mm):
    """At the located proximal onset theta_p equals eq 17 solved for theta_p (pure geometry).

    Tolerance 1e-9 rad: the event is solved by Newton to machine precision (the issue asks 1e-6).
    """
    r = model.sweep(np.linspace(0, 8 * MM, 81), Disk(d_mm * MM))
    ev = [e for e in r.events if e.kind == "touch" and e.contact == "proximal" and e.finger == "r"]
    assert len(ev) == 1
    assert ev[0].theta_p == pytest.approx(float(proximal_contact_angle(d_mm * MM, nylon.palm_half_width)), abs=1e-9)


def test_onsets_monotonic_in_diameter(model):
    """A larger disk is touched earlier: onsets decrease strictly with d."""
    onsets = [model.sweep(np.linspace(0, 8 * MM, 41), Disk(d * MM)).onsets("proximal")[0] for d in (90, 91, 92, 93, 94)]
    assert np.all(np.diff(onsets) < 0)


def test_distal_onset_is_tangent_geometry(model, nylon):
    """With the proximal phalanx on the disk, the distal one touches at theta_d = pi - 2 atan(d / 2(L1 - L0))."""
    r = model.sweep(np.linspace(0, 8 * MM, 81), Disk(92 * MM), f_max=4.0)
    ev = [e for e in r.events if e.kind == "touch" and e.contact == "distal" and e.finger == "r"][0]
    l1 = float(np.hypot(*np.subtract(nylon.points["H5"], nylon.points["H1"])))
    assert ev.theta_d == pytest.approx(float(distal_contact_flexion(92 * MM, nylon.palm_half_width, l1)), abs=1e-9)


def test_stiffness_is_derivative_of_force(model):
    """The implicit-differentiation stiffness equals dF/dX by central differences.

    Free closing (smooth): tolerance 1e-4 relative covers the O(h^2) truncation with h = 1 um.
    """
    x = np.linspace(0.5 * MM, 7.5 * MM, 8)
    h = 1e-6
    r0 = model.sweep(x)
    rp = model.sweep(x + h)
    rm = model.sweep(x - h)
    fd = (rp.force - rm.force) / (2 * h)
    np.testing.assert_allclose(r0.stiffness, fd, rtol=1e-4)


@pytest.mark.parametrize("disk", [Disk(92 * MM), Disk(92 * MM, stiffness=1e5), Disk(92 * MM, stiffness=1e4)],
                         ids=["rigid", "penalty-1e5", "penalty-1e4"])
@pytest.mark.parametrize("symmetric", [True, False], ids=["one-finger", "two-finger"])
def test_stiffness_in_contact_is_derivative_of_force(model, disk, symmetric):
    """In half contact the implicit-differentiation stiffness (KKT tangent with the contact
    rows, or with the penalty slope) equals dF/dX by central differences of the swept force.

    h = 1 um around four X spread between the proximal and distal onsets of the 92 mm disk (the
    preset's: 2.06 and 5.54 mm for the refitted geometry, docs/linkage-fit.md), 0.3 mm inside
    both.  Tolerance 1e-6 relative: the O(h^2) truncation measures 2-3e-8 here, the force
    residual of Newton (~1e-14 N) contributes 1e-11; a tangent that missed the contact rows
    would be off by the factor 2-3 between half and no contact.
    """
    h = 1e-6
    rigid = model.sweep(np.linspace(0, 8 * MM, 161), Disk(92 * MM), f_max=4.0)
    at = np.linspace(rigid.onsets("proximal")[0] + 0.3 * MM, rigid.onsets("distal")[0] - 0.3 * MM, 4)
    x = np.sort(np.concatenate([np.linspace(0, 2 * MM, 21), at - h, at, at + h]))
    r = model.sweep(x, disk, symmetric=symmetric)
    i = np.searchsorted(r.x, at)
    assert np.all(r.pose[i] == Pose.HALF_CONTACT) and not r.force_controlled.any()
    fd = (r.force[i + 1] - r.force[i - 1]) / (2 * h)
    np.testing.assert_allclose(r.stiffness[i], fd, rtol=1e-6)


def test_force_is_derivative_of_energy(model):
    """F = dU/dX: the spring energy 0.5 delta^T K delta, differentiated numerically, gives the force.

    Tolerance 1e-4 relative: central differences with h = 1 um on a smooth energy.
    """
    k = model.half_mechanism.spring_matrix
    x = np.array([1.0, 3.0, 6.0]) * MM
    h = 1e-6

    def energy(xs):
        d = model.sweep(xs).body_rotation  # one modelled finger stands for two
        return 2 * 0.5 * np.einsum("ni,ij,nj->n", d, k, d)

    du = (energy(x + h) - energy(x - h)) / (2 * h)
    np.testing.assert_allclose(model.sweep(x).force, du, rtol=1e-4)


def test_half_contact_stiffer_than_no_contact(model):
    """Drive stiffness jumps up when the proximal phalanx touches (the thesis's contact signature)."""
    r = model.sweep(np.linspace(0, 8 * MM, 401), Disk(92 * MM), f_max=4.0)
    k_no = r.stiffness[r.pose == Pose.NO_CONTACT][-1]
    k_half = r.stiffness[r.pose == Pose.HALF_CONTACT][0]
    assert k_half > 2 * k_no


def test_pivot_statics_match_soft_hinge_model(former):
    """Hinge stiffness -> 0: the numerical locked-grasp forces equal eqs 6-15 (Appendix A, Fig. 35).

    Stiffness scaled by 1e-9: the spring torques left are ~1e-9 of the load, so 1e-6 relative is
    ample (the issue asks 0.5 %).  On the pre-refit geometry: the refitted preset's pivot statics
    give a negative proximal force in full contact (the phalanx lifts off, no locked grasp).
    """
    model = GripperModel(_scaled(former, 1e-9))
    disk = Disk(92 * MM)
    r = model.sweep(np.linspace(0, 8 * MM, 101), disk, f_max=5.0)
    locked = np.flatnonzero(r.force_controlled)
    assert locked.size > 5
    for i in (locked[1], locked[-1]):
        st = pivot_statics_at(r, i)
        np.testing.assert_allclose(r.contact_force[i, 0], [st.f_proximal, st.f_distal], rtol=1e-6)


def test_full_contact_force_ratio_constant(model):
    """Eq 16: in full contact dF_proximal / dF_distal is constant (fixed geometry, linear statics)."""
    r = model.sweep(np.linspace(0, 8 * MM, 401), Disk(92 * MM), f_max=4.0)
    locked = r.force_controlled
    assert locked.sum() > 10
    dp = np.diff(r.contact_force[locked, 0, 0])
    dd = np.diff(r.contact_force[locked, 0, 1])
    ratio = dp / dd
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-8)  # affine in F to round-off


def test_symmetric_model_equals_two_finger_model(model):
    """Solving one finger and mirroring it equals solving both (centred disk, symmetric design)."""
    x = np.linspace(0, 8 * MM, 121)
    a = model.sweep(x, Disk(93 * MM), f_max=4.0, symmetric=True)
    b = model.sweep(x, Disk(93 * MM), f_max=4.0, symmetric=False)
    np.testing.assert_allclose(a.force, b.force, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.contact_force, b.contact_force, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.points, b.points[:, [b.point_names.index(n) for n in a.point_names]], atol=1e-12)


def test_penalty_contact_approaches_rigid(model):
    """A very stiff penalty object (1e7 N/m) touches where the rigid one does, within k-limited precision.

    The onset shifts by less than the 1 um transition depth mapped to X (< 20 um here).
    """
    x = np.linspace(0, 5 * MM, 501)
    rigid = model.sweep(x, Disk(92 * MM), f_max=4.0)
    soft = model.sweep(x, Disk(92 * MM, stiffness=1e7))
    onset_rigid = rigid.onsets("proximal")[0]
    onset_soft = x[np.argmax(soft.contact_force[:, 0, 0] > 1e-3)]
    assert abs(onset_soft - onset_rigid) < 20e-6


def test_off_centre_disk_breaks_symmetry(model):
    """A disk shifted towards the right finger is touched first by the right finger."""
    disk = Disk(92 * MM, center=(46 * MM, 1.0 * MM))
    r = model.sweep(np.linspace(0, 8 * MM, 161), disk, f_max=4.0)
    right = r.onsets("proximal", "r")[0]
    left = r.onsets("proximal", "l")[0]
    assert right < left


def test_free_sweep_has_no_contact_and_zero_force_at_rest(model):
    r = model.sweep(np.linspace(0, 8 * MM, 11))
    assert np.all(r.pose == Pose.NO_CONTACT)
    assert abs(r.force[0]) < 1e-12  # as built, every hinge is stress-free


# -- bad input ---------------------------------------------------------------------------------

def test_beyond_stroke(model):
    with pytest.raises(StrokeError, match="beyond the stroke"):
        model.sweep(np.linspace(0, 20 * MM, 5))


def test_non_increasing_grid(model):
    with pytest.raises(InputError, match="increase strictly"):
        model.sweep(np.array([0.0, 2 * MM, 1 * MM]))


def test_nan_grid(model):
    with pytest.raises(InputError, match="NaN"):
        model.sweep(np.array([0.0, np.nan]))


def test_disk_too_large(model):
    with pytest.raises(ObjectSizeError, match="too large"):
        model.sweep(np.linspace(0, 8 * MM, 11), Disk(110 * MM))


@pytest.mark.parametrize("kwargs, match", [
    ({"diameter": -0.01}, "positive"),
    ({"diameter": 92.0}, "mm"),
    ({"diameter": 0.092, "stiffness": -1.0}, "stiffness"),
])
def test_bad_disk(kwargs, match):
    with pytest.raises(InputError, match=match):
        Disk(**kwargs)


def test_loop_that_cannot_close_names_the_position(nylon):
    """Far beyond the design's stroke the loops reach a toggle: a LinkageClosureError names X."""
    from sensgrip.errors import LinkageClosureError

    long_stroke = dataclasses.replace(nylon, slider=dataclasses.replace(nylon.slider, stroke=0.2))
    with pytest.raises(LinkageClosureError, match=r"beyond X = \d+(\.\d+)? mm"):
        GripperModel(long_stroke).sweep(np.linspace(0, 0.15, 201))


def test_largest_disk_is_eq17_at_the_as_built_angle(model, nylon):
    """The open gripper clears a centred disk up to eq 17 at theta_p0 = 0.4 rad (Table 2), when
    the proximal phalanx is the limiting one; 1e-9 m is the bisection tolerance."""
    from sensgrip.mechanics.sweep import graspable_diameters

    d_min, d_max = graspable_diameters(model)
    expected = 2 * nylon.palm_half_width * np.tan((0.4 + np.pi / 2) / 2)
    assert d_max == pytest.approx(expected, abs=1e-6)
    assert d_min < 0.090  # the thesis's disks (90-94 mm) are all graspable


def _family_r2() -> GripperModel:
    import tomllib
    from importlib import resources

    from sensgrip.design.loader import parse_design

    raw = tomllib.loads((resources.files("sensgrip.design") / "data" / "nylon.toml").read_text())
    raw["points"].update({"H2": [-30.5, 21.7], "H3": [-12.6, 53.3], "H4": [42.3, 68.6], "H6": [-31.7, -30.8],
                          "H7": [-5.1, 11.5]})
    raw.pop("checks")  # the note rounds its points to 0.1 mm
    return GripperModel(parse_design(raw, "family R2"))


def test_locked_grasp_resumes_motion_where_a_phalanx_lifts_off():
    """Family R2 of docs/linkage-topology.md loses its proximal contact force as the actuator
    force grows (pivot statics give -0.37 N at 4 N on 92 mm).  The rigid-grasp rows must end at
    the force where that contact force reaches zero, with a lift-off event, instead of reporting
    a clamped (or negative) force; then the finger, held by its distal phalanx alone, moves on
    under position control over the rest of the grid instead of ending the sweep."""
    model = _family_r2()
    x = np.linspace(0, 8 * MM, 161)
    r = model.sweep(x, Disk(92 * MM), f_max=6.0)
    lift = [e for e in r.events if e.kind == "lift_off" and e.finger == "r"]
    assert len(lift) == 1 and lift[0].contact == "proximal"
    forced = np.flatnonzero(r.force_controlled)
    last = forced[-1]
    assert r.force[last] == pytest.approx(lift[0].force, abs=1e-9)  # the locked rows end at the lift-off
    assert r.contact_force[last, 0, 0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(r.contact_force >= -1e-9)
    # position control resumes over every grid row beyond the lock, distal contact only
    after = slice(last + 1, None)
    assert np.array_equal(r.x[after], x[x > lift[0].x])
    assert not r.force_controlled[after].any() and np.all(r.finger_pose[after] == Pose.DISTAL_ONLY)
    assert np.all(r.contact_force[after, :, 0] == 0.0) and np.all(r.contact_force[after, :, 1] > 0.0)
    # the force is continuous at the lift-off: the first resumed row is 0.06 um past the lock,
    # so the force may differ by K dX ~ 2100 N/m * 6e-8 m ~ 1.3e-4 N (tolerance 1e-3 N)
    assert r.force[last + 1] == pytest.approx(r.force[last], abs=1e-3)
    assert r.stiffness[last + 1] == pytest.approx((r.force[last + 2] - r.force[last + 1])
                                                  / (r.x[last + 2] - r.x[last + 1]), rel=0.02)


def test_lift_off_in_the_locked_grasp_does_not_depend_on_the_grid():
    """Events are located exactly, so two grids give the same events (1e-9 m, 1e-9 N: the event
    solves converge to 1e-9 m in X)."""
    model = _family_r2()
    a = model.sweep(np.linspace(0, 8 * MM, 161), Disk(92 * MM), f_max=6.0)
    b = model.sweep(np.linspace(0, 8 * MM, 241), Disk(92 * MM), f_max=6.0)
    assert [(e.kind, e.contact, e.finger) for e in a.events] == [(e.kind, e.contact, e.finger) for e in b.events]
    assert np.allclose([e.x for e in a.events], [e.x for e in b.events], rtol=0, atol=1e-9)
    assert np.allclose([e.force for e in a.events], [e.force for e in b.events], rtol=0, atol=1e-9)


def test_links_through_the_disk_are_reported(model):
    """Family P of docs/linkage-topology.md runs the coupler B about 8 mm through the disk; the
    fitted preset keeps every link clear (the fit requires it)."""
    import tomllib
    from importlib import resources

    from sensgrip.design.loader import parse_design
    from sensgrip.mechanics.report import link_intrusions

    raw = tomllib.loads((resources.files("sensgrip.design") / "data" / "nylon.toml").read_text())
    raw["points"].update({"H2": [-43.8, 20.7], "H3": [-7.8, 16.4], "H4": [43.5, 41.2], "H6": [-31.3, 5.1],
                          "H7": [-22.2, 54.2]})
    raw.pop("checks")
    x = np.linspace(0, 4 * MM, 41)
    bad = link_intrusions(GripperModel(parse_design(raw, "family P")).sweep(x, Disk(92 * MM), f_max=4.0))
    coupler = [item for item in bad if item[0] == "coupler@r"]
    assert coupler and 5 * MM < coupler[0][2] < 12 * MM
    assert link_intrusions(model.sweep(x, Disk(94 * MM), f_max=4.0)) == []


def test_first_finger_to_lock_takes_the_extra_force(former):
    """Print tolerance opens the left finger by 0.02 rad: the right finger locks the slider first.
    Beyond the lock only the locked finger takes extra force; the other keeps the contact forces
    it had at the lock (its pose is frozen with the slider).  On the pre-refit geometry, whose
    locked finger keeps its proximal contact (the refitted preset's lifts off at the lock and the
    slider moves on to the left finger's lock)."""
    from sensgrip.twin.imperfections import rotate_finger

    model = GripperModel(former, left=rotate_finger(former, 0.02))
    r = model.sweep(np.linspace(0, 8 * MM, 201), Disk(92 * MM), f_max=4.0)
    locks = [e for e in r.events if e.kind == "lock"]
    assert [e.finger for e in locks] == ["r"]
    locked = r.force_controlled
    assert locked.sum() > 5
    right, left = r.contact_force[locked, 0], r.contact_force[locked, 1]
    assert np.all(np.diff(right[:, 1]) > 0)  # the right distal force grows with the actuator force
    np.testing.assert_allclose(left, np.broadcast_to(left[0], left.shape), atol=1e-9)  # the left one stays put
    assert r.finger_pose[-1, 0] == Pose.FULL_CONTACT and r.finger_pose[-1, 1] < Pose.FULL_CONTACT


def test_the_solver_cache_is_bounded_and_eviction_changes_no_result():
    """A model keeps at most SOLVERS_KEPT solvers (an analysis sweeps ~100 compliant disks of as many
    stiffnesses; unbounded, a monitor or a batch kept every one), and a solver evicted and rebuilt gives the
    very same rows (a Solver holds no state a sweep depends on)."""
    from sensgrip.design import load_design
    from sensgrip.mechanics.sweep import SOLVERS_KEPT

    fresh = GripperModel(load_design("nylon"))
    x = np.linspace(4.4 * MM, 4.8 * MM, 9)
    first = fresh.sweep(x, Disk(93 * MM, stiffness=2.0e4))
    for k in np.linspace(2.5e4, 6e4, SOLVERS_KEPT + 10):
        fresh.sweep(x[:2], Disk(93 * MM, stiffness=float(k)))
    assert len(fresh._solvers) <= SOLVERS_KEPT
    again = fresh.sweep(x, Disk(93 * MM, stiffness=2.0e4))
    np.testing.assert_array_equal(again.force, first.force)  # exact: the same computation on the same inputs
    np.testing.assert_array_equal(again.contact_force, first.contact_force)
