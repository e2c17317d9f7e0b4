"""F^ at a robot's closing speed: the stage-dynamics correction's derivatives and their band.

In the lock the stage rings at its contact mode (40-70 Hz); the 51 ms Savitzky-Golay window of x''
does not pass it, and at 1 rad/s F^ carried ~0.2 N of ``m x''`` as error, with ~77 % of the samples
within their 95 % band (benchmarks/force_at_speed.py).  In motion, the encoder's position-periodic
error reads as a vibration that a short window would take for motion.  The fix (module notes of
:mod:`sensgrip.estimation.force`, "Motion the filters do not resolve"): the short window at rest,
the long one in motion, and ``(m u)^2 E[(rho - G w)^2]`` in the band, rho the true ringing per unit
read through the short window's gain and the reading's slope ``1 + s sin(phi)``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.signal import savgol_coeffs, savgol_filter

from sensgrip.errors import InputError
from sensgrip.estimation.calibration_file import calibrate_log, dynamics_from_chirp
import sensgrip.estimation.analyze as analyze_module
from sensgrip.design.loader import load_design
from sensgrip.estimation.analyze import analyze
from sensgrip.estimation.force import (
    DYNAMICS_SHORT_ORDER,
    ENCODER_COUNT,
    DYNAMICS_SHORT_WINDOW,
    READING_ERROR_AMPLITUDE,
    READING_ERROR_PERIOD,
    READING_SLOPE_PEAK,
    RESOLVED_SPEEDS,
    RING_GAIN_CORRECTION,
    RING_GAIN_MEAN,
    RING_GAIN_MEAN_SQUARE,
    SHORT_WINDOW_ATTENUATION,
    UNRESOLVED_NOISE_FLOOR,
    Z_95,
    ActuatorForceParams,
    ForceCalibration,
    StageDynamics,
    estimate_force_with_uncertainty,
    resolved_motion,
    slider_motion,
    stage_motion,
    unresolved_variance_factor,
)
from sensgrip.experiments import Chirp, Grasp, run
from sensgrip.units import MM, UM

FS = 1000.0  # [Hz] the rig's sample rate
RING_HZ = 50.0  # [Hz] the lock's contact mode on the twin's 92 mm disk (benchmarks/force_at_speed.py)


@pytest.fixture(scope="module")
def fast_grasp(twin_backend, calibration_log):
    """Rig seed 3 calibrated with its chirp's stage dynamics (``calibrate --frf``), and its 1.5-period
    92 mm grasp at 1 rad/s (Experiment 2's current at a robot's speed: ~5 mm/s at the touch)."""
    cal = calibrate_log(calibration_log)
    cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(run(Chirp(), twin_backend, seed=3), cal.params.k))
    log = run(Grasp(diameter=92.0 * MM, angular_frequency=1.0, periods=1.5), twin_backend, seed=3)
    return cal, log


def _band_shares(cal: ForceCalibration, log) -> tuple[float, float, float]:
    """Share of the twin's true actuator force within F^'s 95 % band: all samples, the ring-down (a true
    distal contact with the slider below the first of RESOLVED_SPEEDS) and the rms of F^ - F [N]."""
    x = log.channel("x_act_m")
    fe = estimate_force_with_uncertainty(cal, log.channel(cal.current_channel), x, log.time)
    err = fe.force - log.ground_truth("true_f_act_n")
    inside = np.abs(err) <= Z_95 * fe.sigma
    ring = (log.ground_truth("true_f_distal_n") > 0.0) & (np.abs(slider_motion(log.time, x)[0]) < RESOLVED_SPEEDS[0])
    return float(np.mean(inside)), float(np.mean(inside[ring])), math.sqrt(float(np.mean(err ** 2)))


def test_band_covers_the_true_force_of_a_1_rad_per_s_grasp(fast_grasp):
    """The 95 % band holds >= 90 % of the twin's true actuator force in the lock's ring-down and of the
    whole grasp, and F^ - F is <= 20 mN rms.

    The ring-down is where the band was wrong: stop 24's band (first-order reading gain, the noise
    floor subtracted from the motion) held 0.770 of this rig's ring-down samples (0.926 of the grasp,
    13.8 mN rms); now 0.96 (0.98, 14.4 mN: the mean correction G overshoots on this rig, whose lock sits
    where the reading's gain is above 1).  The phase model predicts >= 0.91 of the ringing-dominated
    samples within the band (test_band_covers_a_ringing_read_at_every_phase); 0.90 leaves this rig's
    quasi-static offset in the lock its share (the twin is seeded: the value is this rig's, not a
    draw; the samples are correlated, so no binomial margin applies).  Over 20 rigs
    (benchmarks/force_at_speed.py) the ring-down holds 0.969 median, the grasp 0.984 at 14.5 mN rms."""
    cal, log = fast_grasp
    whole, ring, rms = _band_shares(cal, log)
    assert ring >= 0.90
    assert whole >= 0.90
    assert rms <= 0.020


def test_band_covers_the_true_force_of_a_3_rad_per_s_grasp(fast_grasp, twin_backend):
    """At 3 rad/s (~15 mm/s) the band holds >= 93 % of the true force's samples (the target's lower
    end), the lock's impacts (x'' steps reached in motion) included: stop 24's held 0.908 on this rig,
    its in-motion term (0.41 of the unresolved motion) short of the 13 Hz stage mode the long window
    passes at ~0.73; the motion the long window misses is now banded whole (rho = 1 in motion).  Now
    0.970 on this rig; over 20 rigs 0.960 median, 0.935 worst (benchmarks/force_at_speed.py).  At most
    0.99: a band that holds every sample states nothing (the twin is seeded: this rig's value, not a
    draw)."""
    cal, _ = fast_grasp
    log = run(Grasp(diameter=92.0 * MM, angular_frequency=3.0, periods=1.5), twin_backend, seed=3)
    whole, _, rms = _band_shares(cal, log)
    assert 0.93 <= whole <= 0.99
    assert rms <= 0.060  # 20 rigs: 43.8 mN median, 58.6 worst


def test_ring_gain_moments_are_those_of_a_sinusoidal_reading_slope():
    """RING_GAIN_MEAN, RING_GAIN_MEAN_SQUARE and RING_GAIN_CORRECTION are the mean, mean square and
    least-squares gain of rho = 1 / (g (1 + s sin phi)) over a uniform phase (module notes): checked
    by quadrature on 4096 phases (a periodic integrand: the rectangle rule converges geometrically,
    1e-9 is round-off), with s = 2 pi e / p from the reading error's amplitude and period."""
    assert READING_SLOPE_PEAK == pytest.approx(2.0 * math.pi * READING_ERROR_AMPLITUDE / READING_ERROR_PERIOD)
    g, s = 1.0 - SHORT_WINDOW_ATTENUATION, READING_SLOPE_PEAK
    phi = np.arange(4096) * 2.0 * math.pi / 4096
    read = g * (1.0 + s * np.sin(phi))  # d per unit of the true ringing A
    rho = 1.0 / read
    assert RING_GAIN_MEAN == pytest.approx(float(np.mean(rho)), rel=1e-9)
    assert RING_GAIN_MEAN_SQUARE == pytest.approx(float(np.mean(rho ** 2)), rel=1e-9)
    # least squares of A on d over the phase: sum(A d) / sum(d^2) with A = 1
    assert RING_GAIN_CORRECTION == pytest.approx(float(np.sum(read) / np.sum(read ** 2)), rel=1e-9)
    # the factor at rest (w = 1) is E[(rho - G)^2], in motion (at_rest = 0, w = 0) 1
    assert unresolved_variance_factor(np.ones(1), np.ones(1))[0] == pytest.approx(
        float(np.mean((rho - RING_GAIN_CORRECTION) ** 2)), rel=1e-9)
    assert unresolved_variance_factor(np.zeros(1), np.zeros(1))[0] == pytest.approx(1.0, rel=1e-12)


def test_band_covers_a_ringing_read_at_every_phase():
    """A slider at rest ringing at 50 Hz (5 um: the twin's lock at 1 rad/s) read through the thesis's
    position-periodic error (10 um at 0.125 mm) at 32 phases of that error.  The true x'' per unit of
    the read difference d follows the phase model rho = 1 / (g (1 + s cos(2 pi X0 / p + phase))) to 6 %
    (the error's slope varies by +-0.25 rad over the ringing and the taps' gain is 0.804, not 0.80),
    0.83 to 2.5 over the phases; and the band of the unresolved-motion term holds the x'' error at
    >= 0.9 of them (the phase model: 0.906 of a uniform phase, missing only the tail where the
    reading's slope is below -0.96 s).  Stop 24's band (rho - 1 ~ -(e' + 1 - g), rms 0.41, no
    correction, the noise floor subtracted from u) held 0.59 of them."""
    t = np.arange(1000) / FS
    w = 2.0 * math.pi * RING_HZ
    x0 = 5.0 * MM
    x_true = x0 + 5.0 * UM * np.sin(w * t)
    a_true = -w * w * (x_true - x0)
    inner = slice(50, -50)
    e, p = READING_ERROR_AMPLITUDE, READING_ERROR_PERIOD
    g = 1.0 - SHORT_WINDOW_ATTENUATION
    inside = []
    for phase in np.arange(32) * 2.0 * math.pi / 32:
        x = x_true + e * np.sin(2.0 * math.pi * x_true / p + phase)
        motion = resolved_motion(t, x)  # at rest, no level: the short window wherever u > 0
        d = _short_window(x) - slider_motion(t, x)[1]
        rho_fit = float(a_true[inner] @ d[inner] / (d[inner] @ d[inner]))
        rho = 1.0 / (g * (1.0 + READING_SLOPE_PEAK * math.cos(2.0 * math.pi * x0 / p + phase)))
        assert rho_fit == pytest.approx(rho, rel=0.06)
        sigma = np.sqrt(unresolved_variance_factor(motion.weight.copy(), motion.at_rest)) * motion.unresolved
        err = np.abs(a_true - motion.acceleration)[inner]
        big = motion.unresolved[inner] > 0.0  # the noise-free ringing's zero crossings carry no band
        inside.append(bool(np.all(err[big] <= Z_95 * sigma[inner][big])))
    assert float(np.mean(inside)) >= 0.9


def test_stage_motion_is_what_the_estimate_removes():
    """Contract: F^ with stage dynamics is the quasi-static F^ less m x'' + c x' of stage_motion (the
    derivatives of resolved_motion at the estimate's level), rtol 1e-9: the same numbers in another
    order; a calibration without dynamics, or no time, is refused in one line."""
    t, x, current, base, dyn, static, fe = _static_and_dynamic()
    v, acc = stage_motion(dataclasses.replace(base, dynamics=dyn), current, x, t)
    np.testing.assert_allclose(fe.force, static.force - dyn.moving_mass * acc - dyn.damping * v, rtol=1e-9, atol=1e-12)
    with pytest.raises(InputError, match=r"stage_motion: the calibration holds no stage dynamics"):
        stage_motion(base, current, x, t)
    with pytest.raises(InputError, match=r"stage_motion: time is None"):
        stage_motion(dataclasses.replace(base, dynamics=dyn), current, x, None)


def test_analyze_models_the_mass_error_on_the_motion_the_estimate_removed(fast_grasp, monkeypatch):
    """analyze's relaxation fit models F^'s shared mass and damping errors on the x' and x'' F^ removed
    (stage_motion), not on the 51 ms window's alone: the error modes it hands the fit give, at any
    samples asked, exactly stage_motion's x'' (the same numbers).  Asked on the whole 1 rad/s grasp
    they differ from the long window's in the lock's ring-down (0.2 N of m x''); on this grasp's
    fitted free path the two coincide (the slider moves or nothing rings there)."""
    cal, log = fast_grasp
    fits, seen = [], []
    real_fit, real_modes = analyze_module.fit_free_relaxation, analyze_module.force_error_modes

    def fit_spy(*args, **kw):
        fits.append((args[3], kw["error_modes"]))  # the free-path mask and the modes' callable
        return real_fit(*args, **kw)

    def modes_spy(calibration, current, position, velocity=None, acceleration=None, **kw):
        seen.append(None if acceleration is None else np.array(acceleration))
        return real_modes(calibration, current, position, velocity, acceleration, **kw)

    monkeypatch.setattr(analyze_module, "fit_free_relaxation", fit_spy)
    monkeypatch.setattr(analyze_module, "force_error_modes", modes_spy)
    analyze(log, cal, load_design("nylon"))
    assert fits, "analyze fitted no relaxation"
    free, error_modes = fits[0]
    k = np.arange(free.size)
    seen.clear()
    error_modes(k)
    x = log.channel("x_act_m")
    acc = stage_motion(cal, log.channel(cal.current_channel), x, log.time)[1][k]
    assert seen[0] is not None
    np.testing.assert_allclose(seen[0], acc, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(acc - slider_motion(log.time, x)[1])) * cal.dynamics.moving_mass > 0.1  # old columns


def _ringing(seconds: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A slider at rest ringing at RING_HZ with 15 um (the lock at 1 rad/s): time, X, exact x''."""
    t = np.arange(int(seconds * FS)) / FS
    w = 2.0 * math.pi * RING_HZ
    x = 5.0 * MM + 15.0 * UM * np.sin(w * t)
    return t, x, -w * w * (x - 5.0 * MM)


def test_at_rest_the_short_window_follows_the_lock_ringing():
    """On a 50 Hz ringing of a slider at rest, the short window's x'' has the gain 1 - SHORT_WINDOW_ATTENUATION
    (which this checks against the filter's taps) where the 51 ms window passes < 5 %, and x'' is the
    long window's plus RING_GAIN_CORRECTION times the difference.

    Compared away from the ends (a half long window), where both are the centred filters; the gain is
    a least-squares slope of one sinusoid on another, exact to the window's ripple (1e-3)."""
    t, x, acc_true = _ringing()
    motion = resolved_motion(t, x)
    acc_long = slider_motion(t, x)[1]
    acc_short = _short_window(x)
    inner = slice(50, -50)
    gain = float(acc_short[inner] @ acc_true[inner] / (acc_true[inner] @ acc_true[inner]))
    assert gain == pytest.approx(1.0 - SHORT_WINDOW_ATTENUATION, abs=5e-3)
    assert abs(float(acc_long[inner] @ acc_true[inner] / (acc_true[inner] @ acc_true[inner]))) < 0.05
    # at rest the short window's difference, corrected (scipy's filter as the reference: round-off)
    np.testing.assert_allclose(motion.acceleration, acc_long + RING_GAIN_CORRECTION * (acc_short - acc_long),
                               rtol=1e-9, atol=1e-9)
    diff = np.abs(acc_short - acc_long)
    np.testing.assert_allclose(motion.unresolved, np.where(diff > _floor(), diff, 0.0), rtol=1e-9, atol=1e-9)
    assert np.all(motion.at_rest == 1.0) and np.all(motion.weight == 1.0)


def test_in_motion_a_position_periodic_reading_error_is_not_read_as_motion():
    """A slider at 5 mm/s read through a 10 um error of period 0.125 mm (the encoder's, thesis Fig. 13):
    a fake 40 Hz vibration of x'' amplitude e (2 pi v / p)^2 = 0.63 m/s^2.  Above RESOLVED_SPEEDS the
    derivatives are the long window's, which passes < 5 % of it (its gain at 40 Hz: -0.03); the short
    window alone would pass ~90 %."""
    v0, e, p = 5.0e-3, 10.0 * UM, 0.125 * MM
    assert v0 > RESOLVED_SPEEDS[1]
    t = np.arange(2000) / FS
    x_true = v0 * t
    x = x_true + e * np.sin(2.0 * math.pi * x_true / p)
    acc = resolved_motion(t, x).acceleration
    fake = e * (2.0 * math.pi * v0 / p) ** 2
    inner = slice(50, -50)
    assert float(np.max(np.abs(acc[inner]))) < 0.05 * fake


def _short_window(x: np.ndarray) -> np.ndarray:
    """x'' of the short window by scipy's own Savitzky-Golay filter (an independent implementation)."""
    n = int(round(DYNAMICS_SHORT_WINDOW * FS)) | 1
    return savgol_filter(x, n, DYNAMICS_SHORT_ORDER, deriv=2, delta=1.0 / FS, mode="interp")


def _floor() -> float:
    """The unresolved motion's noise floor [m/s^2]: UNRESOLVED_NOISE_FLOOR times the 1 um count's
    quantisation noise (count / sqrt(12)) through scipy's short-window x'' taps."""
    n = int(round(DYNAMICS_SHORT_WINDOW * FS)) | 1
    taps = savgol_coeffs(n, DYNAMICS_SHORT_ORDER, deriv=2, delta=1.0 / FS)
    return UNRESOLVED_NOISE_FLOOR * ENCODER_COUNT / math.sqrt(12.0) * float(np.sqrt(taps @ taps))


def test_blend_is_linear_in_the_long_window_speed():
    """Between the two RESOLVED_SPEEDS the derivatives move linearly, in the long window's |x'|, from the
    short window's to the long one's: on a constant 2 mm/s (halfway) with a 50 Hz ringing added, the
    weight is 0.5 to the ringing's leak into the long window's x' (+-0.05), x'' is that blend of the
    long window's and the corrected difference and the unresolved part the difference (scipy's filter
    as the short window's reference: rtol 1e-9, round-off between two implementations)."""
    t, x, _ = _ringing()
    x = x + 0.5 * (RESOLVED_SPEEDS[0] + RESOLVED_SPEEDS[1]) * t
    motion = resolved_motion(t, x)
    v_long, acc_long = slider_motion(t, x)
    acc_short = _short_window(x)
    diff = np.abs(acc_short - acc_long)
    np.testing.assert_allclose(motion.unresolved, np.where(diff > _floor(), diff, 0.0), rtol=1e-9, atol=1e-9)
    lo, hi = RESOLVED_SPEEDS
    weight = np.clip((hi - np.abs(v_long)) / (hi - lo), 0.0, 1.0)
    inner = slice(50, -50)
    assert np.all(np.abs(weight[inner] - 0.5) < 0.05)
    np.testing.assert_allclose(motion.at_rest, weight, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(motion.acceleration, acc_long + RING_GAIN_CORRECTION * weight * (acc_short - acc_long),
                               rtol=1e-9, atol=1e-9)


def test_band_holds_the_unresolved_motion_term():
    """Contract: with stage dynamics F^ removes m x'' + c x' and its variance is the quasi-static one plus
    (rel m x'')^2, (rel c x')^2 and (m u)^2 E[(rho - G w)^2], with the derivatives of resolved_motion
    at the level of the quasi-static sigma over m (module notes); rtol 1e-9: the same numbers summed
    in another order."""
    t, x, _, _, dyn, static, fe = _static_and_dynamic()
    # the short window where the unresolved motion exceeds the quasi-static sigma (over m)
    v, acc, unresolved, weight, at_rest = resolved_motion(t, x, static.sigma / dyn.moving_mass)
    assert 0.0 < np.mean(weight) < 1.0  # the level's blend is exercised
    np.testing.assert_allclose(fe.force, static.force - dyn.moving_mass * acc - dyn.damping * v, rtol=1e-9, atol=1e-12)
    g, r = RING_GAIN_CORRECTION * weight, 1.0 + at_rest * (RING_GAIN_MEAN - 1.0)
    r2 = 1.0 + at_rest * (RING_GAIN_MEAN_SQUARE - 1.0)
    var = (static.sigma ** 2 + (dyn.rel_uncertainty * dyn.moving_mass * acc) ** 2
           + (dyn.rel_uncertainty * dyn.damping * v) ** 2
           + (dyn.moving_mass * unresolved) ** 2 * (r2 - 2.0 * g * r + g * g))
    np.testing.assert_allclose(fe.sigma ** 2, var, rtol=1e-9)


def _static_and_dynamic():
    """The 1 s ringing at rest at 0.4 A: t, X, I, the plain calibration, stage dynamics (0.17 kg,
    0.6 N s/m) and F^ without and with them."""
    t, x, _ = _ringing()
    current = np.full(t.size, 0.4)
    base = _plain_calibration()
    dyn = StageDynamics(moving_mass=0.17, damping=0.6)
    static = estimate_force_with_uncertainty(base, current, x, t)
    fe = estimate_force_with_uncertainty(dataclasses.replace(base, dynamics=dyn), current, x, t)
    return t, x, current, base, dyn, static, fe


def _plain_calibration() -> ForceCalibration:
    """A thesis-like eq 19 calibration without gain error or run term (c = 5 N/A, K = 620 N/m)."""
    return ForceCalibration(params=ActuatorForceParams(a=0.0, b=0.0, c=5.0, k=620.0),
                            parameter_names=("a", "b", "c", "k"), covariance=np.diag([1e-6, 1e-8, 1e-10, 1e-6]),
                            residual_std=1e-3, residual_band=2e-3, current_rel_uncertainty=0.0, n_samples=24,
                            run_repeatability_std=0.0)


def test_below_the_level_the_long_window_is_kept():
    """A slider at rest with 0.35 um of white reading noise (the twin's encoder) and no ringing, at the
    level of a 6 mN sigma (a free-path sample's) over 0.17 kg: the short window's x'' noise (1.8 mN
    rms through the mass) stays below the noise floor and the level on all but its rarest samples, so
    at least 99 % of the samples keep the long window's derivatives exactly (the thesis's speed gains
    no noise), and a 50 Hz ringing of 15 um (~0.26 N of m x'') takes the short window on most of its
    samples (>= 80 %: not near its zero crossings)."""
    rng = np.random.default_rng(7)
    t = np.arange(3000) / FS
    x = 2.0 * MM + 0.35 * UM * rng.standard_normal(t.size)
    level = 6.0e-3 / 0.17
    acc = resolved_motion(t, x, level).acceleration
    assert np.mean(acc == slider_motion(t, x)[1]) >= 0.99
    t, x, acc_true = _ringing()
    acc = resolved_motion(t, x, level).acceleration
    acc_all = resolved_motion(t, x).acceleration
    inner = slice(50, -50)
    assert np.mean(acc[inner] == acc_all[inner]) >= 0.8


@pytest.mark.parametrize("level", [-1.0, np.ones(7)])
def test_a_negative_level_or_one_of_another_length_is_refused(level):
    """The level is one value or one per sample, >= 0: anything else is named in one line."""
    t, x, _ = _ringing(0.1)
    with pytest.raises(InputError, match=r"resolved_motion: level must be one value or one per sample, >= 0"):
        resolved_motion(t, x, level)
