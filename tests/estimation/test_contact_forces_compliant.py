"""Contact forces on a compliant disk: the compliant grasp table, the lock at the kink of X(F^), the
contact stiffness from the full-contact branch, and the estimate that uses them."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.errors import InputError
from sensgrip.estimation.contact_forces import (
    compliant_grasp,
    contact_force_table,
    contact_stiffness_from_branch,
    estimate_contact_forces,
    fit_full_contact_branch,
    hinge_scale_from_lock,
    lock_from_branch,
)
from sensgrip.mechanics import Disk, GripperModel, Pose
from sensgrip.twin import scale_hinge_stiffness
from sensgrip.units import MM

D = 94.0 * MM
K_DISK = 3.0e4  # [N/m] the twin's default disk stiffness (sensgrip.twin.imperfections)


@pytest.fixture(scope="module")
def nominal():
    from sensgrip.design.loader import load_design

    return load_design("nylon")


@pytest.fixture(scope="module")
def gripper(nominal) -> GripperModel:
    return GripperModel(nominal)


@pytest.fixture(scope="module")
def table(gripper: GripperModel):
    return contact_force_table(gripper, D)


def _reference(design, stiffness: float, table, f_max: float = 5.0):
    """An independent sweep of ``design`` on a compliant disk through the lock, on its own grid."""
    model = GripperModel(design)
    xs = np.linspace(table.x_lock - 0.1 * MM, table.x_lock + 0.25 * MM, 97)
    ref = model.sweep(xs, Disk(D, stiffness=stiffness))
    return ref, (ref.contact_force[:, 0, 1] > 0) & (ref.force <= f_max)


def test_compliant_grasp_reproduces_the_compliant_model_at_its_own_force(gripper, table, nominal) -> None:
    """Full-contact rows of an independent compliant sweep: F = the model's force gives its contact
    forces.  atol 1 mN: linear interpolation between the table's 2 um rows (measured 0.07 mN)."""
    ref, full = _reference(nominal, K_DISK, table)
    grasp = compliant_grasp(gripper, D, K_DISK, table.x_lock, float(ref.force[full].max()))
    fp, fd = grasp.at_force(ref.force[full])
    np.testing.assert_allclose(fp, ref.contact_force[full, 0, 0], atol=1e-3)
    np.testing.assert_allclose(fd, ref.contact_force[full, 0, 1], atol=1e-3)
    # the distal touch is the first row, with no distal force, before the rigid lock (proximal indentation)
    assert grasp.distal[0] == 0.0 and grasp.x[0] < table.x_lock


def test_hinges_and_disk_stiffer_alike_scale_every_force(gripper, table, nominal) -> None:
    """Hinges x1.2 on a disk of 1.2 K answer with 1.2x every force at the same X: the nominal table at
    K and scale 1.2 reproduces that model (atol 1 mN: interpolation, as above; measured 0.08 mN)."""
    ref, full = _reference(scale_hinge_stiffness(nominal, 1.2), 1.2 * K_DISK, table, f_max=6.0)
    grasp = compliant_grasp(gripper, D, K_DISK, table.x_lock, float(ref.force[full].max()) / 1.2)
    fp, fd = grasp.at_force(ref.force[full], 1.2)
    np.testing.assert_allclose(fp, ref.contact_force[full, 0, 0], atol=1e-3)
    np.testing.assert_allclose(fd, ref.contact_force[full, 0, 1], atol=1e-3)
    np.testing.assert_allclose(grasp.position(ref.force[full], 1.2), ref.x[full], atol=1e-6)


def test_estimate_on_a_compliant_disk(gripper, table, nominal) -> None:
    """estimate_contact_forces with contact_stiffness = the disk's reproduces the compliant model
    (atol 1 mN, interpolation); the rigid lock misses its proximal force by more than 5 mN there
    (measured 14 mN: the compliance is what this path corrects, so the test can fail)."""
    ref, full = _reference(nominal, K_DISK, table)
    pose = np.full(int(full.sum()), Pose.FULL_CONTACT)
    est = estimate_contact_forces(ref.x[full], ref.force[full], 0.0, D, gripper, pose=pose, contact_stiffness=K_DISK)
    np.testing.assert_allclose(est.proximal, ref.contact_force[full, 0, 0], atol=1e-3)
    np.testing.assert_allclose(est.distal, ref.contact_force[full, 0, 1], atol=1e-3)
    rigid = estimate_contact_forces(ref.x[full], ref.force[full], 0.0, D, gripper, pose=pose)
    assert np.max(np.abs(rigid.proximal - ref.contact_force[full, 0, 0])) > 5e-3
    # the stiffness's uncertainty reaches the stated sigma
    wide = estimate_contact_forces(ref.x[full], ref.force[full], 0.0, D, gripper, pose=pose, contact_stiffness=K_DISK,
                                   contact_stiffness_sigma=0.3 * K_DISK)
    assert np.all(wide.proximal_sigma > 0) and np.all(est.proximal_sigma == 0)


def _branch(nominal, table, stiffness: float, noise: float, seed: int = 3):
    """A clamping pass sampled in time through the lock on a compliant disk: X(t) of the model plus
    encoder-like noise, F^ = the model's force (what lock_from_branch and the stiffness fit see)."""
    ref, _ = _reference(nominal, stiffness, table, f_max=np.inf)
    t = np.linspace(0.0, 1.0, 3000)
    force = np.interp(t, [0.0, 1.0], [float(ref.force[0]), 4.5])  # F^ rises steadily in time
    x = np.interp(force, ref.force, ref.x) + noise * np.random.default_rng(seed).standard_normal(t.size)
    return x, force, np.ones(t.size, dtype=np.int64)


def test_lock_from_branch_finds_the_kink_not_the_late_onset(nominal, table, gripper) -> None:
    """An onset detected 20 um of X late reads F^ ~0.5 N beyond the lock; the kink of X(F^) is within
    10 mN of the model's distal touch (measured 2 mN with 1 um noise; the onset sample is 0.74 N off)."""
    x, force, path = _branch(nominal, table, K_DISK, 1.0e-6)
    touch = compliant_grasp(gripper, D, K_DISK, table.x_lock, 4.5)
    late = int(np.argmax(x > touch.x[0] + 20e-6))
    assert force[late] - touch.force[0] > 0.3  # the onset sample is far off: the test can fail
    xk, fk, sk = lock_from_branch(x, force, path, late, window=0.2 * MM, force_sigma=0.01)
    assert fk == pytest.approx(touch.force[0], abs=0.01)
    assert xk == pytest.approx(touch.x[0], abs=3e-6)
    assert sk >= 0.01  # F^'s own sigma is kept
    with pytest.raises(InputError, match="index must be a sample"):
        lock_from_branch(x, force, path, x.size, window=0.2 * MM)


def test_contact_stiffness_from_branch_recovers_the_disk(nominal, table, gripper) -> None:
    """The fit recovers the disk stiffness from X(F^) with 1 um noise within 3 % (measured 0.3 %), and
    its stated sigma is not zero; a branch with less than 0.3 N of rise gives None (rigid)."""
    for k in (1.5e4, 6.0e4):
        x, force, path = _branch(nominal, table, k, 1.0e-6)
        touch = compliant_grasp(gripper, D, k, table.x_lock, 4.5)
        start = int(np.argmax(force >= touch.force[0]))
        fitted = contact_stiffness_from_branch(x, force, path, start, D, gripper)
        assert fitted is not None
        assert fitted[0] == pytest.approx(k, rel=0.03)
        assert fitted[1] > 0
    short = contact_stiffness_from_branch(x[:start + 5], force[:start + 5], path[:start + 5], start, D, gripper)
    assert short is None


def test_hinge_scale_from_the_compliant_touch(gripper, table, nominal) -> None:
    """On a compliant disk the distal phalanx touches at the compliant model's force, not the rigid
    lock's: with contact_stiffness the hinge factor of a x1.2 gripper comes back within 0.3 % (measured
    0.01 %; against the rigid lock 0.8 % low, so the test can fail)."""
    stiff = scale_hinge_stiffness(nominal, 1.2)
    touch = compliant_grasp(GripperModel(stiff), D, 1.2 * K_DISK, table.x_lock, 3.0)
    scale, _ = hinge_scale_from_lock(float(touch.force[0]), 0.0, D, gripper, contact_stiffness=1.2 * K_DISK)
    assert scale == pytest.approx(1.2, rel=0.003)


def test_the_releasing_pass_cancels_a_drift_in_time(nominal, table, gripper) -> None:
    """A creep-like drift of X in time (10 um/s) over a clamping pass and the releasing pass after it:
    the clamping pass alone makes the disk look softer (measured 26.4e3 against 30e3 N/m, with a
    stated sigma of 20 N/m that does not cover it); with the releasing pass (pose given) the fit is
    within 2 % (measured 0.2 %) and its sigma, which holds half the two passes' spread, covers the
    clamping-only error."""
    ref, _ = _reference(nominal, K_DISK, table, f_max=np.inf)
    t = np.linspace(0.0, 2.0, 6000)
    force = np.interp(t, [0.0, 1.0, 2.0], [float(ref.force[0]), 4.5, float(ref.force[0])])
    x = np.interp(force, ref.force, ref.x) + 10e-6 * t + 1e-6 * np.random.default_rng(3).standard_normal(t.size)
    path = np.where(t <= 1.0, 1, -1)
    touch = compliant_grasp(gripper, D, K_DISK, table.x_lock, 4.5)
    pose = np.where(force >= touch.force[0], Pose.FULL_CONTACT, Pose.HALF_CONTACT)
    start = int(np.argmax(force >= touch.force[0]))
    alone = contact_stiffness_from_branch(x, force, path, start, D, gripper)
    joint = contact_stiffness_from_branch(x, force, path, start, D, gripper, pose=pose)
    assert alone is not None and joint is not None
    assert abs(alone[0] - K_DISK) > 0.05 * K_DISK  # the drift matters: the test can fail
    assert joint[0] == pytest.approx(K_DISK, rel=0.02)
    assert joint[1] >= 0.5 * abs(alone[0] - K_DISK)


def test_the_locked_drift_weight_is_measured(nominal, table, gripper) -> None:
    """A locked grasp whose X drifts by w = 0.15 of a relaxation offset s(t) (150 um/s of s): given s,
    the branch fit returns w within 0.01 (1 um white noise over 6000 samples: measured 1e-4) with a
    sigma that is not zero, and the disk within 2 % (measured 0.2 %); without s the clamping pass alone
    misjudges the disk by more than 5 % (measured 23e3 N/m: the test can fail)."""
    ref, _ = _reference(nominal, K_DISK, table, f_max=np.inf)
    t = np.linspace(0.0, 2.0, 6000)
    force = np.interp(t, [0.0, 1.0, 2.0], [float(ref.force[0]), 4.5, float(ref.force[0])])
    s = 150e-6 * t
    x = np.interp(force, ref.force, ref.x) + 0.15 * s + 1e-6 * np.random.default_rng(4).standard_normal(t.size)
    path = np.where(t <= 1.0, 1, -1)
    touch = compliant_grasp(gripper, D, K_DISK, table.x_lock, 4.5)
    pose = np.where(force >= touch.force[0], Pose.FULL_CONTACT, Pose.HALF_CONTACT)
    start = int(np.argmax(force >= touch.force[0]))
    fit = fit_full_contact_branch(x, force, path, start, D, gripper, pose=pose, drift=s, drift_at_onset=0.0)
    assert fit is not None
    assert fit.drift_weight == pytest.approx(0.15, abs=0.01)
    assert fit.drift_weight_sigma > 0
    assert fit.stiffness == pytest.approx(K_DISK, rel=0.02)
    alone = contact_stiffness_from_branch(x, force, path, start, D, gripper)
    assert alone is not None and abs(alone[0] - K_DISK) > 0.05 * K_DISK


def test_the_frame_of_a_lagging_finger_enters_the_sigma(gripper, table) -> None:
    """With a lagging finger, a measured lock that sits where the onset alignment puts the model's
    lock adds nothing to the sigma (the two frames agree); one 50 um off adds the difference of the
    lagging finger's two shares (its half-contact stiffness times 50 um, > 1 mN), and leaves the
    estimate itself unchanged."""
    x = np.array([table.x_lock + 0.02 * MM, table.x_lock + 0.05 * MM])
    f = np.array([3.0, 3.5])
    pose = np.full(2, Pose.FULL_CONTACT)
    kw = dict(pose=pose, finger_delay=0.8 * MM, onset_x=table.x_touch)
    base = estimate_contact_forces(x, f, 0.01, D, gripper, **kw)
    same = estimate_contact_forces(x, f, 0.01, D, gripper, lock_x=table.x_lock, **kw)
    off = estimate_contact_forces(x, f, 0.01, D, gripper, lock_x=table.x_lock + 0.05 * MM, **kw)
    np.testing.assert_allclose(same.distal_sigma, base.distal_sigma, rtol=1e-12)
    np.testing.assert_allclose(off.distal, base.distal, rtol=1e-12)
    share = np.abs(table.lagging_finger_force(x, 0.8 * MM) - table.lagging_finger_force(x - 0.05 * MM, 0.8 * MM))
    assert np.all(share > 1e-3)
    assert np.all(off.distal_sigma > base.distal_sigma)


def test_the_frame_shift_moves_the_lagging_finger_in_full_contact_only(gripper, table) -> None:
    """frame_shift subtracts from X where the lagging finger's share is read: full-contact samples
    then equal the estimate at X - shift (to round-off), a half-contact sample is unchanged, and a
    frame sigma of 20 um raises the full-contact sigma (the share's half-contact stiffness times it)."""
    x = np.array([table.x_touch + 0.5 * MM, table.x_lock + 0.02 * MM, table.x_lock + 0.05 * MM])
    f = np.array([1.5, 3.0, 3.5])
    pose = np.array([Pose.HALF_CONTACT, Pose.FULL_CONTACT, Pose.FULL_CONTACT])
    kw = dict(pose=pose, finger_delay=0.8 * MM, onset_x=table.x_touch)
    shift = np.full(3, 0.05 * MM)
    moved = estimate_contact_forces(x, f, 0.01, D, gripper, frame_shift=shift, **kw)
    plain = estimate_contact_forces(x, f, 0.01, D, gripper, **kw)
    back = estimate_contact_forces(x - shift, f, 0.01, D, gripper, **kw)
    np.testing.assert_allclose(moved.distal[1:], back.distal[1:], rtol=1e-12)
    assert moved.proximal[0] == plain.proximal[0]
    assert np.all(np.abs(moved.distal[1:] - plain.distal[1:]) > 1e-3)
    wide = estimate_contact_forces(x, f, 0.01, D, gripper, frame_shift=shift, frame_shift_sigma=0.02 * MM, **kw)
    assert np.all(wide.distal_sigma[1:] > moved.distal_sigma[1:])
    assert wide.proximal_sigma[0] == moved.proximal_sigma[0]



def _rotated_finger_at_the_touch(nominal, gripper, d: float, k: float):
    """The two-finger model with the left finger rotated to touch 0.78 mm later (the twin's cause of the
    lag) on a disk of diameter ``d`` [m] and stiffness ``k`` [N/m]: the model, the nominal table, the lag
    [m], and X [m] and F [N] at the right finger's distal touch (the gap's zero between rows)."""
    from sensgrip.twin import finger_rotation_for_onset_delay, rotate_finger

    both = GripperModel(nominal, left=rotate_finger(nominal, finger_rotation_for_onset_delay(nominal, 92 * MM, 0.78 * MM)))
    tab = contact_force_table(gripper, d)
    early = both.sweep(np.linspace(tab.x_touch - 0.05 * MM, tab.x_touch + 1.0 * MM, 211), Disk(d, stiffness=k),
                       symmetric=False)
    cf = early.contact_force
    delay = float(early.x[np.flatnonzero(cf[:, 1, 0] > 0)[0]] - early.x[np.flatnonzero(cf[:, 0, 0] > 0)[0]])
    near = both.sweep(np.linspace(tab.x_lock - 0.05 * MM, tab.x_lock + 0.01 * MM, 61), Disk(d, stiffness=k),
                      symmetric=False)
    j = int(np.flatnonzero(near.contact_force[:, 0, 1] > 0)[0])
    gap = near.gap[:, 0, 1]
    t = float(gap[j - 1] / (gap[j - 1] - gap[j]))
    x_touch = float(near.x[j - 1] + t * (near.x[j] - near.x[j - 1]))
    f_touch = float(near.force[j - 1] + t * (near.force[j] - near.force[j - 1]))
    return both, tab, delay, x_touch, f_touch


def test_the_lagging_share_sigma_is_the_approximations_error_on_a_rotated_finger(nominal, gripper) -> None:
    """LAGGING_SHARE_REL_SIGMA against its source: the two-finger model with the left finger rotated to
    touch 0.78 mm later (the twin's cause of the lag) on a 93 mm disk of 2.5e4 N/m.  At the right
    finger's distal touch the modelled share of the lagging finger is low by 0.5-1 sigma (measured
    1.4 %: the rotated finger's own free closing force is above the nominal one's); a factor on the
    share moves the hinge factor read there the other way (a larger share leaves less to the leading
    finger's hinges)."""
    from sensgrip.estimation.contact_forces import LAGGING_SHARE_REL_SIGMA

    d, k = 93.0 * MM, 2.5e4
    _, tab, delay, x_touch, f_touch = _rotated_finger_at_the_touch(nominal, gripper, d, k)
    half = 0.5 * float(compliant_grasp(gripper, d, k, tab.x_lock, 3.0).force[0])  # the leading finger's share
    true_share = f_touch - half
    model_share = float(tab.lagging_finger_force(np.array([x_touch]), delay)[0])
    low = (true_share - model_share) / true_share
    assert 0.5 * LAGGING_SHARE_REL_SIGMA <= low <= LAGGING_SHARE_REL_SIGMA
    kw = dict(finger_delay=delay, position_at_lock=x_touch, contact_stiffness=k)
    s1, _ = hinge_scale_from_lock(f_touch, 0.0, d, gripper, **kw)
    s2, _ = hinge_scale_from_lock(f_touch, 0.0, d, gripper, lagging_share_factor=1.0 + low, **kw)
    assert s1 > 1.0 + 0.5 * low * model_share / (half + model_share)  # the share's error biases the factor high
    assert s2 == pytest.approx(1.0, abs=2e-3)  # the corrected share gives the model's own factor back


def test_drift_and_frame_shift_inputs_are_checked(gripper, table) -> None:
    """A drift or a frame shift of another length than the log, or a negative frame sigma, is refused
    with a message naming it."""
    x = np.linspace(table.x_lock, table.x_lock + 0.1 * MM, 20)
    f = np.linspace(3.0, 4.0, 20)
    path = np.ones(20, dtype=np.int64)
    with pytest.raises(InputError, match="drift"):
        fit_full_contact_branch(x, f, path, 0, D, gripper, drift=np.zeros(5))
    pose = np.full(20, Pose.FULL_CONTACT)
    with pytest.raises(InputError, match="frame_shift"):
        estimate_contact_forces(x, f, 0.01, D, gripper, pose=pose, frame_shift=np.zeros(3))
    with pytest.raises(InputError, match="frame_shift_sigma must be non-negative"):
        estimate_contact_forces(x, f, 0.01, D, gripper, pose=pose, frame_shift=np.zeros(20),
                                frame_shift_sigma=-np.ones(20))
    with pytest.raises(InputError, match="lagging_share_factor"):
        estimate_contact_forces(x, f, 0.01, D, gripper, pose=pose, lagging_share_factor=0.0)
    from sensgrip.estimation.analyze import contact_forces_along

    with pytest.raises(InputError, match="drift needs drift_at_onset"):
        contact_forces_along(x, f, np.full(20, 0.01), pose, path, gripper, D, 0.0, onset_x=None, full_index=0,
                             finger_delay=0.0, interval=0.2 * MM, drift=np.zeros(20))


@pytest.mark.parametrize("stiffness", [2.5e4, 3.14e4, 3.75e4])
def test_the_compliant_touch_does_not_depend_on_the_sweeps_grid(monkeypatch, gripper, stiffness):
    """The distal touch's X, force and proximal force were read off the chord between the rows either
    side of it, across the kink the distal contact's stiffness makes: the hinge factor read at a
    symmetric 93 mm lock moved by 0.5 % with the disk's stiffness and the row count (1.1935 at
    3.14e4 N/m on 161 rows, 1.1994 on 1281), the proximal contact force by ~1.5 %.  Read from the
    half-contact side, the touch is the same on 161 and 1281 rows."""
    import sensgrip.estimation.contact_forces as cf

    d = 93.0 * MM
    table93 = contact_force_table(gripper, d)
    rows = {}
    for n in (cf.COMPLIANT_POINTS, 8 * (cf.COMPLIANT_POINTS - 1) + 1):
        monkeypatch.setattr(cf, "COMPLIANT_POINTS", n)
        g = compliant_grasp(gripper, d, stiffness, table93.x_lock, table93.force_lock)
        rows[n] = (g.x[0], g.force[0], g.proximal[0])
    coarse, fine = rows.values()
    # the extrapolation's error is the curvature of the half-contact branch over one 5 um row, squared:
    # ~1e-8 m in X and ~1e-5 of the force (the chord's error was up to 3e-3 of the force)
    assert coarse[0] == pytest.approx(fine[0], abs=0.05e-6)
    assert coarse[1] == pytest.approx(fine[1], rel=5e-5)
    assert coarse[2] == pytest.approx(fine[2], rel=2e-4)


def test_the_free_path_s_factor_corrects_the_lagging_share_on_a_compliant_disk(nominal, gripper) -> None:
    """The setting of the test above with the lagging finger's free part from the pair's free path
    (``lagging_free_scale`` = the pair's free closing force over the nominal one's, 1.022): the share at
    the right finger's distal touch is then within 1 % (measured 0.8 % high: in contact the rotated
    finger keeps less than all of its free excess), where the nominal share is 1.4 % low, and the hinge
    factor read there within 1 % of the model's own (measured -0.75 %, the nominal share's +0.68 %: on
    the compliant disk the measured free part over-corrects the factor about as much as the nominal
    share under-corrected it; on the rigid disk +0.9 % becomes -0.3 %, test_contact_forces.py)."""
    from sensgrip.twin import finger_rotation_for_onset_delay, rotate_finger

    d, k = 93.0 * MM, 2.5e4
    both, tab, delay, x_touch, f_touch = _rotated_finger_at_the_touch(nominal, gripper, d, k)
    half = 0.5 * float(compliant_grasp(gripper, d, k, tab.x_lock, 3.0).force[0])
    free = both.sweep(np.linspace(0.0, 10.0 * MM, 401))
    xs = np.linspace(0.2 * MM, 1.5 * MM, 30)  # before the touch
    g = float(np.mean(np.interp(xs, free.x, free.force) / np.interp(xs, tab.x_free, tab.force_free)))
    true_share = f_touch - half
    model_share = float(tab.lagging_finger_force(np.array([x_touch]), delay, 1.0, g)[0])
    assert abs(model_share - true_share) / true_share < 0.01
    nominal_share = float(tab.lagging_finger_force(np.array([x_touch]), delay)[0])
    assert abs(model_share - true_share) < abs(nominal_share - true_share)
    kw = dict(finger_delay=delay, position_at_lock=x_touch, contact_stiffness=k)
    nominal_scale, _ = hinge_scale_from_lock(f_touch, 0.0, d, gripper, **kw)
    scale, _ = hinge_scale_from_lock(f_touch, 0.0, d, gripper, lagging_free_scale=g, **kw)
    assert nominal_scale > 1.006  # the bias this corrects: the test can fail
    assert scale == pytest.approx(1.0, abs=0.01)


def test_a_compliant_touch_on_a_sweep_row_starts_the_table_there(gripper) -> None:
    """The stress twin's 93 mm grasp of seed 2 (the analysis's own arguments): the distal gap of one row
    of the sweep is -5e-11 m, the touch found from the rows before it falls on that row, and the table
    used to start with two equal forces and be refused, so the rigid lock served and the proximal force
    read 12 % low.  Now the row is the touch: the table starts at zero distal force and rises."""
    grasp = compliant_grasp(gripper, 0.09298413000626872, 25042.929014263522, 0.004601131681974636,
                            5.468658647442195)
    assert grasp.distal[0] == 0.0 and grasp.distal[1] > 0.0
    assert np.all(np.diff(grasp.force) > 0) and np.all(np.diff(grasp.x) > 0)
    assert grasp.force[-1] >= 5.468658647442195
