"""The kriging calibration (sensgrip.estimation.gain_error) and the stage-dynamics correction of eq 19."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.devices.stage import STAGE_STIFFNESS
from sensgrip.devices.vcm import KF_A, KF_B, KF_C, force_constant
from sensgrip.errors import InputError
from sensgrip.estimation.calibration_file import (
    CalibrationFileError,
    _kriging_calibration,
    calibrate_log,
    encoder_periods_from_log,
    format_calibration,
    parse_calibration,
)
from sensgrip.estimation.force import (
    SAMPLING_JITTER_RTOL,
    calibration_design_matrix,
    StageDynamics,
    estimate_force_with_uncertainty,
    slider_motion,
)
from sensgrip.estimation import gain_error
from sensgrip.estimation.gain_error import N_HYPERPARAMETERS, GainErrorFit, fit_gain_error

TRUTH = np.array([KF_A, KF_B, KF_C, STAGE_STIFFNESS])
CURRENTS = np.array([0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4])
MASSES = np.array([0.0, 0.05, 0.1])


def _rows(rng: np.random.Generator, gain: callable, noise: float = 2e-3):
    """Experiment 1 rows: the stage in equilibrium with a hung weight, current read with gain error ``gain(I)``."""
    i = np.tile(CURRENTS, MASSES.size)
    f = np.repeat(MASSES, CURRENTS.size) * 9.81
    x = np.zeros_like(i)
    for _ in range(50):  # K_f(X) (1 + g) I - K X = F, solved for X by fixed point (K_f varies 1e-3 per mm)
        x = (force_constant(x, KF_A, KF_B, KF_C) * (1.0 + gain(i)) * i - f) / STAGE_STIFFNESS
    return i, x + rng.normal(0.0, 0.3e-6, i.size), f + rng.normal(0.0, noise, i.size)


def _gp_gain(rng: np.random.Generator, rho: float, length: float):
    """A smooth random gain-error function: a GP draw of the fit's own prior, on a dense grid."""
    grid = np.linspace(0.0, 1.6, 161)
    cov = rho**2 * np.exp(-0.5 * ((grid[:, None] - grid[None, :]) / length) ** 2) + 1e-12 * np.eye(grid.size)
    values = np.linalg.cholesky(cov) @ rng.standard_normal(grid.size)
    return lambda i: np.interp(i, grid, values)


def test_parameters_fall_within_two_sigma_as_often_as_stated():
    """Over 40 rigs whose gain error is drawn from the model's prior, each of a, b, c, K lies within 2 sigma
    of the truth in >= 85 % of the fits (95 % expected; binomial 40 trials: P(<= 33 hits) ~ 2 %, and the
    hyperparameters are estimated, which widens the tails a little).  The thesis's eq 20 least squares on
    the same rows holds a or b within 2 sigma far less often (asserted below 70 %: the gain error bends them)."""
    rng = np.random.default_rng(2026)
    hits = np.zeros(4)
    hits_ols = np.zeros(4)
    from sensgrip.estimation.calibration import fit_calibration

    n = 40
    for _ in range(n):
        i, x, f = _rows(rng, _gp_gain(rng, 0.0133, 0.3))
        fit = fit_gain_error(i, x, f, rho=0.0133)
        hits += np.abs(fit.theta - TRUTH) <= 2.0 * np.sqrt(np.diag(fit.covariance))
        ols = fit_calibration(i, x, f)
        ols_values = np.array([ols.params.a, ols.params.b, ols.params.c, ols.params.k])
        hits_ols += np.abs(ols_values - TRUTH) <= 2.0 * ols.standard_errors
    assert np.all(hits / n >= 0.85), hits / n
    assert min(hits_ols[:2]) / n < 0.70, hits_ols / n


def test_encoder_periods_restore_the_two_sigma_rate_under_a_periodic_reading_error():
    """A reading error that repeats with position (|I| 7 um/A sin(2 pi X / 0.125 mm + phi), random phi, the
    twin's main encoder harmonic) is not independent from row to row: Experiment 1's rows sit at positions
    whose spacing is nearly commensurate with the period.  With the period given, each of a, b, c, K lies
    within 2 sigma in >= 85 % of 20 rigs (95 % expected; binomial: P(<= 16 of 20) ~ 2 %); treated as
    independent (no period), a and b do so at least 10 points less often (measured 0.80 against 0.95, with
    the rows located)."""
    rng = np.random.default_rng(7)
    period, amplitude = 0.125e-3, 7e-6
    n = 20
    hits = np.zeros(4)
    hits_indep = np.zeros(4)
    for _ in range(n):
        i, x, f = _rows(rng, _gp_gain(rng, 0.0133, 0.3), noise=2e-4)
        x_read = x + np.abs(i) * amplitude * np.sin(2.0 * np.pi * x / period + rng.uniform(0.0, 2.0 * np.pi))
        fit = fit_gain_error(i, x_read, f, rho=0.0133, encoder_periods=(period,))
        hits += np.abs(fit.theta - TRUTH) <= 2.0 * np.sqrt(np.diag(fit.covariance))
        indep = fit_gain_error(i, x_read, f, rho=0.0133)
        hits_indep += np.abs(indep.theta - TRUTH) <= 2.0 * np.sqrt(np.diag(indep.covariance))
    assert np.all(hits / n >= 0.85), hits / n
    assert min(hits_indep[:2]) <= min(hits[:2]) - 0.1 * n, (hits / n, hits_indep / n)


def test_rows_located_on_their_true_positions_under_a_two_line_reading_error():
    """The twin's encoder error, |I| (2 um/A sin(2 pi x / 0.25 mm + phi2) + 7 um/A sin(2 pi x / 0.125 mm + phi4)) in
    the *true* position x, reaches 10 um at 1.4 A, 0.08 of the 0.125 mm period: on the readings the line is
    phase-modulated by itself.  With both periods given, the fit locates the rows: the rms distance of the
    located positions from the true x is on the median at most 0.3 of the readings' (measured 0.20 over
    12 rigs, worst 0.61), and each of a, b, c, K lies within 2 sigma on >= 10 of 12 rigs (95 % expected;
    binomial: P(<= 9 of 12) ~ 2 %; measured 12 of 12)."""
    rng = np.random.default_rng(11)
    n = 12
    hits = np.zeros(4)
    ratios = []
    for _ in range(n):
        i, x, f = _rows(rng, _gp_gain(rng, 0.0133, 0.3), noise=2e-4)
        phase = rng.uniform(0.0, 2.0 * np.pi, 2)
        x_read = x + np.abs(i) * (2e-6 * np.sin(2.0 * np.pi * x / 0.25e-3 + phase[0])
                                  + 7e-6 * np.sin(2.0 * np.pi * x / 0.125e-3 + phase[1]))
        fit = fit_gain_error(i, x_read, f, rho=0.0133, encoder_periods=(0.125e-3, 0.25e-3))
        hits += np.abs(fit.theta - TRUTH) <= 2.0 * np.sqrt(np.diag(fit.covariance))
        ratios.append(np.sqrt(np.mean((fit.row_positions - x) ** 2) / np.mean((x_read - x) ** 2)))
    assert np.all(hits >= 10), hits
    assert np.median(ratios) <= 0.3, ratios
    # on the readings (locate_rows=False) and without periods the fit has no located positions
    plain = fit_gain_error(i, x_read, f, rho=0.0133, encoder_periods=(0.125e-3,), locate_rows=False)
    assert plain.row_positions is None
    assert fit_gain_error(i, x_read, f, rho=0.0133).row_positions is None
    with pytest.raises(InputError, match=r"row_positions locate the rows for the encoder correlation"):
        GainErrorFit(current=i, position=x_read, force=f, x0=0.0, fit_offset=False, rho=0.0133, length_scale=0.3,
                     white_std=1e-3, row_positions=x)
    with pytest.raises(InputError, match=r"row_positions must hold one position per row \(24\), got shape \(3,\)"):
        GainErrorFit(current=i, position=x_read, force=f, x0=0.0, fit_offset=False, rho=0.0133, length_scale=0.3,
                     white_std=1e-3, encoder_periods=(0.125e-3,), row_positions=x[:3])


def test_encoder_periods_are_validated():
    rng = np.random.default_rng(1)
    i, x, f = _rows(rng, lambda c: 0.0 * c)
    with pytest.raises(InputError, match=r"encoder_periods must be positive and finite \[m\], got \(0.0,\)"):
        fit_gain_error(i, x, f, rho=0.0133, encoder_periods=(0.0,))
    with pytest.raises(InputError, match=r"encoder_periods must be a sequence of periods \[m\], got 0.000125"):
        fit_gain_error(i, x, f, rho=0.0133, encoder_periods=0.125e-3)


def test_leave_one_out_residuals_equal_refits_without_the_row():
    """The closed-form leave-one-out residual is the GLS/kriging prediction of each row from a fit on the
    other rows with the same hyperparameters, to 2e-5 N: the closed form holds Sigma fixed, while the refit
    rebuilds S = K_f(X) I from its own theta (K_f moves by ~1e-3, so the gain term by ~5e-6 N)."""
    rng = np.random.default_rng(5)
    i, x, f = _rows(rng, _gp_gain(rng, 0.0133, 0.3))
    fit = fit_gain_error(i, x, f, rho=0.0133)
    for j in (0, 7, 13, 23):
        keep = np.arange(i.size) != j
        other = GainErrorFit(current=i[keep], position=x[keep], force=f[keep], x0=0.0, fit_offset=False,
                             rho=fit.rho, length_scale=fit.length_scale, white_std=fit.white_std)
        pred, _ = other.predict(i[j:j + 1], x[j:j + 1])
        assert f[j] - pred[0] == pytest.approx(fit.loo_residuals[j], abs=2e-5)


def test_the_correction_is_not_carried_across_zero_current():
    """Currents of opposite sign are uncorrelated: at a negative current the correction is 0 and the band is the
    prior's rho K_f I (plus the parameters' and the white term), whatever the positive rows showed."""
    rng = np.random.default_rng(9)
    # a 2 % gain ripple on the positive side (a constant one would be confounded with c, and left there)
    i, x, f = _rows(rng, lambda c: 0.02 * np.sin(2.0 * np.pi * c / 0.8))
    fit = fit_gain_error(i, x, f, rho=0.0133)
    m, _, h = fit.terms(np.array([-0.3, -0.01]))
    assert np.all(m == 0.0) and np.all(h == 0.0)
    m_pos, _, _ = fit.terms(np.array([0.2]))
    assert m_pos[0] > 0.005  # the positive side learnt the ripple (0.02 at 0.2 A, less what c absorbs)


def test_long_log_tables_agree_with_direct_evaluation():
    """The tabulated path (long logs) and the direct one (windows) agree to 1e-5 N across 0 A (module notes)."""
    rng = np.random.default_rng(3)
    i, x, f = _rows(rng, _gp_gain(rng, 0.0133, 0.3))
    fit = fit_gain_error(i, x, f, rho=0.0133)
    ci = np.linspace(-1.45, 1.45, 20001)
    cx = np.linspace(-5e-3, 10e-3, ci.size)
    f_tab, s_tab = fit.predict(ci, cx)
    f_dir = np.concatenate([fit.predict(ci[k:k + 1000], cx[k:k + 1000])[0] for k in range(0, ci.size, 1000)])
    np.testing.assert_allclose(f_tab, f_dir, rtol=0, atol=1e-5)


def test_kriging_file_round_trip_and_tampering(stage_calibration):
    cal = stage_calibration
    assert cal.gain_model == "kriging"
    back = parse_calibration(format_calibration(cal))
    i = np.linspace(-0.5, 1.4, 50)
    x = np.linspace(-2e-3, 9e-3, 50)
    np.testing.assert_allclose(estimate_force_with_uncertainty(back, i, x).force,
                               estimate_force_with_uncertainty(cal, i, x).force, rtol=0, atol=1e-12)
    text = format_calibration(cal).replace(f"c = {cal.params.c!r}", f"c = {cal.params.c * 1.01!r}")
    with pytest.raises(CalibrationFileError, match=r"do not follow from \[rows\]"):
        parse_calibration(text)


def test_encoder_period_found_in_a_grasp_and_kept_by_the_file(calibration_log, stage_calibration, grasp_log_92):
    """The twin's encoder error has its strongest line at 0.125 mm (4th harmonic of 0.5 mm,
    sensgrip.devices.encoder) and a weaker one at 0.25 mm (2nd harmonic); a grasp's strokes find both to 0.5 %
    (the periodogram's interpolated peak; a line needs two strokes), the strongest first, and a calibration
    fitted with them writes them (format 4) and rebuilds the same parameters from the file."""
    first = stage_calibration
    periods = encoder_periods_from_log(grasp_log_92, first)
    assert periods[0] == pytest.approx(0.125e-3, rel=5e-3)
    assert any(p == pytest.approx(0.25e-3, rel=5e-3) for p in periods), periods
    cal = calibrate_log(calibration_log, encoder_periods=periods)
    assert cal.gain_error.encoder_periods == periods and cal.gain_error.row_positions is not None
    text = format_calibration(cal)
    assert "format_version = 8" in text and "located_position_m = " in text
    back = parse_calibration(text)
    assert back.gain_error.encoder_periods == periods
    np.testing.assert_array_equal(back.gain_error.row_positions, cal.gain_error.row_positions)
    np.testing.assert_allclose(back.gain_error.theta, cal.gain_error.theta, rtol=1e-12)
    # a version-3 file was fitted on the readings (no located rows) and is rebuilt so; the located rows of a
    # version-4 file are not read under version 3, so such an edit fails the rebuild check
    g = cal.gain_error
    old = GainErrorFit(current=g.current, position=g.position, force=g.force, x0=g.x0, fit_offset=g.fit_offset,
                       rho=g.rho, length_scale=g.length_scale, white_std=g.white_std, current_noise=g.current_noise,
                       encoder_periods=g.encoder_periods)
    v3 = format_calibration(_kriging_calibration(old, **_common(cal)))
    v3 = v3.replace("format_version = 8", "format_version = 3")
    np.testing.assert_allclose(parse_calibration(v3).gain_error.theta, old.theta, rtol=1e-12)
    with pytest.raises(CalibrationFileError, match=r"do not follow from \[rows\]"):
        parse_calibration(text.replace("format_version = 8", "format_version = 3"))
    # a version-3 file without the field is refused, naming it; a version-2 file (fitted with independent
    # rows) is read with no period, i.e. as it was fitted
    lines = [ln for ln in format_calibration(first).splitlines() if not ln.startswith("encoder_periods_m")]
    with pytest.raises(CalibrationFileError, match=r"missing field 'gain_error.encoder_periods_m'"):
        parse_calibration("\n".join(lines))
    v2 = parse_calibration("\n".join(lines).replace("format_version = 8", "format_version = 2"))
    assert v2.gain_error.encoder_periods == ()
    np.testing.assert_allclose(v2.gain_error.theta, first.gain_error.theta, rtol=1e-12)
    with pytest.raises(InputError, match=r"log must be a sensgrip Log"):
        encoder_periods_from_log(np.zeros(3), first)


def _common(cal):
    """The ForceCalibration fields besides the fit (for rebuilding a calibration around another fit)."""
    return dict(current_rel_uncertainty=cal.current_rel_uncertainty, n_samples=cal.n_samples, stage=cal.stage,
                source_path=cal.source_path, source_sha256=cal.source_sha256, current_channel=cal.current_channel,
                residual_band_eq20=cal.residual_band_eq20, dynamics=cal.dynamics)


def test_constant_model_keeps_the_thesis_fit(calibration_log):
    """gain_model='constant' is eq 20's least squares: the in-sample band is the thesis's number."""
    cal = calibrate_log(calibration_log, gain_model="constant")
    assert cal.gain_error is None and cal.residual_band == cal.residual_band_eq20
    with pytest.raises(InputError, match=r"gain_model must be one of"):
        calibrate_log(calibration_log, gain_model="spline")


def test_stage_dynamics_remove_inertia_and_damping():
    """On a sinusoidal slider motion with eq 19 exact, the load force is eq 19 - m x'' - c x' to the
    Savitzky-Golay filter's error at 1 Hz: a quadratic over +-T = 25 ms attenuates x'' by ~(w T)^2 3/14 = 0.5 %."""
    t = np.arange(0.0, 4.0, 1e-3)
    x = 2e-3 * np.sin(2 * np.pi * 1.0 * t)
    i = np.full_like(t, 0.5)
    from sensgrip.estimation.force import THESIS_ACTUATOR_FORCE, ForceCalibration

    cal = ForceCalibration(params=THESIS_ACTUATOR_FORCE, parameter_names=("a", "b", "c", "k"), covariance=np.zeros((4, 4)),
                           residual_std=0.0, residual_band=0.0, current_rel_uncertainty=0.0, n_samples=10,
                           dynamics=StageDynamics(moving_mass=0.17, damping=0.6, rel_uncertainty=0.1))
    quasi = estimate_force_with_uncertainty(cal, i, x).force
    load = estimate_force_with_uncertainty(cal, i, x, t)
    w = 2 * np.pi
    expected = quasi - 0.17 * (-w * w * x) - 0.6 * (2e-3 * w * np.cos(w * t))
    inner = slice(100, -100)
    np.testing.assert_allclose(load.force[inner], expected[inner], rtol=0, atol=5e-3 * 0.17 * w * w * 2e-3)
    # the band holds the mass's 10 % uncertainty times the (0.5 % attenuated, see above) acceleration
    assert np.all(load.sigma[inner] >= 0.99 * 0.1 * 0.17 * np.abs(w * w * x[inner]))
    # a stamp 0.4 step off the grid is no uniform sampling (a gap is: tests/estimation/test_log_clock.py)
    t_bad = t.copy()
    t_bad[10] += 4e-4
    with pytest.raises(InputError, match=r"t_s is no uniform sampling: .* needs uniformly spaced samples"):
        slider_motion(t_bad, x)
    with pytest.raises(InputError, match=r"moving_mass must be a positive finite number \[kg\], got 0.0"):
        StageDynamics(moving_mass=0.0, damping=0.1)


def test_slider_motion_takes_a_jittered_clock():
    """Sample instants jittered by up to 2 % of the 1 ms step (steps within 4 %, a logging PC):
    x'' stays within the quantisation's own noise.

    x = 2 mm sin(pi t) (the grasp's few mm/s) at jittered instants, read without noise: the
    filter's uniform-step error is v eps filtered by the x'' taps, ~v sigma_eps |taps| = 6e-3 m/s
    x 1.2e-5 s x ~1.5e3 /s^2 ~ 1e-4 m/s^2 rms (measured 7e-5), below what the 1 um quantisation leaves
    (DYNAMICS_WINDOW notes); bound 5e-4 m/s^2 (1e-4 N through the 0.17 kg moving mass, far below
    F^'s sigma).  Steps that do not fit a uniform grid within a quarter step are refused (a dropped
    sample is a gap: tests/estimation/test_log_clock.py).
    """
    rng = np.random.default_rng(4)
    n = 20_000
    t = np.arange(n) * 1e-3 + rng.uniform(-0.02, 0.02, n) * 1e-3
    w = np.pi
    x = 2e-3 * np.sin(w * t)
    v, acc = slider_motion(t, x)
    inner = slice(100, -100)
    assert float(np.sqrt(np.mean((acc[inner] + w * w * x[inner]) ** 2))) < 5e-4
    assert float(np.max(np.abs(v[inner] - 2e-3 * w * np.cos(w * t[inner])))) < 1e-5  # 0.2 % of the 6 mm/s peak
    assert SAMPLING_JITTER_RTOL < 1.0  # a dropped sample doubles a step
    t_bad = np.arange(n) * 1e-3
    t_bad[500] += 0.3e-3
    with pytest.raises(InputError, match=r"stamp 500 \(t = 0.500300 s\) lies 0.3 ms off the best uniform 1 ms grid"):
        slider_motion(t_bad, x)


def _two_line_rows(seed: int):
    """Rows read through the twin's two encoder lines (see the test above), with their periods."""
    rng = np.random.default_rng(seed)
    i, x, f = _rows(rng, _gp_gain(rng, 0.0133, 0.3), noise=2e-4)
    phase = rng.uniform(0.0, 2.0 * np.pi, 2)
    x_read = x + np.abs(i) * (2e-6 * np.sin(2.0 * np.pi * x / 0.25e-3 + phase[0])
                              + 7e-6 * np.sin(2.0 * np.pi * x / 0.125e-3 + phase[1]))
    return i, x_read, f, (0.125e-3, 0.25e-3)


def test_located_rows_are_a_fixed_point_of_the_location_map():
    """A location solves x = g(x) (gain_error._location_map) to the stated tolerance: one more plain pass from
    the positions it returns moves no row by more than ENCODER_POSITION_TOL (1 nm; a factor 2 for the last
    pass's own rounding), in fewer passes than the cap; the fit records every round's passes, none dropped."""
    from sensgrip.estimation import gain_error as ge
    from sensgrip.estimation.force import calibration_design_matrix

    for seed in range(4):
        i, x_read, f, periods = _two_line_rows(seed)
        fit = fit_gain_error(i, x_read, f, rho=0.0133, encoder_periods=periods)
        assert len(fit.location_passes) == ge.ENCODER_REML_ROUNDS - 1 and fit.dropped_rounds == ()
        assert all(1 <= n < ge.ENCODER_ITERATIONS for n in fit.location_passes), fit.location_passes
        hyper = (fit.rho, fit.length_scale, fit.white_std, fit.current_noise)
        a_mat = calibration_design_matrix(i, x_read, 0.0, False)
        where = ge._locate_rows(a_mat, f, i, x_read, x_read, np.log(hyper), periods)
        assert where.settled and where.passes < ge.ENCODER_ITERATIONS and where.change <= ge.ENCODER_POSITION_TOL
        again = ge._location_map(a_mat, f, i, x_read, np.asarray(where.positions), hyper, periods)
        assert np.max(np.abs(again - where.positions)) <= 2.0 * ge.ENCODER_POSITION_TOL


def test_location_that_never_settles_is_refused_naming_the_row_and_tolerance(monkeypatch):
    """One pass cannot settle rows read with a 10 um periodic error (the first pass moves them by microns):
    with ENCODER_ITERATIONS = 1 no location round settles and the fit raises SolverError (house rule: a solver
    that does not converge says so) naming the row, its last change [m] and the tolerance."""
    from sensgrip.errors import SolverError
    from sensgrip.estimation import gain_error as ge

    i, x_read, f, periods = _two_line_rows(0)
    monkeypatch.setattr(ge, "ENCODER_ITERATIONS", 1)
    with pytest.raises(SolverError, match=r"did not settle in any of the 2 location rounds \(last: 1 passes, last "
                                          r"change [0-9.e-]+ m at row \d+ \(I = [0-9.]+ A, X = .* m\), tolerance 1e-09 m\)"):
        fit_gain_error(i, x_read, f, rho=0.0133, encoder_periods=periods)
    # without the location (readings only) there is nothing to settle: the same rows fit
    assert fit_gain_error(i, x_read, f, rho=0.0133, encoder_periods=periods, locate_rows=False).dropped_rounds == ()


def test_an_unsettled_round_is_left_out_and_recorded(monkeypatch):
    """A location round reported unsettled (here forced on the first located round) is not kept even where its
    likelihood is the highest: the fit equals the one whose comparison holds only the other rounds, and
    dropped_rounds says which round and why; the calibration file and its JSON carry the record."""
    from sensgrip.estimation import gain_error as ge

    i, x_read, f, periods = _two_line_rows(1)
    real = ge._locate_rows
    calls = []

    def first_unsettled(*args):
        where = real(*args)
        calls.append(where)
        if len(calls) == 1:
            return ge.RowLocation(where.positions, where.passes, 5e-9, False, 3)
        return where

    monkeypatch.setattr(ge, "_locate_rows", first_unsettled)
    fit = fit_gain_error(i, x_read, f, rho=0.0133, encoder_periods=periods)
    assert len(fit.dropped_rounds) == 1
    assert fit.dropped_rounds[0].startswith("round 2 of 3: the rows' located positions did not settle")
    assert "last change 5e-09 m at row 3, tolerance 1e-09 m" in fit.dropped_rounds[0]
    # the kept positions are not the dropped round's
    assert fit.row_positions is None or not np.array_equal(fit.row_positions, calls[0].positions)
    cal = _kriging_calibration(fit, current_rel_uncertainty=0.0133, n_samples=i.size)
    back = parse_calibration(format_calibration(cal))
    assert back.gain_error.dropped_rounds == fit.dropped_rounds
    assert back.gain_error.location_passes == fit.location_passes


def test_row_covariance_is_the_sigma_the_fit_used():
    """``row_covariance`` at the fit's own S gives back the parameter covariance the fit states:
    ``inv(A^T Sigma^-1 A)`` scaled by ``(n - p) / (n - p - 2 h)`` (module notes, "Covariance").  Two
    encoder lines, so the encoder correlation on the located rows is part of it.  rtol 1e-8: the fit
    solves through a Cholesky factor, the check through LU, both on a well-conditioned 24 x 24 Sigma."""
    rng = np.random.default_rng(5)
    i, x, f = _rows(rng, _gp_gain(rng, 0.0133, 0.3), noise=2e-4)
    x_read = x + np.abs(i) * 7e-6 * np.sin(2.0 * np.pi * x / 0.125e-3 + 0.4)
    fit = fit_gain_error(i, x_read, f, rho=0.0133, encoder_periods=(0.125e-3, 0.25e-3))
    s = force_constant(fit.position, *fit.theta[:3]) * fit.current
    sigma = fit.row_covariance(s)
    assert np.allclose(sigma, sigma.T, rtol=1e-12, atol=0.0)  # symmetric up to the round-off of cos(2 pi (x_j - x_l) / p)
    a_mat = calibration_design_matrix(fit.current, fit.position, fit.x0, fit.fit_offset)
    n, p = a_mat.shape
    cov = np.linalg.inv(a_mat.T @ np.linalg.solve(sigma, a_mat)) * ((n - p) / (n - p - 2 * N_HYPERPARAMETERS))
    assert np.allclose(cov, fit.covariance, rtol=1e-8, atol=0.0)
    with pytest.raises(InputError, match=r"row_covariance: force_scale must have one value per row, shape \(24,\), "
                                         r"got \(3,\)"):
        fit.row_covariance(s[:3])


def _likelihood_case(rng: np.random.Generator, periods: tuple[float, ...]):
    """Rows (with a few negative currents, so the kernel's sign classes matter), the design matrix,
    S from the OLS theta and the encoder correlation: what fit_gain_error hands its likelihood."""
    from sensgrip.estimation.force import calibration_design_matrix  # noqa: PLC0415

    i, x, f = _rows(rng, _gp_gain(rng, 0.0133, 0.3), noise=2e-4)
    i = np.where(np.arange(i.size) % 5 == 0, -i, i)
    a_mat = calibration_design_matrix(i, x, 0.0, False)
    theta = np.linalg.lstsq(a_mat, f, rcond=None)[0]
    s = force_constant(x, theta[0], theta[1], theta[2]) * i
    return a_mat, f, i, s, gain_error._encoder_correlation(x, periods)


@pytest.mark.parametrize("periods", [(), (0.125e-3, 0.25e-3)])
def test_likelihood_gradient_and_batch_are_the_likelihoods(periods):
    """The search's analytic gradient is the likelihood's slope (central differences over h = 1e-4 and
    h/2 in the log-parameters, Richardson-extrapolated: truncation ~h^4 times the fifth derivative, where
    a nearly singular Sigma makes the slope ~1e9, still ~1e-7 relative; round-off ~1e-14 f / h, ~1e-8
    relative; asserted to 1e-5 of the largest component), and the start grid's batch gives the point-by-point values (LU
    instead of Cholesky solves: round-off of matrices with condition numbers to ~1e8, measured
    <= 7e-10 relative; asserted to 1e-7)."""
    rng = np.random.default_rng(12)
    a_mat, f, i, s, enc = _likelihood_case(rng, periods)
    log_rho0 = np.log(0.0133)
    points = np.column_stack([log_rho0 + rng.normal(0.0, 0.7, 12), rng.uniform(-3.0, 1.5, 12),
                              np.log(2e-4) + rng.normal(0.0, 1.5, 12), np.log(1e-4) + rng.normal(0.0, 2.0, 12)])
    def central(q: np.ndarray, step: float) -> np.ndarray:
        return np.array([(gain_error._neg_reml(q + step * e, a_mat, f, i, s, log_rho0, enc)
                          - gain_error._neg_reml(q - step * e, a_mat, f, i, s, log_rho0, enc)) / (2 * step)
                         for e in np.eye(4)])

    h = 1e-4
    for q in points:
        value, grad = gain_error._neg_reml_gradient(q, a_mat, f, i, s, log_rho0, enc)
        assert value == gain_error._neg_reml(q, a_mat, f, i, s, log_rho0, enc)
        numeric = (4.0 * central(q, h / 2) - central(q, h)) / 3.0  # Richardson: the h^2 term cancels
        # relative to the largest component: where white noise far below the rows' makes the value
        # ~1e9, the differences' round-off in the small components scales with the value, not with them
        assert np.max(np.abs(grad - numeric)) <= 1e-5 * (np.max(np.abs(grad)) + 1.0), (q, grad, numeric)
    batch = gain_error._neg_reml_many(points, a_mat, f, i, s, log_rho0, enc)
    single = [gain_error._neg_reml(q, a_mat, f, i, s, log_rho0, enc) for q in points]
    np.testing.assert_allclose(batch, single, rtol=1e-7, atol=0)
