"""Contact forces from F̂ and X: the kinetostatic model's table and the pivot statics eqs 6-15."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensgrip.errors import InputError, ObjectSizeError
from sensgrip.estimation.contact_forces import contact_force_table, estimate_contact_forces, hinge_scale_from_lock
from sensgrip.mechanics import Disk, GripperModel, Pose, pivot_statics_at
from sensgrip.twin import scale_hinge_stiffness
from sensgrip.units import MM

D = 92.0 * MM


def _nylon():
    """The nylon preset with its pre-refit linkage points (tests/data/nylon_pre_refit_points.toml).

    These tests check the estimator against the model in every pose, full contact included; the
    refitted preset's proximal phalanx unloads as the force rises (dF_p/dF = -0.21 on 92 mm, lift-off
    near 6 N; with the hinges softened to pivots its proximal force is negative), so its full
    contact is not the thesis's (docs/linkage-fit.md) and the near-lock rows are tested here on the
    former geometry.
    """
    import tomllib
    from importlib import resources
    from pathlib import Path

    from sensgrip.design.loader import parse_design

    raw = tomllib.loads((resources.files("sensgrip.design") / "data" / "nylon.toml").read_text())
    points = Path(__file__).resolve().parents[1] / "data" / "nylon_pre_refit_points.toml"
    raw["points"].update(tomllib.loads(points.read_text()))
    return parse_design(raw, "nylon")


@pytest.fixture(scope="module")
def gripper() -> GripperModel:
    return GripperModel(_nylon())


@pytest.fixture(scope="module")
def sweep(gripper: GripperModel):
    # a grid unlike the table's (401 points): the half-contact rows fall between table rows
    return gripper.sweep(np.linspace(0.0, 10.0 * MM, 263), Disk(D), f_max=6.0)


def test_half_contact_equals_the_model_at_its_own_x_and_force(gripper: GripperModel, sweep) -> None:
    """Half-contact rows of an independent sweep: F̂ = the model's force and X its X give its
    proximal contact force.  rtol 2e-4: cubic spline of the smooth ratio f_p/F through the
    table's 25 um rows (measured 2.5e-5 here; the margin covers other diameters)."""
    half = (sweep.pose == Pose.HALF_CONTACT) & ~sweep.force_controlled
    est = estimate_contact_forces(sweep.x[half], sweep.force[half], 0.0, D, gripper, pose=sweep.pose[half])
    np.testing.assert_allclose(est.proximal, sweep.contact_force[half, 0, 0], rtol=2e-4, atol=1e-6)
    assert np.all(est.distal == 0.0)


@pytest.mark.parametrize("diameter_mm", [92.0, 93.0, 95.0])
def test_half_contact_up_to_the_lock_on_the_preset_whose_grasp_lifts_off(diameter_mm: float) -> None:
    """The preset's locked grasp lifts its proximal phalanx off (near 6 N on 92-93 mm) and the sweep then resumes
    X control in the distal-only pose: those rows belong to no half-contact curve.  The table ends at the lock,
    and the half-contact rows of an independent sweep, the last ones before the lock included, are reproduced
    to the spline's rtol 2e-4 (the test above); with the lift-off rows in the table the ratio fell to 0 within
    25 um of the lock and rang by +-10 % over the last 0.05 mm."""
    from sensgrip.design import load_design

    preset = GripperModel(load_design("nylon"))
    d = diameter_mm * MM
    table = contact_force_table(preset, d)
    assert table.locks and table.x[-1] == pytest.approx(table.x_lock, abs=1e-12)
    assert table.x_curve[-1] == pytest.approx(table.x_lock, abs=1e-12)
    own = preset.sweep(np.linspace(0.0, 10.0 * MM, 263), Disk(d), f_max=10.0)
    assert np.any(own.pose == Pose.DISTAL_ONLY)  # the lift-off this test is about happens on this disk
    half = (own.pose == Pose.HALF_CONTACT) & ~own.force_controlled
    assert np.max(own.x[half]) > table.x_lock - 0.05 * MM  # rows within the former ringing span are tested
    est = estimate_contact_forces(own.x[half], own.force[half], 0.0, d, preset, pose=own.pose[half])
    # atol 5 uN: on 95 mm the first row lies 1 um past the touch, where the ratio rises from 0 and the spline's
    # end condition is off by 1.9 uN (0.26 % of a 0.7 mN force; every other row within rtol)
    np.testing.assert_allclose(est.proximal, own.contact_force[half, 0, 0], rtol=2e-4, atol=5e-6)
    # past the model's lock where the detector saw none: the locked split (the model's own X: no alignment
    # uncertainty, so the sample is past the lock for certain; module notes), marked as an unseen lock
    late = estimate_contact_forces(np.array([table.x_lock + 0.02 * MM] * 2), np.array([table.force_lock, 2.0 * table.force_lock]),
                                   0.0, d, preset, pose=np.array([int(Pose.HALF_CONTACT)] * 2))
    locked_p, locked_d = table.locked(np.array([table.force_lock, 2.0 * table.force_lock]))
    np.testing.assert_allclose(late.proximal, locked_p, rtol=1e-9)
    np.testing.assert_allclose(late.distal, locked_d, rtol=1e-9)
    assert late.unseen_lock.all() and late.distal[1] > 0.0


def test_an_unseen_lock_reads_the_rise_since_the_lock_from_the_samples() -> None:
    """A lock the detector did not see (every sample labelled half contact), on the preset's 91 mm disk: the
    finger locks at the model's X and presses on for 24 um of slider travel (a 1e4 N/m rise, as past the twin's
    compliant locks), and the hinge factor is given 2.5 % high (1.23 against the data's 1.2, what the free
    path reads with the twin's rotated second finger).  The locked split is taken from the force where the
    slider passed each possible lock X (module notes): every reading 4-24 um past the lock lies within 2
    stated sigma, and a misread hinge factor changes nothing.  The old mixture took the model's lock force
    times the hinge factor as the state at the lock, 55 mN high here: the distal read -0.01 to 0.11 N where the
    truth was 0.03-0.17 N, 1.5-10.5 sigma off."""
    from sensgrip.design import load_design

    preset = GripperModel(load_design("nylon"))
    d, scale = 91.0 * MM, 1.2
    table = contact_force_table(preset, d)
    before = table.x > table.x_lock - 0.3 * MM
    pressed = np.linspace(0.0, 0.2, 31)[1:]  # the finger's rise past its lock [N]
    force = scale * np.r_[table.force[before], table.force_lock + pressed]
    x = np.r_[table.x[before], table.x_lock + scale * pressed / 1.0e4]
    true_p, true_d = table.locked(force[before.sum():], scale)
    n = int(before.sum())
    reads = {}
    for given in (scale, 1.23):
        est = estimate_contact_forces(x, force, 0.0, d, preset, diameter_sigma=0.02 * MM,
                                      pose=np.full(x.size, int(Pose.HALF_CONTACT)), onset_x=table.x_touch,
                                      stiffness_scale=given)
        past = slice(n + 4, None)  # >= 4 um past the lock
        assert np.all(np.abs(est.proximal[past] - true_p[4:]) <= 2.0 * est.proximal_sigma[past])
        assert np.all(np.abs(est.distal[past] - true_d[4:]) <= 2.0 * est.distal_sigma[past])
        assert est.unseen_lock[-1]
        reads[given] = (est.proximal, est.distal)
    # no lagging finger: the split is the model's ratio and gains on the measured force, the factor cancels
    # (rtol 1e-9: rounding only)
    np.testing.assert_allclose(reads[1.23][0], reads[scale][0], rtol=1e-9)
    np.testing.assert_allclose(reads[1.23][1], reads[scale][1], rtol=1e-9, atol=1e-12)


def test_an_unseen_lock_never_pulls_on_the_distal_phalanx() -> None:
    """Past the model's lock the force falls again at the same X (the turn to releasing, where the stage's
    hysteresis holds X while F^ drops): below its state at any lock the locked law would pull on the distal
    phalanx.  The distal phalanx has lifted there, so the reading is >= 0 and, below the lock's force, the
    half-contact split; the old mixture read down to -0.05 N on the design reference's 93 mm grasp."""
    from sensgrip.design import load_design

    preset = GripperModel(load_design("nylon"))
    d = 91.0 * MM
    table = contact_force_table(preset, d)
    before = table.x > table.x_lock - 0.3 * MM
    x_past = table.x_lock + 10e-6
    force = np.r_[table.force[before], table.force_lock + np.linspace(0.0, 0.1, 11)[1:],
                  table.force_lock + np.linspace(0.1, -0.2, 16)[1:]]
    x = np.r_[table.x[before], np.linspace(table.x_lock, x_past, 11)[1:], np.full(15, x_past)]
    est = estimate_contact_forces(x, force, 0.0, d, preset, diameter_sigma=0.02 * MM,
                                  pose=np.full(x.size, int(Pose.HALF_CONTACT)), onset_x=table.x_touch)
    assert np.all(est.distal >= 0.0)
    below = force < table.force_lock - 0.05  # below every state at a lock the samples passed
    assert np.any(below & (x >= table.x_lock)) and np.all(est.distal[below] == 0.0)
    half = table.ratio(x[below]) * force[below]  # the half-contact split: the model's ratio at X times the share
    np.testing.assert_allclose(est.proximal[below], half, rtol=1e-12)


def test_full_contact_equals_the_model_at_its_own_force(gripper: GripperModel, sweep) -> None:
    """Locked rows: the contact forces are affine in F, so the table reproduces them exactly
    (1e-9 relative: only rounding in the two-row slope)."""
    full = sweep.force_controlled
    est = estimate_contact_forces(sweep.x[full], sweep.force[full], 0.0, D, gripper, pose=sweep.pose[full])
    np.testing.assert_allclose(est.proximal, sweep.contact_force[full, 0, 0], rtol=1e-9)
    np.testing.assert_allclose(est.distal, sweep.contact_force[full, 0, 1], rtol=1e-9)


def test_model_pose_without_a_given_pose(gripper: GripperModel, sweep) -> None:
    """With no pose given, the table's pose at X (touch and lock located exactly) classifies
    the X-controlled rows as the sweep does."""
    rows = ~sweep.force_controlled
    est = estimate_contact_forces(sweep.x[rows], sweep.force[rows], 0.0, D, gripper)
    np.testing.assert_array_equal(est.pose, sweep.pose[rows])


def test_kinetostatic_approaches_the_pivot_statics_as_the_hinges_soften(sweep) -> None:
    """Hinge stiffness x1e-6: the springs' share of the locked statics vanishes and the
    kinetostatic forces at 5 N equal eqs 6-15 at the same pose (rtol 1e-4: the spring share left
    is ~1e-6 of the force, the pose is the same, so the remaining difference is rounding)."""
    soft = GripperModel(scale_hinge_stiffness(_nylon(), 1e-6))
    f = np.array([3.0, 5.0])
    pose = np.full(2, Pose.FULL_CONTACT)
    kin = estimate_contact_forces(np.full(2, 6 * MM), f, 0.0, D, soft, pose=pose)
    piv = estimate_contact_forces(np.full(2, 6 * MM), f, 0.0, D, soft, pose=pose, method="pivot")
    np.testing.assert_allclose(kin.proximal, piv.proximal, rtol=1e-4)
    np.testing.assert_allclose(kin.distal, piv.distal, rtol=1e-4)
    # and the pivot method is pivot_statics_at at the locked pose of the nominal model
    row = int(np.flatnonzero(sweep.force_controlled)[-1])
    ref = pivot_statics_at(sweep, row)
    nominal = GripperModel(_nylon())
    one = estimate_contact_forces(np.array([6 * MM]), sweep.force[row:row + 1], 0.0, D, nominal,
                                  pose=np.array([Pose.FULL_CONTACT]), method="pivot")
    assert one.proximal[0] == pytest.approx(float(ref.f_proximal), rel=1e-9)
    assert one.distal[0] == pytest.approx(float(ref.f_distal), rel=1e-9)


def test_pivot_is_undefined_in_half_contact(gripper: GripperModel) -> None:
    pose = np.array([Pose.NO_CONTACT, Pose.HALF_CONTACT, Pose.FULL_CONTACT])
    est = estimate_contact_forces(np.array([1, 4, 6]) * MM, np.array([0.2, 1.0, 3.0]), 0.0, D, gripper,
                                  pose=pose, method="pivot")
    np.testing.assert_array_equal(est.defined, [True, False, True])
    assert est.proximal[1] == 0.0 and est.proximal[2] > 0.0


def test_uncertainty_propagates_force_and_diameter(gripper: GripperModel) -> None:
    """Full contact: d f / d F̂ is the locked gain, so sigma_f = gain sigma_F with sigma_d = 0;
    a diameter sigma adds in quadrature (central difference over 0.05 mm)."""
    table = contact_force_table(gripper, D)
    pose = np.array([Pose.FULL_CONTACT])
    x, f = np.array([6 * MM]), np.array([4.0])
    only_f = estimate_contact_forces(x, f, 0.02, D, gripper, pose=pose)
    assert only_f.proximal_sigma[0] == pytest.approx(abs(table.gain_proximal) * 0.02, rel=1e-12)
    assert only_f.distal_sigma[0] == pytest.approx(abs(table.gain_distal) * 0.02, rel=1e-12)
    both = estimate_contact_forces(x, f, 0.02, D, gripper, pose=pose, diameter_sigma=0.05 * MM)
    assert both.proximal_sigma[0] > only_f.proximal_sigma[0]
    assert both.distal_sigma[0] > only_f.distal_sigma[0]


def test_hinge_scale_only_moves_the_spring_share(gripper: GripperModel) -> None:
    """A uniformly stiffer gripper (x1.2) locks at 1.2x the force with 1.2x the contact forces;
    the table with stiffness_scale=1.2 reproduces that model's locked forces (rtol 1e-9)."""
    stiff = GripperModel(scale_hinge_stiffness(_nylon(), 1.2))
    ref = stiff.sweep(np.linspace(0.0, 10.0 * MM, 201), Disk(D), f_max=6.0)
    full = ref.force_controlled
    est = estimate_contact_forces(ref.x[full], ref.force[full], 0.0, D, gripper, pose=ref.pose[full],
                                  stiffness_scale=1.2)
    np.testing.assert_allclose(est.proximal, ref.contact_force[full, 0, 0], rtol=1e-9)
    np.testing.assert_allclose(est.distal, ref.contact_force[full, 0, 1], rtol=1e-9)


def test_onset_alignment_shifts_x(gripper: GripperModel, sweep) -> None:
    """An onset detected 0.3 mm after the model's (an offset of the free path) shifts the
    half-contact curve by the same 0.3 mm."""
    half = (sweep.pose == Pose.HALF_CONTACT) & ~sweep.force_controlled
    table = contact_force_table(gripper, D)
    est = estimate_contact_forces(sweep.x[half] + 0.3 * MM, sweep.force[half], 0.0, D, gripper,
                                  pose=sweep.pose[half], onset_x=table.x_touch + 0.3 * MM)
    np.testing.assert_allclose(est.proximal, sweep.contact_force[half, 0, 0], rtol=2e-4, atol=1e-6)


def test_full_contact_on_a_disk_that_never_locks(gripper: GripperModel) -> None:
    with pytest.raises(ObjectSizeError, match="distal phalanx never touches"):
        estimate_contact_forces(np.array([9 * MM]), np.array([3.0]), 0.0, 85 * MM, gripper,
                                pose=np.array([Pose.FULL_CONTACT]))


def test_bad_inputs(gripper: GripperModel) -> None:
    x, f = np.array([1e-3, 2e-3]), np.array([0.1, 0.2])
    with pytest.raises(InputError, match="method must be one of"):
        estimate_contact_forces(x, f, 0.0, D, gripper, method="guess")
    with pytest.raises(InputError, match="one value per sample"):
        estimate_contact_forces(x, f[:1], 0.0, D, gripper)
    with pytest.raises(InputError, match="pose must hold one Pose code"):
        estimate_contact_forces(x, f, 0.0, D, gripper, pose=np.array([0, 7]))
    with pytest.raises(ObjectSizeError, match="too large"):
        estimate_contact_forces(x, f, 0.0, 100 * MM, gripper)


def test_hinge_scale_from_the_lock_force(gripper: GripperModel) -> None:
    """A x1.2 stiffer model locks at 1.2x the force: the factor comes back to 1e-9 (both lock
    forces are located exactly by the event solver)."""
    stiff = GripperModel(scale_hinge_stiffness(_nylon(), 1.2))
    lock = next(e for e in stiff.sweep(np.linspace(0.0, 10.0 * MM, 41), Disk(D)).events if e.kind == "lock")
    scale, sigma = hinge_scale_from_lock(lock.force, 0.01, D, gripper)
    assert scale == pytest.approx(1.2, rel=1e-9)
    assert sigma == pytest.approx(0.01 / contact_force_table(gripper, D).force_lock, rel=1e-12)
    with pytest.raises(ObjectSizeError, match="no lock force"):
        hinge_scale_from_lock(2.0, 0.01, 85 * MM, gripper)


def test_a_lagging_finger_that_never_touches_carries_its_free_closing_force(gripper: GripperModel) -> None:
    """With the second finger's lag larger than the stroke it never touches, but its hinges are bent
    by the slider all the same: it carries the model's free closing force at X, and the leading
    finger takes the rest.  The same as a symmetric gripper at ``2 (F^ - F_free(X) / 2)`` (exact)."""
    x, f = np.array([5.9, 6.0]) * MM, np.array([2.5, 3.0])
    pose = np.full(2, Pose.FULL_CONTACT)
    table = contact_force_table(gripper, D)
    free = np.interp(x, table.x_free, table.force_free)
    assert np.all(free > 0.1)  # the free closing force is not negligible there: the test can fail
    lag = estimate_contact_forces(x, f, 0.01, D, gripper, pose=pose, finger_delay=20 * MM)
    sym = estimate_contact_forces(x, 2 * f - free, 0.02, D, gripper, pose=pose)
    np.testing.assert_allclose(lag.proximal, sym.proximal, rtol=1e-12)
    np.testing.assert_allclose(lag.distal_sigma, sym.distal_sigma, rtol=1e-12)


def test_lagging_finger_against_the_two_finger_model(gripper: GripperModel) -> None:
    """The twin's print tolerance: the left finger rotated so that it touches 0.78 mm later.  The
    rigid two-finger model locks when the right finger's distal phalanx touches; at 3-6 N beyond
    the lock its right-finger contact forces match the estimate with ``finger_delay`` = the lag:
    proximal within 0.5 % (measured 0.04 %), distal within 0.01 N (measured 0.003 N); the hinge
    factor comes back as 1 within 0.5 % (measured 1.0009).  The lagging finger is the nominal
    one's free closing force at X plus its contact part at X - lag; the older approximation (the
    nominal finger shifted by the lag) misjudged its share by ~0.03 N: 1.2 %, 0.065 N and 1.023."""
    from sensgrip.twin import finger_rotation_for_onset_delay, rotate_finger

    nominal = _nylon()
    angle = finger_rotation_for_onset_delay(nominal, D, 0.78 * MM)
    both = GripperModel(nominal, left=rotate_finger(nominal, angle))
    ref = both.sweep(np.linspace(0.0, 10.0 * MM, 401), Disk(D), f_max=6.0, symmetric=False)
    touch = {e.finger: e.x for e in ref.events if e.contact == "proximal" and e.kind == "touch"}
    lock = next(e for e in ref.events if e.kind == "lock")
    delay = touch["l"] - touch["r"]
    rows = np.flatnonzero(ref.force_controlled & (ref.force >= 3.0))
    est = estimate_contact_forces(ref.x[rows], ref.force[rows], 0.0, D, gripper,
                                  pose=np.full(rows.size, Pose.FULL_CONTACT), finger_delay=delay)
    np.testing.assert_allclose(est.proximal, ref.contact_force[rows, 0, 0], rtol=0.005)
    np.testing.assert_allclose(est.distal, ref.contact_force[rows, 0, 1], rtol=0.0, atol=0.01)
    scale, _ = hinge_scale_from_lock(lock.force, 0.0, D, gripper, finger_delay=delay, position_at_lock=lock.x)
    assert scale == pytest.approx(1.0, rel=0.005)
    with pytest.raises(InputError, match="needs position_at_lock"):
        hinge_scale_from_lock(lock.force, 0.0, D, gripper, finger_delay=delay)


@pytest.mark.parametrize("diameter_mm", [92.0, 93.0, 94.0])
def test_the_lagging_finger_s_free_part_from_the_free_path(diameter_mm: float) -> None:
    """The refitted preset (the twin's geometry) with the twin's rotated left finger: that finger closes
    ~2.2 % stiffer on the free path (pair / nominal g = 1.022) than the nominal one the model delays,
    and at the right finger's lock the nominal share reads it ~17 mN low, so the hinge factor comes
    back 0.9 % high (measured +0.88 to +0.93 %).  With the free path's g the lagging finger's free part
    is what the free path measured beyond the leading finger's, and the factor comes back within
    0.6 % (measured -0.47 % on 92 mm to -0.12 % on 94 mm: what is left is the rotated finger's contact
    part, taken as the nominal one's).  A g equal to the factor itself (fingers alike) changes nothing."""
    from sensgrip.design.loader import load_design
    from sensgrip.twin import finger_rotation_for_onset_delay, rotate_finger

    nominal = load_design("nylon")
    model = GripperModel(nominal)
    d = diameter_mm * MM
    both = GripperModel(nominal, left=rotate_finger(nominal, finger_rotation_for_onset_delay(nominal, D, 0.78 * MM)))
    ref = both.sweep(np.linspace(0.0, 10.0 * MM, 401), Disk(d), f_max=6.0, symmetric=False)
    touch = {e.finger: e.x for e in ref.events if e.contact == "proximal" and e.kind == "touch"}
    lock = next(e for e in ref.events if e.kind == "lock")
    delay = touch["l"] - touch["r"]
    free = both.sweep(np.linspace(0.0, 10.0 * MM, 401))
    table = contact_force_table(model, d)
    xs = np.linspace(0.2 * MM, 1.5 * MM, 30)  # the free path before the touch of every disk here
    g = float(np.mean(np.interp(xs, free.x, free.force) / np.interp(xs, table.x_free, table.force_free)))
    assert g == pytest.approx(1.022, abs=0.002)
    nominal_scale, _ = hinge_scale_from_lock(lock.force, 0.0, d, model, finger_delay=delay, position_at_lock=lock.x)
    assert nominal_scale - 1.0 > 0.008  # the fault this corrects: the test can fail
    scale, sigma = hinge_scale_from_lock(lock.force, 0.01, d, model, finger_delay=delay, position_at_lock=lock.x,
                                         lagging_free_scale=g)
    assert scale == pytest.approx(1.0, abs=0.006)
    assert sigma > 0.01 / lock.force  # F^ at the lock carries a smaller share of s: its sigma weighs more
    alike, _ = hinge_scale_from_lock(lock.force, 0.0, d, model, finger_delay=delay, position_at_lock=lock.x,
                                     lagging_free_scale=nominal_scale)
    assert alike == pytest.approx(nominal_scale, rel=1e-12)
    x = ref.x[ref.force_controlled][:3]
    f = ref.force[ref.force_controlled][:3]
    pose = np.full(x.size, Pose.FULL_CONTACT)
    same = [estimate_contact_forces(x, f, 0.0, d, model, pose=pose, finger_delay=delay, stiffness_scale=1.1,
                                    **kw).proximal for kw in ({}, {"lagging_free_scale": 1.1})]
    np.testing.assert_allclose(same[0], same[1], rtol=1e-12)
    with pytest.raises(InputError, match="lagging_free_scale"):
        estimate_contact_forces(x, f, 0.0, d, model, pose=pose, finger_delay=delay, lagging_free_scale=0.0)
    with pytest.raises(InputError, match="lagging_free_scale"):
        hinge_scale_from_lock(lock.force, 0.0, d, model, finger_delay=delay, position_at_lock=lock.x,
                              lagging_free_scale=-1.0)


def test_the_free_path_s_factor_is_shrunk_towards_alike_fingers() -> None:
    """``g`` measured exactly is taken as it is; a g as uncertain as the prior (2 % of s) goes half way;
    a free path that tells nothing (sigma 100x the prior) leaves the fingers alike (exact algebra)."""
    from sensgrip.estimation.contact_forces import FINGER_FREE_MISMATCH_REL_SIGMA, lagging_free_scale

    s, g = 1.2, 1.23
    prior = FINGER_FREE_MISMATCH_REL_SIGMA * s
    assert lagging_free_scale(s, g, 0.0) == pytest.approx(g, rel=1e-15)
    assert lagging_free_scale(s, g, prior) == pytest.approx(0.5 * (s + g), rel=1e-15)
    assert lagging_free_scale(s, g, 100 * prior) == pytest.approx(s + (g - s) / (1 + 1e4), rel=1e-15)
    for bad in ({"scale": 0.0}, {"free_scale": -1.0}, {"free_scale_sigma": -0.1}, {"free_scale_sigma": math.nan}):
        args = {"scale": s, "free_scale": g, "free_scale_sigma": 0.01} | bad
        with pytest.raises(InputError, match=next(iter(bad))):
            lagging_free_scale(**args)
