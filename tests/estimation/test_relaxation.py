"""Hinge relaxation from the free path's force (sensgrip.estimation.relaxation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensgrip.design import load_design
from sensgrip.errors import InputError
from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.calibration_file import calibrate_log
from sensgrip.estimation.pose import Path, label_paths
from sensgrip.estimation.relaxation import (
    DEFAULT_GUARD,
    _without_missed_release,
    fit_free_relaxation,
    lowpass_zero_state,
    offset_from_onset_shift,
)
from sensgrip.experiments import Grasp, run
from sensgrip.mechanics import GripperModel, Pose
from sensgrip.units import MM


@pytest.fixture(scope="module")
def nylon() -> GripperModel:
    return GripperModel(load_design("nylon"))


def _free_log(model: GripperModel, g: float, beta: float, tau: float, u0: float, noise: float, seed: int):
    """A free closing path made by the model itself: 1 kHz, the thesis's 0.3 rad/s sine over 0-3 mm."""
    t = np.arange(0.0, 40.0, 1e-3)
    x = 1.5 * MM - 1.5 * MM * np.cos(0.3 * t)
    s = beta * (u0 * np.exp(-t / tau) + lowpass_zero_state(t, x, tau))
    f = g * model.sweep(np.linspace(-2 * MM, 5 * MM, 701)).force
    force = np.interp(x - s, np.linspace(-2 * MM, 5 * MM, 701), f)
    force = force + np.random.default_rng(seed).normal(0.0, noise, t.size)
    return t, x, force, s


def test_recovers_the_relaxation_it_was_made_with(nylon):
    # 2 mN white noise (the calibration's in-sample scatter is a few mN); the offset is a few
    # 0.1 mm: 2 um is the table interpolation (20 um steps, linear in the made log) plus noise
    t, x, force, s_true = _free_log(nylon, g=1.2, beta=0.12, tau=5.0, u0=0.5 * MM, noise=2e-3, seed=1)
    fit = fit_free_relaxation(t, x, force, np.ones(t.size, dtype=bool), nylon, label_paths(x))
    s, sigma = fit.offset(t, x)
    # the causal low-pass: the value at one sample from the prefix alone is the same to round-off
    assert fit.offset_at(t, x, 20_000) == pytest.approx((s[20_000], sigma[20_000]), rel=1e-9, abs=1e-15)
    with pytest.raises(InputError, match="index must be a sample"):
        fit.offset_at(t, x, t.size)
    assert fit.fraction == pytest.approx(0.12, rel=0.05)
    assert fit.time_constant == pytest.approx(5.0, rel=0.05)
    assert fit.hinge_scale == pytest.approx(1.2, rel=0.01)
    assert np.max(np.abs(s - s_true)[t > 5.0]) < 2e-6
    # the stated 1-sigma is that of a real error, not zero and not the whole offset
    assert 0.0 < float(np.median(sigma)) < 0.1 * float(np.max(np.abs(s_true)))


def test_a_jittered_time_axis_gives_the_same_relaxation(nylon):
    # time stamps off by up to 2 % of the 1 ms step, not accumulating (a rig's logging clock): the
    # offset moves by far less than its own noise-limited accuracy (0.1 um against ~1 um)
    t, x, force, _ = _free_log(nylon, g=1.2, beta=0.12, tau=5.0, u0=0.5 * MM, noise=2e-3, seed=1)
    t_j = t + np.random.default_rng(7).uniform(-0.01, 0.01, t.size) * 1e-3
    paths = label_paths(x)
    free = np.ones(t.size, dtype=bool)
    s, _ = fit_free_relaxation(t, x, force, free, nylon, paths).offset(t, x)
    s_j, _ = fit_free_relaxation(t_j, x, force, free, nylon, paths).offset(t_j, x)
    assert np.max(np.abs(s_j - s)) < 1e-7


def test_no_relaxation_gives_no_offset(nylon):
    # beta is bounded at 0: a gripper without creep must not be given one (2 um: the noise of a
    # 2 mN force over ~200 N/m of free stiffness, averaged over the log, is below 1 um)
    t, x, force, _ = _free_log(nylon, g=1.0, beta=0.0, tau=5.0, u0=0.0, noise=2e-3, seed=2)
    fit = fit_free_relaxation(t, x, force, np.ones(t.size, dtype=bool), nylon, label_paths(x))
    s, _ = fit.offset(t, x)
    assert np.max(np.abs(s)) < 2e-6


def test_refuses_logs_that_cannot_tell_the_unknowns_apart(nylon):
    t, x, force, _ = _free_log(nylon, g=1.0, beta=0.1, tau=5.0, u0=0.0, noise=1e-3, seed=3)
    mask = np.zeros(t.size, dtype=bool)
    mask[:100] = True
    with pytest.raises(InputError, match="free samples away from the contact boundaries"):
        fit_free_relaxation(t, x, force, mask, nylon, label_paths(x))
    mask = np.abs(x - 1.5 * MM) < 0.1 * MM
    with pytest.raises(InputError, match="mm of travel on the clamping path"):
        fit_free_relaxation(t, x, force, mask, nylon, label_paths(x))
    # a monotone approach (the first closing half of the sine) cannot tell relaxation from stiffness
    with pytest.raises(InputError, match="on the releasing path"):
        fit_free_relaxation(t, x, force, t < 10.0, nylon, label_paths(x))
    with pytest.raises(InputError, match="path must hold"):
        fit_free_relaxation(t, x, force, np.ones(t.size, dtype=bool), nylon, np.zeros(t.size))
    with pytest.raises(InputError, match="mask must be a boolean array"):
        fit_free_relaxation(t, x, force, np.ones(t.size), nylon, label_paths(x))
    t_bad = t.copy()
    t_bad[10] += 3e-4
    with pytest.raises(InputError, match="uniformly spaced"):
        fit_free_relaxation(t_bad, x, force, np.ones(t.size, dtype=bool), nylon, label_paths(x))


def _shift_log(beta: float, tau: float, u0: float):
    """X = 1.5 - 1.5 cos(0.3 t) mm at 1 kHz; onsets of one touch at u_c = 2.4 mm in the model's frame,
    where ``X - beta (u_0 e^(-t/tau) + L_tau[X])`` first crosses it on the second clamping pass and on
    the first releasing pass."""
    t = np.arange(0.0, 30.0, 1e-3)
    x = 1.5 * MM - 1.5 * MM * np.cos(0.3 * t)
    s = beta * (u0 * np.exp(-t / tau) + lowpass_zero_state(t, x, tau))
    u = x - s
    up = np.flatnonzero((u[1:] >= 2.4 * MM) & (u[:-1] < 2.4 * MM) & (t[1:] > 15.0))[0] + 1
    down = np.flatnonzero((u[1:] < 2.4 * MM) & (u[:-1] >= 2.4 * MM))[0] + 1
    return t, x, s, int(up), int(down)


@pytest.mark.parametrize("u0", [0.0, 0.4 * MM])
def test_the_onset_shift_gives_the_offset_it_was_made_with(u0):
    """Two onsets of one touch, made by the law itself: with the true tau the offset at the clamping
    onset comes back to round-off (1e-9 relative: the shift is taken at the same samples), and beta
    with it - neither the force nor beta is given."""
    t, x, s, up, down = _shift_log(0.12, 5.0, u0)
    # X_r - X_c of onsets located exactly at u_c is the offsets' change
    got = offset_from_onset_shift(t, x, up, down, float(s[down] - s[up]), 0.0, 5.0, initial_position=u0)
    assert got.offset == pytest.approx(float(s[up]), rel=1e-9)
    assert got.fraction == pytest.approx(0.12, rel=1e-9)
    assert got.uncertainty == 0.0
    # read at the onsets' samples instead, X moves by up to one sample step of travel past u_c
    # (below 1.5 um at 0.3 rad/s), times a_c / (a_r - a_c) < 1 here
    sampled = offset_from_onset_shift(t, x, up, down, float(x[down] - x[up]), 0.0, 5.0, initial_position=u0)
    assert sampled.offset == pytest.approx(float(s[up]), abs=1.5e-6)


def test_the_onset_shift_sigma_follows_its_two_sources():
    """1-sigma: |a_c / (a_r - a_c)| per metre of shift sigma, and d s / d ln tau times sigma_tau / tau;
    the two add in quadrature (a wrong tau moves the offset by what the stated tau sigma says,
    checked by moving tau by one sigma: linear to 5 % over 2 % of tau)."""
    t, x, s, up, down = _shift_log(0.12, 5.0, 0.0)
    shift = float(x[down] - x[up])
    only_shift = offset_from_onset_shift(t, x, up, down, shift, 2e-6, 5.0)
    only_tau = offset_from_onset_shift(t, x, up, down, shift, 0.0, 5.0, 0.1)
    both = offset_from_onset_shift(t, x, up, down, shift, 2e-6, 5.0, 0.1)
    assert only_shift.uncertainty == pytest.approx(2e-6 * abs(only_shift.offset / shift), rel=1e-9)
    assert both.uncertainty == pytest.approx(math.hypot(only_shift.uncertainty, only_tau.uncertainty), rel=1e-12)
    moved = offset_from_onset_shift(t, x, up, down, shift, 0.0, 5.1)
    assert abs(moved.offset - only_tau.offset) == pytest.approx(only_tau.uncertainty, rel=0.05)


def test_the_onset_shift_refuses_what_it_cannot_read():
    t, x, _, up, down = _shift_log(0.12, 5.0, 0.0)
    shift = float(x[down] - x[up])
    with pytest.raises(InputError, match="must be different samples"):
        offset_from_onset_shift(t, x, up, up, shift, 0.0, 5.0)
    with pytest.raises(InputError, match="release_index"):
        offset_from_onset_shift(t, x, up, t.size, shift, 0.0, 5.0)
    with pytest.raises(InputError, match="implies a relaxed fraction"):
        offset_from_onset_shift(t, x, up, down, -shift, 0.0, 5.0)
    with pytest.raises(InputError, match="time_constant"):
        offset_from_onset_shift(t, x, up, down, shift, 0.0, 0.0)
    with pytest.raises(InputError, match="same at both onsets"):
        offset_from_onset_shift(t, np.zeros(t.size), up, down, shift, 0.0, 5.0)


def test_offset_at_the_onset_of_a_twin_grasp_matches_the_twins_creep(nylon, twin_backend, stage_calibration):
    """The default twin's hinges creep (imperfection (c)); the fit reads only F̂, X, t and the pose."""
    cal = stage_calibration
    log = run(Grasp(diameter=88.0 * MM, periods=1.5), twin_backend, seed=3)
    res = analyze(log, cal, design=nylon)
    onset = res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert res.relaxation is not None and res.relaxation_at_onset is not None
    true_creep = float(log.ground_truth("true_creep_m")[onset.index])
    assert abs(true_creep) > 50e-6  # the case is one where the correction matters
    # 30 um: F̂'s slowly varying calibration error limits the fit (benchmarks/estimation_figures.py:
    # worst ~27 um over its seeds); the uncorrected onset would be off by the whole ~0.1 mm
    assert abs(res.relaxation_at_onset[0] - true_creep) < 30e-6
    eff = float(log.ground_truth_metadata()["disk"]["effective_diameter_m"])
    # the diameter within 3 stated sigma (the sigma carries the onset, the reading's zero and the fit)
    assert abs(res.diameter.diameter - eff) < 3.0 * res.diameter.uncertainty
    assert math.isfinite(res.relaxation.time_constant)


def test_a_log_the_fit_refuses_keeps_the_onset_and_says_so(monkeypatch, nylon, twin_backend, stage_calibration):
    """No fit (here forced): the model inverts the onset as it is, its sigma carries the unfitted relaxation."""
    import sensgrip.estimation.analyze as analyze_module
    from sensgrip.estimation.relaxation import UNFITTED_RELAXATION_SIGMA
    from sensgrip.estimation.size import X_ZERO_REPEATABILITY, diameter_from_model

    def refuse(*args, **kwargs):
        raise InputError("fit_free_relaxation: the free samples span 0.100 mm of travel on the releasing path")

    monkeypatch.setattr(analyze_module, "fit_free_relaxation", refuse)
    cal = stage_calibration
    log = run(Grasp(diameter=88.0 * MM, periods=1.5), twin_backend, seed=3)
    res = analyze(log, cal, design=nylon)
    onset = res.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    assert res.relaxation is None and res.relaxation_at_onset is None
    assert any("no relaxation correction" in n and "releasing path" in n for n in res.notes)
    plain = diameter_from_model(onset.x, onset.uncertainty, nylon,
                                model_sigma_x=math.hypot(X_ZERO_REPEATABILITY, UNFITTED_RELAXATION_SIGMA))
    assert res.diameter.diameter == pytest.approx(plain.diameter, abs=1e-12)
    assert res.diameter.uncertainty == pytest.approx(plain.uncertainty, rel=1e-9)


def test_force_error_modes_contract(calibration_log):
    """The shared error modes of F̂: eq 20's columns with the calibration's covariance, the run's offset
    with the repeatability's variance, and the dynamics' two columns only when the motion is given."""
    import dataclasses

    from sensgrip.estimation.force import StageDynamics, calibration_design_matrix, force_error_modes

    cal = calibrate_log(calibration_log, gain_model="constant")  # eq 20: its columns are the design matrix's
    i = np.linspace(0.1, 1.2, 50)
    x = np.linspace(0.0, 6e-3, 50)
    d, s = force_error_modes(cal, i, x)
    p = len(cal.parameter_names)
    assert d.shape == (50, p + 1) and s.shape == (p + 1, p + 1)
    np.testing.assert_array_equal(d[:, :p], calibration_design_matrix(i, x, cal.params.x0, cal.fit_offset))
    np.testing.assert_array_equal(d[:, p], 1.0)
    np.testing.assert_array_equal(s[:p, :p], cal.total_covariance)
    assert s[p, p] == pytest.approx(cal.run_repeatability_std ** 2, rel=1e-12)
    dyn = StageDynamics(moving_mass=0.17, damping=0.6, rel_uncertainty=0.1)
    cal_dyn = dataclasses.replace(cal, dynamics=dyn)
    v, acc = np.full(50, 1e-3), np.full(50, 2e-2)
    d2, s2 = force_error_modes(cal_dyn, i, x, v, acc)
    assert d2.shape == (50, p + 3)
    np.testing.assert_array_equal(d2[:, -2:], np.column_stack([-acc, -v]))
    assert np.diag(s2)[-2:] == pytest.approx([(0.1 * 0.17) ** 2, (0.1 * 0.6) ** 2], rel=1e-12)
    # without the motion the dynamics add nothing (the caller did not give what they act on)
    assert force_error_modes(cal_dyn, i, x)[0].shape == (50, p + 1)
    # the delay's error: one delay per log, so one column K_f(X) dI/dt with variance delay_std^2 - the per-sample
    # term estimate_force_with_uncertainty adds is this column's diagonal (D S D^T), which is asserted
    from sensgrip.devices.vcm import force_constant
    from sensgrip.estimation.force import estimate_force_with_uncertainty

    rate = np.linspace(-2.0, 3.0, 50)
    delayed = dataclasses.replace(cal, dynamics=StageDynamics(moving_mass=0.17, damping=0.6, rel_uncertainty=0.1,
                                                               delay=1e-3, delay_std=1e-5))
    d3, s3 = force_error_modes(delayed, i, x, v, acc, current_rate=rate)
    assert d3.shape == (50, p + 4)
    kf = force_constant(x, cal.params.a, cal.params.b, cal.params.c)
    np.testing.assert_allclose(d3[:, -1], kf * rate, rtol=1e-12)  # rounding of the same product
    assert s3[-1, -1] == pytest.approx(1e-10, rel=1e-12)
    assert np.all(s3[-1, :-1] == 0.0)  # the delay's error is independent of the others
    # a calibration without an identified delay uncertainty adds no column
    assert force_error_modes(cal_dyn, i, x, v, acc, current_rate=rate)[0].shape == (50, p + 3)
    # the rate's length is checked like the motion's
    with pytest.raises(InputError, match="current_rate"):
        force_error_modes(delayed, i, x, v, acc, current_rate=rate[:-1])
    # and the column's diagonal is the band's own delay term: on a clock whose dI/dt the filter reads exactly
    # (a ramp), the band's variance with delay_std less that without it is (K_f dI/dt delay_std)^2
    t = np.arange(400) * 1e-3
    ramp_i = 0.2 + 2.0 * t
    ramp_x = np.full(400, 2e-3)
    no_std = dataclasses.replace(cal, dynamics=dataclasses.replace(delayed.dynamics, delay_std=0.0))
    band = estimate_force_with_uncertainty(delayed, ramp_i, ramp_x, t, previous_current=np.full(5, 0.2 - 2e-3 * 5))
    band0 = estimate_force_with_uncertainty(no_std, ramp_i, ramp_x, t, previous_current=np.full(5, 0.2 - 2e-3 * 5))
    dd, ss = force_error_modes(delayed, ramp_i, ramp_x, current_rate=np.full(400, 2.0))
    mid = slice(50, 350)  # away from the filter's ends
    np.testing.assert_allclose((band.sigma ** 2 - band0.sigma ** 2)[mid], (dd[:, -1] ** 2 * ss[-1, -1])[mid],
                               rtol=1e-6)  # the filter's slope of a ramp is exact to rounding of a sum of 1e3 terms


def test_force_error_modes_reproduce_the_kriging_prediction_covariance(stage_calibration):
    """With a kriging calibration the modes hold its gain error's shared part: D S D^T is the universal-kriging
    prediction covariance between two samples (brute force from the rows' Sigma), and on the diagonal the fit's
    own predict_variance less its per-sample terms (sigma^2 + (sigma_I I)^2), plus the run term."""
    from sensgrip.devices.vcm import force_constant
    from sensgrip.estimation.force import calibration_design_matrix, force_error_modes
    from sensgrip.estimation.gain_error import _kernel

    cal = stage_calibration
    g = cal.gain_error
    # both sign classes (no row below 0 A: the prior there), the calibrated range and beyond it
    i = np.linspace(-0.3, 1.6, 24)
    x = np.linspace(-1e-3, 7e-3, 24)
    d, s = force_error_modes(cal, i, x)
    cov = d @ s @ d.T - cal.run_repeatability_std ** 2
    _, var = g.predict_variance(i, x)
    per_sample = g.white_std ** 2 + (g.current_noise * i) ** 2
    # 1e-6 of the largest prior (rho s)^2: the nodes l / 2 apart reproduce the kernel to about that
    # (GAIN_MODE_NODES_PER_LENGTH; where the rows make the posterior small the error is not smaller; measured
    # 4e-8, i.e. (10 uN)^2)
    prior = (g.rho * force_constant(x, *g.theta[:3]) * i) ** 2
    np.testing.assert_allclose(np.diag(cov), var - per_sample, rtol=1e-9, atol=1e-6 * float(prior.max()))
    # brute force: the predictor's weights on the rows, lambda, and cov(lambda^T F - y*, lambda'^T F - y')
    a_rows = calibration_design_matrix(g.current, g.position, g.x0, g.fit_offset)
    s_rows = force_constant(g.position, *g.theta[:3]) * g.current
    sigma = g.row_covariance(s_rows)
    sig_inv = np.linalg.inv(sigma)
    c_known = np.linalg.inv(a_rows.T @ sig_inv @ a_rows)
    a_s = calibration_design_matrix(i, x, g.x0, g.fit_offset)
    s_s = force_constant(x, *g.theta[:3]) * i
    c = g.rho ** 2 * s_rows[:, None] * _kernel(i, g.current, g.length_scale).T * s_s[None, :]
    lam = (a_s @ c_known @ a_rows.T @ sig_inv).T + (np.eye(s_rows.size) - sig_inv @ a_rows @ c_known @ a_rows.T) @ sig_inv @ c
    ref = lam.T @ sigma @ lam - lam.T @ c - c.T @ lam + g.rho ** 2 * s_s[:, None] * _kernel(i, i, g.length_scale) * s_s[None, :]
    # the fit scales its covariance for the estimated hyperparameters (gain_error "Covariance"): that
    # scale's share of u^T C u, with u = a - s b(I)
    scale = g.covariance[2, 2] / c_known[2, 2]
    u = a_s - s_s[:, None] * g.terms(i)[1]
    ref += (scale - 1.0) * u @ c_known @ u.T
    # 1e-5 of the largest entry: the nodes' interpolation (above) and the inverse of the rows' Sigma
    np.testing.assert_allclose(cov, ref, atol=1e-5 * float(np.max(np.abs(ref))))
    # the off-diagonal covariance is not small: two samples at neighbouring currents share most of it
    assert abs(cov[10, 11]) > 0.5 * math.sqrt(cov[10, 10] * cov[11, 11])


def _controller_grasp(model: GripperModel, touch: float):
    """A controller's grasp made by the model at 1 kHz: 0.5 s open at -2 mm, a half-cosine closing to
    4 mm in 3 s, 1 s held, a 1 s opening (a fast release), 1 s open; the hinges creep as the twin's
    (beta 0.12, tau 5 s, 1.2x the model's hinges), and above ``touch`` [m] the disk pushes back
    with 1000 N/m on both paths.  2 mN of white noise.  Returns t, X, F and the creep offset s."""
    def ramp(a: float, b: float, n: int) -> np.ndarray:
        return a + (b - a) * 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, n)))

    lo, hi = -2.0 * MM, 4.0 * MM
    x = np.concatenate([np.full(500, lo), ramp(lo, hi, 3000), np.full(1000, hi), ramp(hi, lo, 1000), np.full(1000, lo)])
    t = np.arange(x.size) * 1e-3
    s = 0.12 * lowpass_zero_state(t, x, 5.0)
    grid = np.linspace(-2.5 * MM, 4.5 * MM, 141)  # X - s stays within -2.3..4.3 mm
    force = np.interp(x - s, grid, 1.2 * model.sweep(grid).force) + 1000.0 * np.maximum(x - touch, 0.0)
    return t, x, force + np.random.default_rng(4).normal(0.0, 2e-3, t.size), s


def test_a_missed_release_is_not_read_as_free_travel(nylon):
    """The detector saw the touch on the closing but no end of contact on the fast release (the whole
    releasing pass marked free, as on a robot's grasps): the fit reads the release only below the touch,
    and finds the hinge factor and the creep it was made with.  With the release's contact in it (the
    old fit) g came out 2.04 +- 0.68 and the offset at the touch 0 +- 0.25 mm against the made -37 um."""
    touch = 1.5 * MM
    t, x, force, s_true = _controller_grasp(nylon, touch)
    paths = label_paths(x)
    free = (paths < 0) | (x < touch)
    fit = fit_free_relaxation(t, x, force, free, nylon, paths)
    # 1 %: the made log's table is linear between 50 um steps, the fit's a spline (as the clean log's test)
    assert fit.hinge_scale == pytest.approx(1.2, rel=0.01)
    k = int(np.argmax(x > touch))
    offset, sigma = fit.offset_at(t, x, k)
    # 5 um: the table's interpolation and the noise (the clean log's test: 2 um); the offset is -37 um
    assert abs(offset - s_true[k]) < 5e-6 and sigma < 20e-6
    # a release the detector saw (here its contact ends at the touch) is read as it is: the same mask
    seen = x < touch
    assert _without_missed_release(seen, x, paths, DEFAULT_GUARD) is seen


def test_shared_force_errors_are_fitted_with_their_prior(nylon):
    """F̂'s shared errors as nuisance unknowns (module notes, "Shared errors and uncertainty").  A smooth
    error of F̂ along X (two modes, sine and cosine of 6 mm of X, 20 mN each: over the 3 mm of travel a
    curvature and an offset, what an amplifier's gain pattern leaves) trades with g and beta, and can
    move the plain fit's tau into another valley (1.3 mm off on one draw).  Six draws from the prior
    the modes state: the fit with the modes has under 0.3 of the plain fit's rms offset error (measured
    0.09) and every draw within 3 stated sigma (measured 0.43 at most); the hinge factor of a gripper
    without creep, which such an error moves in the plain fit, comes closer too (under half the plain
    fit's rms error; measured 0.3)."""
    from sensgrip.estimation.relaxation import fit_free_hinge_scale

    t, x, force, s_true = _free_log(nylon, g=1.2, beta=0.12, tau=5.0, u0=0.5 * MM, noise=2e-3, seed=1)
    prior = np.eye(2) * 0.02 ** 2  # [N^2]

    def modes(k):
        phase = 2.0 * np.pi * x[k] / (6.0 * MM)
        return np.column_stack([np.sin(phase), np.cos(phase)]), prior

    shape = modes(np.arange(t.size))[0]
    rigid_force = _free_log(nylon, g=1.2, beta=0.0, tau=5.0, u0=0.0, noise=2e-3, seed=1)[2]
    free, paths, k = np.ones(t.size, dtype=bool), label_paths(x), 30_000
    err_plain, err_modes, z, g_plain, g_modes = [], [], [], [], []
    for delta in np.random.default_rng(0).normal(0.0, 0.02, (6, 2)):  # [N]
        f = force + shape @ delta
        plain = fit_free_relaxation(t, x, f, free, nylon, paths)
        fitted = fit_free_relaxation(t, x, f, free, nylon, paths, error_modes=modes)
        err_plain.append(plain.offset_at(t, x, k)[0] - s_true[k])
        s, sigma = fitted.offset_at(t, x, k)
        err_modes.append(s - s_true[k])
        z.append(abs(s - s_true[k]) / sigma)
        # the hinge factor alone, on the same gripper without creep (what fit_free_hinge_scale is for)
        rigid = rigid_force + shape @ delta
        g_plain.append(fit_free_hinge_scale(t, x, rigid, free, nylon, paths)[0] - 1.2)
        g_modes.append(fit_free_hinge_scale(t, x, rigid, free, nylon, paths, error_modes=modes)[0] - 1.2)

    def rms(v):
        return float(np.sqrt(np.mean(np.square(v))))

    assert rms(err_modes) < 0.3 * rms(err_plain), (err_modes, err_plain)
    assert max(z) <= 3.0, z
    assert rms(g_modes) < 0.5 * rms(g_plain), (g_modes, g_plain)
