"""F^ at a robot's closing speed: the stage-dynamics correction's derivatives and their band.

In the lock the stage rings at its contact mode (40-70 Hz); the 51 ms Savitzky-Golay window of x''
does not pass it, and at 1 rad/s F^ carried ~0.2 N of ``m x''`` as error, with ~77 % of the samples
within their 95 % band (benchmarks/force_at_speed.py).  In motion, the encoder's position-periodic
error reads as a vibration that a short window would take for motion.  The fix (module notes of
:mod:`sensgrip.estimation.force`, "Motion the filters do not resolve"): the short window at rest,
the long one in motion, and ``(kappa m |x''_short - x''_long|)^2`` in the band.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.signal import savgol_coeffs, savgol_filter

from sensgrip.errors import InputError
from sensgrip.estimation.calibration_file import calibrate_log, dynamics_from_chirp
from sensgrip.estimation.force import (
    DYNAMICS_SHORT_ORDER,
    ENCODER_COUNT,
    DYNAMICS_SHORT_WINDOW,
    RESOLVED_SPEEDS,
    SHORT_WINDOW_ATTENUATION,
    UNRESOLVED_MOTION_FACTOR,
    UNRESOLVED_NOISE_FLOOR,
    Z_95,
    ActuatorForceParams,
    ForceCalibration,
    StageDynamics,
    estimate_force_with_uncertainty,
    resolved_motion,
    slider_motion,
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


def test_band_covers_the_true_force_of_a_1_rad_per_s_grasp(fast_grasp):
    """The 95 % band holds >= 90 % of the twin's true actuator force samples, and F^ - F is <= 20 mN rms.

    Before the fix this grasp gave 0.785 of the samples within the band and 30.0 mN rms (the 51 ms
    window alone); now 0.926 and 13.8 mN.  Over 20 rigs (benchmarks/force_at_speed.py) the fix covers
    0.902 median, 0.830 worst, at 15.2 mN rms median (28 worst; the true derivatives give ~12): 0.90
    and 20 mN lie between the old value and this rig's (the twin is seeded: the value is this rig's,
    not a draw; the samples are correlated, so no binomial margin on ~9400 samples applies)."""
    cal, log = fast_grasp
    fe = estimate_force_with_uncertainty(cal, log.channel(cal.current_channel), log.channel("x_act_m"), log.time)
    err = fe.force - log.ground_truth("true_f_act_n")
    assert np.mean(np.abs(err) <= Z_95 * fe.sigma) >= 0.90
    assert math.sqrt(float(np.mean(err ** 2))) <= 0.020


def _ringing(seconds: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A slider at rest ringing at RING_HZ with 15 um (the lock at 1 rad/s): time, X, exact x''."""
    t = np.arange(int(seconds * FS)) / FS
    w = 2.0 * math.pi * RING_HZ
    x = 5.0 * MM + 15.0 * UM * np.sin(w * t)
    return t, x, -w * w * (x - 5.0 * MM)


def test_at_rest_the_short_window_follows_the_lock_ringing():
    """On a 50 Hz ringing of a slider at rest, x'' has the short window's gain (1 - SHORT_WINDOW_ATTENUATION,
    which this checks against the filter's taps) where the 51 ms window passes < 5 %.

    Compared away from the ends (a half long window), where both are the centred filters; the gain is
    a least-squares slope of one sinusoid on another, exact to the window's ripple (1e-3)."""
    t, x, acc_true = _ringing()
    v, acc, unresolved = resolved_motion(t, x)
    acc_long = slider_motion(t, x)[1]
    inner = slice(50, -50)
    gain = float(acc[inner] @ acc_true[inner] / (acc_true[inner] @ acc_true[inner]))
    assert gain == pytest.approx(1.0 - SHORT_WINDOW_ATTENUATION, abs=5e-3)
    assert abs(float(acc_long[inner] @ acc_true[inner] / (acc_true[inner] @ acc_true[inner]))) < 0.05
    # at rest the derivatives are the short window's alone (scipy's filter as the reference: round-off)
    np.testing.assert_allclose(acc, _short_window(x), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(unresolved, np.maximum(np.abs(acc - acc_long) - _floor(), 0.0), rtol=1e-9, atol=1e-9)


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
    _, acc, _ = resolved_motion(t, x)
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
    two filters' and the unresolved part their difference (scipy's filter as the short window's
    reference: rtol 1e-9, round-off between two implementations)."""
    t, x, _ = _ringing()
    x = x + 0.5 * (RESOLVED_SPEEDS[0] + RESOLVED_SPEEDS[1]) * t
    _, acc, unresolved = resolved_motion(t, x)
    v_long, acc_long = slider_motion(t, x)
    acc_short = _short_window(x)
    np.testing.assert_allclose(unresolved, np.maximum(np.abs(acc_short - acc_long) - _floor(), 0.0),
                               rtol=1e-9, atol=1e-9)
    lo, hi = RESOLVED_SPEEDS
    weight = np.clip((hi - np.abs(v_long)) / (hi - lo), 0.0, 1.0)
    inner = slice(50, -50)
    assert np.all(np.abs(weight[inner] - 0.5) < 0.05)
    np.testing.assert_allclose(acc, acc_long + weight * (acc_short - acc_long), rtol=1e-9, atol=1e-9)


def test_band_holds_the_unresolved_motion_term():
    """Contract: with stage dynamics F^ removes m x'' + c x' and its variance is the quasi-static one plus
    (rel m x'')^2, (rel c x')^2 and (kappa m |x''_short - x''_long|)^2, with the derivatives of
    resolved_motion at the level of the quasi-static sigma over m (module notes); rtol 1e-9: the same
    numbers summed in another order."""
    t, x, _ = _ringing()
    current = np.full(t.size, 0.4)
    base = ForceCalibration(params=ActuatorForceParams(a=0.0, b=0.0, c=5.0, k=620.0),
                            parameter_names=("a", "b", "c", "k"), covariance=np.diag([1e-6, 1e-8, 1e-10, 1e-6]),
                            residual_std=1e-3, residual_band=2e-3, current_rel_uncertainty=0.0, n_samples=24,
                            run_repeatability_std=0.0)
    dyn = StageDynamics(moving_mass=0.17, damping=0.6)
    static = estimate_force_with_uncertainty(base, current, x, t)
    fe = estimate_force_with_uncertainty(dataclasses.replace(base, dynamics=dyn), current, x, t)
    # the short window where the unresolved motion exceeds the quasi-static sigma (over m)
    v, acc, unresolved = resolved_motion(t, x, static.sigma / dyn.moving_mass)
    np.testing.assert_allclose(fe.force, static.force - dyn.moving_mass * acc - dyn.damping * v, rtol=1e-9, atol=1e-12)
    var = (static.sigma ** 2 + (dyn.rel_uncertainty * dyn.moving_mass * acc) ** 2
           + (dyn.rel_uncertainty * dyn.damping * v) ** 2
           + (UNRESOLVED_MOTION_FACTOR * dyn.moving_mass * unresolved) ** 2)
    np.testing.assert_allclose(fe.sigma ** 2, var, rtol=1e-9)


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
    _, acc, _ = resolved_motion(t, x, level)
    assert np.mean(acc == slider_motion(t, x)[1]) >= 0.99
    t, x, acc_true = _ringing()
    _, acc, _ = resolved_motion(t, x, level)
    _, acc_all, _ = resolved_motion(t, x)
    inner = slice(50, -50)
    assert np.mean(acc[inner] == acc_all[inner]) >= 0.8


@pytest.mark.parametrize("level", [-1.0, np.ones(7)])
def test_a_negative_level_or_one_of_another_length_is_refused(level):
    """The level is one value or one per sample, >= 0: anything else is named in one line."""
    t, x, _ = _ringing(0.1)
    with pytest.raises(InputError, match=r"resolved_motion: level must be one value or one per sample, >= 0"):
        resolved_motion(t, x, level)
