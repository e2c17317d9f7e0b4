"""Pose segmentation on analytic F(X) paths: onsets, latched poses, the open-end stiffening trap."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import median_filter

from sensgrip.errors import InputError
from sensgrip.estimation.pose import (
    _SCAN_BLOCK,
    CONTACT_THRESHOLD,
    ContactOnset,
    Path,
    Pose,
    detect_contact,
    detect_contact_onsets,
    _running_median,
    label_paths,
)

RATE = 1000.0  # [Hz]


def _sweep(x_lo=-2e-3, x_hi=6e-3, n=10_000):
    """One closing pass then one opening pass (a triangle in X), t at 1 kHz."""
    up = np.linspace(x_lo, x_hi, n)
    x = np.r_[up, up[::-1][1:]]
    return np.arange(x.size) / RATE, x


def _force(x, *, k_free=200.0, onsets=(2e-3, 2.8e-3), jumps=(300.0, 150.0), k_open=0.0, full=None):
    """Free slope k_free (+ stiffening towards the open end), hinges at the onsets, optional blocked end."""
    f = k_free * x + 0.5 * k_open * np.minimum(x + 1e-3, 0.0) ** 2 / 1e-3  # slope k_free - k_open (x+1mm)/1mm below -1 mm
    for xo, dk in zip(onsets, jumps, strict=True):
        f = f + dk * np.maximum(x - xo, 0.0)
    if full is not None:
        f = f + 2e4 * np.maximum(x - full, 0.0)
    return f


@pytest.mark.parametrize("method", ["breakpoint", "threshold"])
def test_onsets_on_both_paths_of_a_two_finger_grasp(method):
    """Kinks at 2.0 mm (+300 N/m, first finger) and 2.8 mm (+150 N/m, second): half contact at 2.0 mm."""
    t, x = _sweep()
    rng = np.random.default_rng(4)
    f = _force(x) + rng.normal(0.0, 2e-3, x.size)
    res = detect_contact_onsets(t, f, x, method=method)
    for path in (Path.CLAMPING, Path.RELEASING):
        onset = res.onset(Pose.HALF_CONTACT, path)
        assert isinstance(onset, ContactOnset)
        # breakpoint: located by least squares to a few um; threshold: eq 21 crosses 400 N/m where
        # 2/3 of its 0.2 mm window lies past the kink, i.e. 0.033 mm late, within its sigma of 0.058 mm
        tol = 0.02e-3 if method == "breakpoint" else 0.06e-3
        assert onset.x == pytest.approx(2.0e-3, abs=tol)
        assert onset.uncertainty > 0.0
    assert res.onset(Pose.FULL_CONTACT, Path.CLAMPING) is None  # no distal contact in this grasp
    assert np.all(res.pose[x < 1.9e-3] == Pose.NO_CONTACT) and np.all(res.pose[x > 2.1e-3] == Pose.HALF_CONTACT)
    if method == "breakpoint":
        region = res.transition_regions[0]
        assert (region.x_start, region.x_end) == pytest.approx((2.0e-3, 2.8e-3), abs=0.03e-3)  # Table 5 region I



def _two_legs(x_start: float, x_top: float, x_end: float, n: int = 8_000) -> tuple[np.ndarray, np.ndarray]:
    """A closing pass from x_start to x_top and an opening one to x_end, t at 1 kHz."""
    x = np.r_[np.linspace(x_start, x_top, n), np.linspace(x_top, x_end, n)[1:]]
    return np.arange(x.size) / RATE, x


def test_a_release_that_ends_below_the_grasps_start_keeps_the_clamping_onset():
    """A robot opens wider than it started (0 -> 6 -> -2 mm): the clamping pass does not start at the log's
    open end, but the release shows it started free of contact (its lift-off at 2.0 mm lies above 0 mm), so it
    is searched; before, the clamping onset (the diameter's) was lost without a word."""
    t, x = _two_legs(0.0, 6e-3, -2e-3)
    f = _force(x) + np.random.default_rng(4).normal(0.0, 2e-3, x.size)
    res = detect_contact_onsets(t, f, x)
    for path in (Path.CLAMPING, Path.RELEASING):
        onset = res.onset(Pose.HALF_CONTACT, path)
        assert onset is not None and onset.x == pytest.approx(2.0e-3, abs=0.02e-3)  # as on a whole sweep
    assert res.notes == ()
    # a log that starts in contact (2.3 mm, past the 2.0 mm touch) is not shown free by the release: its
    # first kink, the second finger's at 2.8 mm, is not read as the first touch, and a note says so
    t, x = _two_legs(2.3e-3, 6e-3, -2e-3)
    res = detect_contact_onsets(t, _force(x) + np.random.default_rng(4).normal(0.0, 2e-3, x.size), x)
    assert res.onset(Pose.HALF_CONTACT, Path.CLAMPING) is None
    assert res.onset(Pose.HALF_CONTACT, Path.RELEASING).x == pytest.approx(2.0e-3, abs=0.02e-3)
    assert len(res.notes) == 1 and res.notes[0].startswith("no clamping onset searched: the clamping pass")


def test_a_log_that_ends_during_the_release():
    """Logging stops while the gripper opens (-2 -> 6 -> x_end mm): past the lift-off by more than a window the
    releasing pass is searched; short of it, a note says the releasing path was not searched."""
    rng = np.random.default_rng(4)
    t, x = _two_legs(-2e-3, 6e-3, 1.5e-3)
    res = detect_contact_onsets(t, _force(x) + rng.normal(0.0, 2e-3, x.size), x)
    onset = res.onset(Pose.HALF_CONTACT, Path.RELEASING)
    assert onset is not None and onset.x == pytest.approx(2.0e-3, abs=0.02e-3)
    assert res.notes == ()
    t, x = _two_legs(-2e-3, 6e-3, 2.5e-3)
    res = detect_contact_onsets(t, _force(x) + rng.normal(0.0, 2e-3, x.size), x)
    assert res.onset(Pose.HALF_CONTACT, Path.RELEASING) is None
    assert res.onset(Pose.HALF_CONTACT, Path.CLAMPING).x == pytest.approx(2.0e-3, abs=0.02e-3)
    assert len(res.notes) == 1 and res.notes[0].startswith("no releasing onset searched: the releasing pass")
    assert "the log ends before it reaches the open end: 2.500 mm against -2.000 mm" in res.notes[0]

def test_full_contact_at_the_closed_end():
    """A blocked slider (2e4 N/m beyond 5.5 mm) is full contact; the pose latches in order."""
    t, x = _sweep()
    f = _force(x, full=5.5e-3) + np.random.default_rng(5).normal(0.0, 2e-3, x.size)
    res = detect_contact_onsets(t, f, x)
    full = res.onset(Pose.FULL_CONTACT, Path.CLAMPING)
    assert full is not None and full.x == pytest.approx(5.5e-3, abs=0.01e-3)
    assert np.all(res.pose[x > 5.6e-3] == Pose.FULL_CONTACT)


@pytest.mark.parametrize("method", ["breakpoint", "threshold"])
def test_stiffening_towards_the_open_end_is_no_contact(method):
    """The free gripper stiffens to 200 + 400 N/m at the open end (above 400 N/m, like seed 107 at -2.15 mm),
    and nothing touches: no onset, every sample NO_CONTACT."""
    t, x = _sweep(x_lo=-3e-3)
    f = _force(x, onsets=(), jumps=(), k_open=-400.0) + np.random.default_rng(6).normal(0.0, 1e-3, x.size)
    res = detect_contact_onsets(t, f, x, method=method)
    assert res.onsets == () and not res.contact_detected
    assert np.all(res.pose == Pose.NO_CONTACT)


def test_a_periodic_reading_error_growing_with_the_current_is_no_contact():
    """The encoder's coil-field error: a 0.25 mm ripple in F^(X) whose amplitude grows along the
    stroke (as the current does), on an untouched gripper.  Its slope swings near the closed end
    stood above the path's overall scatter (the twin's 70 and 74 mm grasps, never touched, all
    reported a contact there); against its own neighbourhood it is noise: no onset.  The same
    ripple on a grasp with a contact leaves that contact found within one window.
    """
    t, x = _sweep(x_lo=-2e-3, x_hi=8e-3, n=20_000)
    # 0 -> 2 mN from the open to the closed end, steeply (the current and the coil's field rise together):
    # without the local level the path's overall scatter let its swings at 6.7 mm pass as contacts
    amplitude = 2e-3 * ((x + 2e-3) / 10e-3) ** 3
    ripple = amplitude * np.sin(2 * np.pi * x / 0.25e-3)
    noise = np.random.default_rng(7).normal(0.0, 2e-4, x.size)
    res = detect_contact_onsets(t, _force(x, onsets=(), jumps=()) + ripple + noise, x, method="breakpoint")
    assert res.onsets == () and not res.contact_detected
    touched = detect_contact_onsets(t, _force(x, onsets=(2e-3,), jumps=(300.0,)) + ripple + noise, x,
                                    method="breakpoint")
    half = [o for o in touched.onsets if o.pose == Pose.HALF_CONTACT]
    assert len(half) == 2 and all(abs(o.x - 2e-3) < 0.2e-3 for o in half)


def test_half_contact_dipping_below_400_stays_half_contact():
    """After the first contact the stiffness falls back below 400 N/m (small disk): still HALF_CONTACT."""
    t, x = _sweep()
    # 200 -> 600 N/m at 2 mm, then softening by 300 N/m over the next 3 mm
    f = 200.0 * x + 400.0 * np.maximum(x - 2e-3, 0.0) - 0.5 * 300.0 * np.maximum(x - 2.2e-3, 0.0) ** 2 / 3e-3
    res = detect_contact_onsets(t, f, x, method="threshold")
    onset = res.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert onset is not None
    k_late = 600.0 - 300.0 * (5.5e-3 - 2.2e-3) / 3e-3
    assert k_late < CONTACT_THRESHOLD  # the fixture does dip below the level
    assert np.all(res.pose[x > 2.2e-3] == Pose.HALF_CONTACT)


def test_a_time_offset_does_not_move_the_onsets():
    t, x = _sweep()
    f = _force(x)
    a = detect_contact_onsets(t, f, x)
    b = detect_contact_onsets(t + 1234.5, f, x)
    assert [o.x for o in a.onsets] == [o.x for o in b.onsets]
    assert [o.t - 1234.5 for o in b.onsets] == pytest.approx([o.t for o in a.onsets])


def test_detect_contact_single_branch_and_paths():
    _, x = _sweep()
    up = x[: x.size // 2 + 1]
    assert detect_contact(_force(up), up) == pytest.approx(2.0e-3, abs=0.06e-3)
    codes = label_paths(x)
    assert set(np.unique(codes)) == {-1, 1} and codes[0] == 1 and codes[-1] == -1


def test_bad_arguments():
    t, x = _sweep()
    with pytest.raises(InputError, match=r"method must be one of"):
        detect_contact_onsets(t, x, x, method="magic")
    with pytest.raises(InputError, match=r"path must hold \+1 \(clamping\) or -1"):
        detect_contact_onsets(t, x, x, path=np.zeros(x.size, dtype=int))


def test_a_kink_just_before_a_turning_point_is_no_contact_but_a_lock_is():
    """A closed side shorter than a window counts only for a lock (FULL_CONTACT_RATIO x the free stiffness):
    a mild kink 0.15 mm before the end of a path is the command turning, a 40x rise there is a contact stop."""
    from sensgrip.estimation.pose import path_breakpoints

    x = np.linspace(0.0, 3.0e-3, 3001)
    rng = np.random.default_rng(4)
    noise = rng.normal(0.0, 2e-5, x.size)  # 20 uN: a clean F^

    def force(k_after: float) -> np.ndarray:
        kink = 2.85e-3
        return 200.0 * x + (k_after - 200.0) * np.clip(x - kink, 0.0, None) + noise

    mild, _ = path_breakpoints(force(300.0), x)
    assert mild == []
    lock, _ = path_breakpoints(force(8000.0), x)
    assert len(lock) == 1 and lock[0][0] == pytest.approx(2.85e-3, abs=10e-6)  # 2 bins of the 5 um grid



def test_a_rounded_lock_just_before_a_turning_point_is_still_a_lock():
    """A lock that rounds over 0.12 mm (the stiffness rising linearly from the half contact's 530 N/m to
    20 kN/m, as two fingers locking ~50 um apart on a compliant disk make it) with the turn 0.155 mm past
    its start: the refined kink sits inside the rounding, where the slope before it is already ~1.8 kN/m,
    so the short-closed-side rule must compare the lock with the open side's slope, not with that one
    (the default twin's seed 35, 94 mm, lost its clamping lock so)."""
    from sensgrip.estimation.pose import FULL_CONTACT_RATIO, path_breakpoints

    x_lock, ramp, end = 3.70e-3, 0.12e-3, 3.855e-3
    xg = np.linspace(0.0, end, 200_001)
    k = np.where(xg < 1.1e-3, 220.0, 530.0) + (20_000.0 - 530.0) * np.clip((xg - x_lock) / ramp, 0.0, 1.0)
    fg = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * np.diff(xg))])
    f = np.linspace(0.0, fg[-1], 20_000)  # force-driven: F^ uniform in time, X dense where it is stiff
    rng = np.random.default_rng(4)
    x = np.round((np.interp(f, fg, xg) + rng.normal(0.0, 0.3e-6, f.size)) / 1e-6) * 1e-6  # the 1 um count
    found, k_free = path_breakpoints(f + rng.normal(0.0, 1e-3, f.size), x)
    locks = [bp for bp in found if bp[3] > FULL_CONTACT_RATIO * k_free]
    assert len(locks) == 1
    # within the rounding: the hinge model has one kink for a 0.12 mm rise (lock_on_force refines it)
    assert x_lock <= locks[0][0] <= x_lock + ramp

def _force_driven_grasp(*, x_lock=5.5e-3, k_lock=2.0e4, f_over=0.3, noise=0.2e-6, seed=7):
    """A current-driven grasp: F^ rises and falls linearly in time (a triangle), X answers.

    X(F) is free (200 N/m) to 2 mm, half contact (600 N/m) to ``x_lock``, then locked (``k_lock``)
    for ``f_over`` newtons more: the slider moves only f_over / k_lock (15 um) past the lock while
    F^ keeps rising, as on the twin (10-20 um for the last newton on 90-95 mm disks).  X read with white noise and the 1 um count.
    """
    f_half = 200.0 * 2e-3
    f_lock = f_half + 600.0 * (x_lock - 2e-3)
    f_top = f_lock + f_over
    f_lo = -0.4
    up = np.linspace(f_lo, f_top, 12_000)
    f = np.r_[up, up[::-1][1:]]
    x = np.where(f < f_half, f / 200.0, 2e-3 + (f - f_half) / 600.0)
    x = np.where(f > f_lock, x_lock + (f - f_lock) / k_lock, x)
    rng = np.random.default_rng(seed)
    x_read = np.round((x + rng.normal(0.0, noise, x.size)) / 1e-6) * 1e-6
    return np.arange(f.size) / RATE, f, x_read


def test_lock_on_force_locates_the_lock_on_x_of_f():
    """Past the lock the slider moves 15 um while F^ rises 0.3 N: F^(X) holds 3 displacement bins there,
    fewer than the hinge fit's MIN_SEGMENT_BINS, so located on F^(X) alone the lock sits tens of um
    short; on X(F^) it is within one 5 um bin, and its sigma covers the error."""
    from sensgrip.estimation.pose import BIN_STEP, lock_on_force, path_breakpoints

    t, f, x = _force_driven_grasp()
    up = slice(0, int(np.argmax(x)) + 1)
    bps, _ = path_breakpoints(f[up], x[up])
    on_f_of_x = bps[-1]
    assert abs(on_f_of_x[0] - 5.5e-3) > 4.0 * BIN_STEP  # the fault the refinement is for
    x_lock, sigma, k0, k1 = lock_on_force(f[up], x[up], on_f_of_x)
    assert abs(x_lock - 5.5e-3) <= BIN_STEP  # one bin of the grid
    assert abs(x_lock - 5.5e-3) <= 3.0 * sigma  # a stated sigma that covers it
    assert (k0, k1) == (on_f_of_x[2], on_f_of_x[3])  # the stiffnesses are kept


def test_a_lock_is_located_on_x_of_f_where_the_slider_stands():
    """detect_contact_onsets names the lock on X(F^) (lock_on_force): within one 5 um bin on both paths."""
    from sensgrip.estimation.pose import BIN_STEP

    t, f, x = _force_driven_grasp()
    res = detect_contact_onsets(t, f, x)
    full = res.onset(Pose.FULL_CONTACT, Path.CLAMPING)
    assert full is not None
    err = abs(full.x - 5.5e-3)
    assert err <= BIN_STEP  # one bin of the grid
    assert err <= 3.0 * full.uncertainty  # a stated sigma that covers it
    # the half-contact onset is not touched by the refinement: a kink on F^(X), to a few um
    assert res.onset(Pose.HALF_CONTACT, Path.CLAMPING).x == pytest.approx(2e-3, abs=BIN_STEP)
    releasing = res.onset(Pose.FULL_CONTACT, Path.RELEASING)
    assert releasing is not None and abs(releasing.x - 5.5e-3) <= BIN_STEP


def test_lock_on_force_grids_f_hat_on_the_approach_it_reads():
    from sensgrip.estimation.pose import BIN_STEP, lock_on_force

    t, f, x = _force_driven_grasp()
    up = slice(0, int(np.argmax(x)) + 1)
    # a first location 20 um short of the true 5.5 mm lock, as F^(X)'s few closed-side bins leave it, whose
    # stiffness before the kink (the hinge fit's local slope, which an encoder ripple can swing negative)
    # is -50 N/m: the grid is the approach's own line (600 N/m here), so the lock is refined all the same,
    # within one 5 um bin, and the stated stiffnesses pass through
    x_lock, sigma, k0, k1 = lock_on_force(f[up], x[up], (5.48e-3, 2e-6, -50.0, 2e4))
    assert abs(x_lock - 5.5e-3) <= BIN_STEP and abs(x_lock - 5.5e-3) <= 2.0 * sigma and (k0, k1) == (-50.0, 2e4)
    with pytest.raises(InputError, match=r"lock_on_force: breakpoint must be 4 finite numbers"):
        lock_on_force(f[up], x[up], (5.5e-3, float("nan"), 600.0, 2e4))


def test_a_systematic_onset_error_is_not_averaged_over_passes():
    """Seven identical passes (a tiled log) repeat the one pass's error exactly: pass-to-pass averaging
    must not shrink the stated 1-sigma below the detector's systematic ONSET_SYSTEMATIC_SIGMA (it
    used to fall as 1/sqrt(passes)), and the onset itself is the one pass's."""
    from sensgrip.estimation.pose import ONSET_SYSTEMATIC_SIGMA

    t1, x1 = _sweep()
    f1 = _force(x1) + np.random.default_rng(8).normal(0.0, 2e-3, x1.size)
    one = detect_contact_onsets(t1, f1, x1).onset(Pose.HALF_CONTACT, Path.CLAMPING)
    x7, f7 = np.tile(x1, 7), np.tile(f1, 7)
    seven = detect_contact_onsets(np.arange(x7.size) / RATE, f7, x7).onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert seven.x == pytest.approx(one.x, abs=1e-12)  # the same pass seven times: the same location
    assert one.uncertainty >= ONSET_SYSTEMATIC_SIGMA
    # the statistical part falls by sqrt(7), the systematic one stays: at least the systematic, and
    # no more than sqrt(7) below the one pass's (rounding of the quadrature sum: 1e-12 m)
    assert seven.uncertainty >= ONSET_SYSTEMATIC_SIGMA - 1e-12
    assert seven.uncertainty >= one.uncertainty / np.sqrt(7.0) - 1e-12


def test_a_lock_whose_approach_does_not_rise_stays_on_f_of_x():
    """A releasing-like lock: F^ flat (+-5 mN of noise) over the 0.2 mm approach, then 2e4 N/m.  A
    breakpoint stating 10 N/m before it (2 mN over the window, below twice the 5 mN scatter) gives
    F^ nothing to order the approach by: lock_on_force keeps the F^(X) location with
    UNREFINED_LOCK_SIGMA (three such twin locks came out up to 44 um off when refined)."""
    from sensgrip.estimation.pose import LOCK_APPROACH_RISE, UNREFINED_LOCK_SIGMA, lock_on_force

    x = np.linspace(5.2e-3, 5.55e-3, 20_000)
    f = 2.0 + 2e4 * np.maximum(x - 5.5e-3, 0.0) + np.random.default_rng(9).normal(0.0, 5e-3, x.size)
    bp = (5.5e-3, 1.4e-6, 10.0, 2e4)
    assert 10.0 * 0.2e-3 < LOCK_APPROACH_RISE * 5e-3  # the case the rule is for
    assert lock_on_force(f, x, bp) == (5.5e-3, UNREFINED_LOCK_SIGMA, 10.0, 2e4)
    wide = (5.5e-3, 30e-6, 10.0, 2e4)
    assert lock_on_force(f, x, wide) == wide  # a wider profile stands


def test_running_median_is_scipys_median_filter():
    """The glitch filter of label_paths (min/max network, block by block) against
    scipy.ndimage.median_filter(size=5, mode="nearest"): a median selects one of the samples, so the
    two must agree exactly, at the log's ends, across block boundaries and with ties (quantised X)."""
    rng = np.random.default_rng(5)
    for n in (1, 4, 5, 6, 1000, _SCAN_BLOCK - 1, _SCAN_BLOCK + 2, 2 * _SCAN_BLOCK + 7):
        x = np.round(rng.normal(0.0, 1e-3, n), 5)  # ties, as the 1 um encoder's counts give
        np.testing.assert_array_equal(_running_median(x, 5), median_filter(x, size=5, mode="nearest"))
    x = rng.normal(size=50)
    np.testing.assert_array_equal(_running_median(x, 3), median_filter(x, size=3, mode="nearest"))


def test_a_transition_width_carries_both_ends_sigma():
    """Region I's width (the fingers' lag, Table 5) has two located ends: its sigma is the first touch's
    and the region end's in quadrature (exact arithmetic: 1e-15 m of rounding), for the pose and path asked
    and no other; no region, no width."""
    from sensgrip.estimation.pose import PoseResult, TransitionRegion

    codes = np.zeros(4, dtype=np.int64)
    onsets = (ContactOnset(Pose.HALF_CONTACT, Path.CLAMPING, 2.0e-3, 1.0, 3e-6, 1, "breakpoint"),
              ContactOnset(Pose.HALF_CONTACT, Path.RELEASING, 2.5e-3, 9.0, 8e-6, 3, "breakpoint"))
    regions = (TransitionRegion(Pose.HALF_CONTACT, Path.CLAMPING, 2.0e-3, 2.8e-3, 4e-6),
               TransitionRegion(Pose.HALF_CONTACT, Path.RELEASING, 2.5e-3, 3.1e-3, 6e-6))
    result = PoseResult(onsets, codes, codes, regions, "breakpoint")
    width, sigma = result.transition_width(Pose.HALF_CONTACT, Path.CLAMPING)
    assert width == pytest.approx(0.8e-3, abs=1e-15) and sigma == pytest.approx(5e-6, abs=1e-15)
    width, sigma = result.transition_width(Pose.HALF_CONTACT, Path.RELEASING)
    assert width == pytest.approx(0.6e-3, abs=1e-15) and sigma == pytest.approx(10e-6, abs=1e-15)
    assert result.transition_width(Pose.FULL_CONTACT, Path.CLAMPING) is None
