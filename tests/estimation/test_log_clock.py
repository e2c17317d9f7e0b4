"""A log's clock: jittered / float32 stamps and gaps (sensgrip.estimation.clock, force, relaxation, analyze).

Before these tests' fix (finder F3, F5): a 300 ms logger dropout over the first touch put the onset
at the first sample after the gap, 0.165 mm late at +-35 um, with no note naming the gap; with a
``--frf`` calibration any gap (40 ms on the free path) refused the whole log with a message naming
``slider_motion``; +-0.2 ms jittered or float32 time stamps were refused with ``--frf`` and, without
it, lost the relaxation fit (the diameter fell back from the distal onset to the proximal one, its
sigma 38 -> 119 um).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import InputError
from sensgrip.estimation.analyze import analyze, analyze_arrays
from sensgrip.estimation.calibration_file import dynamics_from_chirp
from sensgrip.estimation.clock import STAMP_TOLERANCE, fit_log_clock
from sensgrip.estimation.force import slider_motion
from sensgrip.estimation.pose import Path, Pose
from sensgrip.estimation.relaxation import lowpass_zero_state
from sensgrip.experiments import Chirp, run
from sensgrip.mechanics.sweep import GripperModel

DT = 1e-3  # [s] the rig's 1 kHz


def test_the_clock_tells_stray_stamps_from_missing_samples():
    """Jitter and float32 stamps are one uniform clock (recovered to well under a step); a dropout is a gap."""
    t = np.arange(30_000) * DT
    clean = fit_log_clock(t)
    assert clean.stamps == "uniform" and clean.gaps == () and clean.time is t
    rng = np.random.default_rng(0)
    jit = fit_log_clock(t + rng.uniform(-0.2e-3, 0.2e-3, t.size))
    assert jit.stamps == "jittered" and jit.gaps == ()
    # the fitted clock is the true one to ~1 us: the jitter averages over 3e4 samples (0.2 ms / sqrt(3e4))
    assert np.max(np.abs(jit.time - t)) < 2e-6
    f32 = fit_log_clock((t + 3725.0).astype(np.float32).astype(float))
    assert f32.stamps == "single precision" and "single precision" in f32.describe()
    assert np.max(np.abs(f32.time - 3725.0 - t)) < 2e-6  # a float32 step there is 0.24 ms, averaged likewise
    cut = (t > 20.2) & (t < 20.5)
    gapped = fit_log_clock((t + 3725.0).astype(np.float32).astype(float)[~cut])
    (gap,) = gapped.gaps
    assert (gap.before, gap.missing) == (20200, 299)
    assert gapped.blocks() == ((0, 20201), (20201, t.size - 299))
    assert gap.t_before == pytest.approx(3745.2, abs=1e-3)  # the stamps either side, as logged (float32)


def test_what_no_clock_fits_is_named():
    rng = np.random.default_rng(1)
    irregular = fit_log_clock(np.sort(rng.uniform(0.0, 30.0, 30_000)))
    assert "no uniform sampling" in irregular.problem
    off = np.arange(1000) * DT
    off[500] += (STAMP_TOLERANCE + 0.05) * DT  # just beyond a quarter step: the index is ambiguous
    assert "stamp 500 (t = 0.500300 s)" in fit_log_clock(off).problem
    coarse = fit_log_clock((np.arange(1000) * DT + 1.7e9).astype(np.float32).astype(float))
    assert "does not increase" in coarse.problem and "single precision, which resolves only 128 s" in coarse.problem
    with pytest.raises(InputError, match=r"^the log's time t_s is no uniform sampling: .*stage-dynamics"):
        slider_motion(off, np.zeros(off.size))


def test_the_derivatives_are_read_block_by_block_across_a_gap():
    """X = 2 mm sin(pi t) with 300 ms missing: away from the gap the filter gives the clean log's numbers
    (the same taps on the same samples, to rounding); within a half-window of it the block's end quadratic,
    within 5e-3 m/s^2 of the true x'' = -pi^2 x (the end-window fit's extrapolation bias for a sine, a
    fraction of the ~2e-2 m/s^2 signal; 1e-3 N through the 0.17 kg moving mass, below F^'s sigma)."""
    t = np.arange(10_000) * DT
    w = np.pi
    x = 2e-3 * np.sin(w * t)
    keep = ~((t > 4.0) & (t < 4.3))
    v_ref, a_ref = slider_motion(t, x)
    v, a = slider_motion(t[keep], x[keep])
    tk, xk = t[keep], x[keep]
    last = int(np.flatnonzero(tk <= 4.0)[-1])  # the last sample before the gap
    k = np.arange(tk.size)
    # samples with a whole 51-sample window inside their block (25 either side)
    far = ((k >= 25) & (k <= last - 25)) | ((k >= last + 1 + 25) & (k < tk.size - 25))
    np.testing.assert_allclose(a[far], a_ref[keep][far], rtol=0, atol=1e-12)
    np.testing.assert_allclose(v[far], v_ref[keep][far], rtol=0, atol=1e-12)
    near = ~far & (tk > 1.0) & (tk < 9.0)
    assert near.sum() == 50
    assert np.max(np.abs(a[near] + w * w * xk[near])) < 5e-3
    # a block shorter than the window (two gaps 20 ms apart) is its own quadratic: finite, and near the truth
    keep2 = keep & ~((t > 4.32) & (t < 4.5))
    v2, a2 = slider_motion(t[keep2], x[keep2])
    short = (t[keep2] > 4.29) & (t[keep2] < 4.33)
    assert np.all(np.isfinite(a2)) and np.max(np.abs(v2[short] - 2e-3 * w * np.cos(w * t[keep2][short]))) < 1e-4


def test_the_relaxation_low_pass_holds_across_a_gap():
    """L_tau across a 300 ms gap: the state decays by a^m towards the last sample (the low-pass's hold);
    after the gap it differs from the full log's by at most (gap / tau) times X's change over the gap."""
    t = np.arange(20_000) * DT
    x = 1e-3 * (1.0 - np.cos(0.3 * t))
    keep = ~((t > 5.0) & (t < 5.3))
    tau = 2.0
    full = lowpass_zero_state(t, x, tau)[keep]
    got = lowpass_zero_state(t[keep], x[keep], tau)
    after = t[keep] > 5.0
    np.testing.assert_allclose(got[~after], full[~after], rtol=0, atol=1e-15)  # before the gap: the same filter
    bound = 0.3 / tau * float(np.ptp(x[(t >= 5.0) & (t <= 5.3)]))
    assert np.max(np.abs(got[after] - full[after])) <= bound


# ---- the finder's grasps (twin, 92 mm, seed 3) -------------------------------------------------


@pytest.fixture(scope="module")
def nylon():
    return GripperModel(load_design("nylon"))


@pytest.fixture(scope="module")
def calibration(stage_calibration):
    return stage_calibration


@pytest.fixture(scope="module")
def calibration_frf(calibration, twin_backend):
    """The README's recommended calibration: with the stage dynamics from the chirp (--frf)."""
    return dataclasses.replace(calibration, dynamics=dynamics_from_chirp(run(Chirp(), twin_backend, seed=3),
                                                                         calibration.params.k))


@pytest.fixture(scope="module")
def truth(grasp_log_92):
    """The twin's first clamping touch [m] and the disk's effective diameter [m] (checking only)."""
    log = grasp_log_92
    touched = (log.ground_truth("true_f_proximal_n") > 0) | (log.ground_truth("true_f_proximal_l_n") > 0)
    return touched, float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])


@pytest.fixture(scope="module")
def clean_analysis(calibration, calibration_frf, grasp_log_92, nylon):
    """The untouched log's analysis with either calibration (``frf`` -> AnalysisResult), shared by
    the tests below: each compares a damaged copy of the log against it."""
    return {frf: analyze(grasp_log_92, calibration_frf if frf else calibration, nylon) for frf in (False, True)}


def _arrays(log, cut=None, time=None):
    t = log.time if time is None else time
    i, x = log.channel("i_vcm_a"), log.channel("x_act_m")
    if cut is None:
        return t, i, x
    return t[~cut], i[~cut], x[~cut]


@pytest.mark.parametrize("frf", [False, True])
def test_a_gap_over_the_first_touch_widens_the_onset_and_names_the_gap(frf, calibration, calibration_frf,
                                                                       grasp_log_92, nylon, truth, clean_analysis):
    cal = calibration_frf if frf else calibration
    clean = clean_analysis[frf]
    on = clean.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    t = grasp_log_92.time
    cut = (t > on.t - 0.15) & (t < on.t + 0.15)  # the finder's 300 ms over the touch
    res = analyze_arrays(*_arrays(grasp_log_92, cut), cal, gripper=nylon)
    got = res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    touched, diameter = truth
    clamping = clean.pose.path > 0
    true_x = float(grasp_log_92.channel("x_act_m")[touched & clamping].min())
    # the touch lies in the X the gap skipped: the onset's 1-sigma covers it (before: 4.7 sigma off)
    assert abs(got.x - true_x) <= got.uncertainty
    assert any(f"no samples from t = {on.t - 0.15:.3f}" in n and "missing" in n for n in res.notes)
    # the onset's sigma covers the skipped X (widened to it unless the detector's own is wider, as with --frf)
    assert got.uncertainty >= 0.5 * (got.x - grasp_log_92.channel("x_act_m")[np.flatnonzero(cut)[0] - 1])
    assert any("stiffer above the X the log's gap hid on the clamping path" in n for n in res.notes)
    # the diameter is read as on the clean log (the lock's onset is unaffected), within 2 sigma of the disk
    assert (res.diameter.method, res.diameter.contact) == (clean.diameter.method, clean.diameter.contact)
    assert abs(res.diameter.diameter - diameter) <= 2.0 * res.diameter.uncertainty


def test_a_short_gap_on_the_free_path_is_analysed_with_the_frf_calibration(calibration_frf, grasp_log_92, nylon,
                                                                           truth, clean_analysis):
    t = grasp_log_92.time
    cut = (t > 10.4) & (t < 10.44)  # the finder's 40 ms dropout
    clean = clean_analysis[True]
    res = analyze_arrays(*_arrays(grasp_log_92, cut), calibration_frf, gripper=nylon)
    assert (res.diameter.method, res.diameter.contact) == (clean.diameter.method, clean.diameter.contact)
    assert any("no samples from t = 10.400 s to 10.440 s (39 missing)" in n for n in res.notes)
    assert abs(res.diameter.diameter - truth[1]) <= 2.0 * res.diameter.uncertainty
    # a gap on the free path hides no touch: the clean log's onsets, to a few um (the relaxation
    # fit leaves ~90 samples next to the gap out)
    for a, b in zip(res.onsets, clean.onsets):
        assert (a.pose, a.path) == (b.pose, b.path) and a.x == pytest.approx(b.x, abs=5e-6)
    assert res.contact_forces is not None


@pytest.mark.parametrize("frf", [False, True])
@pytest.mark.parametrize("stamps", ["jittered", "single precision"])
def test_stray_stamps_give_the_clean_diameter(stamps, frf, calibration, calibration_frf, grasp_log_92, nylon,
                                              clean_analysis):
    """+-0.2 ms arrival jitter, or float32 time from 3725 s: the same method and a sigma within 10 % of the
    clean log's (the samples are the clean log's; only the stamps differ)."""
    cal = calibration_frf if frf else calibration
    t = grasp_log_92.time
    if stamps == "jittered":
        bad = t + np.random.default_rng(0).uniform(-0.2e-3, 0.2e-3, t.size)
    else:
        bad = (t + 3725.0).astype(np.float32).astype(float)
    clean = clean_analysis[frf]
    res = analyze_arrays(*_arrays(grasp_log_92, time=bad), cal, gripper=nylon)
    assert (res.diameter.method, res.diameter.contact) == (clean.diameter.method, clean.diameter.contact)
    assert res.diameter.uncertainty == pytest.approx(clean.diameter.uncertainty, rel=0.10)
    # a quarter sigma: the samples are the same, only the stamps the low-pass's t0 and decay read differ
    assert res.diameter.diameter == pytest.approx(clean.diameter.diameter, abs=0.25 * clean.diameter.uncertainty)
    assert any(f"time stamps t_s are {'stored in ' if stamps != 'jittered' else ''}{stamps}" in n for n in res.notes)


def test_an_irregular_time_is_refused_naming_the_log_not_a_function(calibration_frf, grasp_log_92, nylon):
    t, i, x = _arrays(grasp_log_92)
    t = t.copy()
    t[5000] += 0.4e-3
    with pytest.raises(InputError) as err:
        analyze_arrays(t, i, x, calibration_frf, gripper=nylon)
    assert str(err.value).startswith("the log's time t_s is no uniform sampling: ")
    assert "stamp 5000" in str(err.value) and "slider_motion" not in str(err.value)
