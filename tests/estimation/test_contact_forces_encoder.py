"""The encoder's periodic reading error identified on a half-contact pass and removed before the
full-contact branch fit (sensgrip.estimation.contact_forces, module notes)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensgrip.errors import InputError
from sensgrip.estimation.calibration import THESIS_ACTUATOR_FORCE
from sensgrip.estimation.contact_forces import (
    EncoderErrorFit,
    compliant_grasp,
    contact_force_table,
    encoder_error_from_pass,
    fit_full_contact_branch,
)
from sensgrip.estimation.force import (
    ForceCalibration,
    StageDynamics,
    estimate_force_with_uncertainty,
    slider_motion,
)
from sensgrip.mechanics import GripperModel, Pose
from sensgrip.units import MM, UM

PERIODS = (0.125 * MM, 0.25 * MM)
#: s_1, c_1, s_2, c_2 [m/A]: 4.3 um/A at 0.125 mm and 1.6 um/A at 0.25 mm, the size of the twin's lines
TRUE_COEF = np.array([4.0 * UM, 1.5 * UM, -1.0 * UM, 1.2 * UM])
D = 93.0 * MM
K_DISK = 3.0e4  # [N/m] the twin's default disk stiffness (sensgrip.twin.imperfections)


@pytest.fixture(scope="module")
def gripper() -> GripperModel:
    from sensgrip.design.loader import load_design

    return GripperModel(load_design("nylon"))


def _calibration(dynamics: StageDynamics | None) -> ForceCalibration:
    return ForceCalibration(params=THESIS_ACTUATOR_FORCE, parameter_names=("a", "b", "c", "k"),
                            covariance=np.zeros((4, 4)), residual_std=0.0, residual_band=0.0,
                            current_rel_uncertainty=0.0, n_samples=24, run_repeatability_std=0.0, dynamics=dynamics)


def _pass(cal: ForceCalibration, coef: np.ndarray, noise: float, seed: int = 0):
    """A half-contact-like pass at 1 mm/s, 1 kHz: the reading X^ = X + e(X^, I) (the model's form), the
    true force F(X) = 0.3 N + 600 N/m (X - 1.5 mm) + 40 N/m/mm (X - 1.5 mm)^2, the current that makes the
    calibration's F^ exact on the true X, and F^ computed from (I, X^) as an estimator sees it."""
    t = np.arange(0.0, 3.0, 1e-3)
    x_read = 1.5 * MM + 1.0e-3 * t
    # the current first from the ramp, then once more from the true X (the error is ~1e-3 of X's travel)
    i = np.full(t.size, 0.5)
    for _ in range(3):
        e = EncoderErrorFit(PERIODS, coef, np.zeros((coef.size, coef.size)), 0.0).error(x_read, i)
        x_true = x_read - e
        dx = x_true - 1.5 * MM
        f_true = 0.3 + 600.0 * dx + 40.0e3 * dx ** 2
        v, acc = slider_motion(t, x_true)
        dyn = 0.0 if cal.dynamics is None else cal.dynamics.moving_mass * acc + cal.dynamics.damping * v
        p = cal.params
        kf = p.a * x_true ** 2 + p.b * x_true + p.c
        i = (f_true + dyn + p.k * (x_true - p.x0) - p.offset) / kf
    f_hat = estimate_force_with_uncertainty(cal, i, x_read, t).force
    f_hat = f_hat + noise * np.random.default_rng(seed).standard_normal(t.size)
    return t, i, x_read, f_hat, e


@pytest.mark.parametrize("dynamics", [None, StageDynamics(moving_mass=0.17, damping=0.6)])
def test_the_periodic_error_is_recovered_from_a_pass(dynamics) -> None:
    """Noise-free: the model is exact (the true force a quadratic, within the cubic trend), the
    coefficients within 1e-3 um/A (measured ~1e-5) with and without the stage dynamics.  Ignoring the
    dynamics (F^ moved by m w^2 e, ~40 % of K e at 1 mm/s) would misjudge them by more than 0.5 um/A
    (measured 1.1): the dynamics' columns are needed and the test can fail."""
    cal = _calibration(dynamics)
    t, i, x, f, e = _pass(cal, TRUE_COEF, 0.0)
    fit = encoder_error_from_pass(t, i, x, f, cal, np.arange(t.size), PERIODS)
    assert fit is not None
    np.testing.assert_allclose(fit.coefficients, TRUE_COEF, atol=1e-3 * UM)
    assert float(np.sqrt(np.mean((fit.error(x, i) - e) ** 2))) < 1e-3 * UM
    if dynamics is not None:
        blind = encoder_error_from_pass(t, i, x, f, _calibration(None), np.arange(t.size), PERIODS)
        assert blind is not None and float(np.max(np.abs(blind.coefficients - TRUE_COEF))) > 0.5 * UM


def test_the_stated_sigma_covers_the_noise() -> None:
    """F^ noise 5 mN per sample over 3000 samples: each coefficient within 3 of its stated sigma (measured
    <= 2.4), that sigma 0.05-0.5 um/A (measured 0.14-0.18: 5 mN / (1200 N/m x 0.6 A) / sqrt(1500)),
    the reading error within 0.5 um rms (measured 0.24) and its stated per-sample sigma not zero."""
    cal = _calibration(StageDynamics(moving_mass=0.17, damping=0.6))
    t, i, x, f, e = _pass(cal, TRUE_COEF, 5e-3)
    fit = encoder_error_from_pass(t, i, x, f, cal, np.arange(t.size), PERIODS)
    assert fit is not None
    sigma = np.sqrt(np.diag(fit.covariance))
    assert np.all((sigma > 0.05 * UM) & (sigma < 0.5 * UM))
    assert np.all(np.abs(fit.coefficients - TRUE_COEF) <= 3.0 * sigma)
    assert float(np.sqrt(np.mean((fit.error(x, i) - e) ** 2))) < 0.5 * UM
    assert np.all(fit.error_sigma(x, i) > 0)


def test_no_error_gives_coefficients_near_zero() -> None:
    """A reading without a periodic error: the fitted amplitudes within 3 sigma of zero (noise only)."""
    cal = _calibration(StageDynamics(moving_mass=0.17, damping=0.6))
    t, i, x, f, _ = _pass(cal, np.zeros(4), 5e-3, seed=1)
    fit = encoder_error_from_pass(t, i, x, f, cal, np.arange(t.size), PERIODS)
    assert fit is not None
    assert np.all(np.abs(fit.coefficients) <= 3.0 * np.sqrt(np.diag(fit.covariance)))


def test_a_short_pass_keeps_the_periods_it_can_tell() -> None:
    """A period with fewer than 4 whole cycles in the pass cannot be told from the trend: on 0.9 mm
    the 0.25 mm period is left out and the 0.125 mm one still found (within 0.3 um/A, measured 0.12:
    the 0.25 mm error's slope is then partly in the trend), on 0.4 mm neither (None), as with no period at all."""
    cal = _calibration(None)
    t, i, x, f, _ = _pass(cal, TRUE_COEF, 0.0)
    short = encoder_error_from_pass(t, i, x, f, cal, np.arange(900), PERIODS)  # 0.9 mm
    assert short is not None and short.periods == PERIODS[:1]
    np.testing.assert_allclose(short.coefficients, TRUE_COEF[:2], atol=0.3 * UM)
    assert encoder_error_from_pass(t, i, x, f, cal, np.arange(400), PERIODS) is None  # 0.4 mm
    assert encoder_error_from_pass(t, i, x, f, cal, np.arange(t.size), ()) is None


def test_bad_input_is_refused() -> None:
    cal = _calibration(None)
    t, i, x, f, _ = _pass(cal, TRUE_COEF, 0.0)
    with pytest.raises(InputError, match=r"rows must be contiguous sample indices"):
        encoder_error_from_pass(t, i, x, f, cal, np.arange(0, t.size, 2), PERIODS)
    with pytest.raises(InputError, match=r"calibration must be a ForceCalibration, got dict"):
        encoder_error_from_pass(t, i, x, f, {}, np.arange(t.size), PERIODS)
    with pytest.raises(InputError, match=r"2 periods need 4 coefficients"):
        EncoderErrorFit(PERIODS, np.zeros(3), np.zeros((3, 3)), 0.0)
    with pytest.raises(InputError, match=r"periods must be a positive finite number \[m\], got 0.0"):
        EncoderErrorFit((0.0,), np.zeros(2), np.zeros((2, 2)), 0.0)


def test_the_removal_s_uncertainty_widens_the_disk_stiffness_sigma(gripper) -> None:
    """A locked clamping-releasing branch (as test_contact_forces_compliant builds it) with a removed
    encoder error whose coefficients carry 1 um/A of 1-sigma: the disk's sigma grows (the removal's
    modes tilt X along the branch) and the estimate itself does not move."""
    table = contact_force_table(gripper, D)
    touch = compliant_grasp(gripper, D, K_DISK, table.x_lock, 5.0)
    t = np.linspace(0.0, 2.0, 6000)
    force = np.interp(t, [0.0, 1.0, 2.0], [float(touch.force[0]) + 0.01, 4.5, float(touch.force[0]) + 0.01])
    x = touch.position(force) + 1e-6 * np.random.default_rng(4).standard_normal(t.size)
    path = np.where(t <= 1.0, 1, -1)
    pose = np.full(t.size, Pose.FULL_CONTACT)
    current = 0.4 + 0.15 * force  # [A] the order of the rig's coil current at those forces
    plain = fit_full_contact_branch(x, force, path, 0, D, gripper, pose=pose)
    enc = EncoderErrorFit(PERIODS, np.zeros(4), (1.0 * UM) ** 2 * np.eye(4), 0.0)
    wide = fit_full_contact_branch(x, force, path, 0, D, gripper, pose=pose, encoder=enc, current=current)
    assert plain is not None and wide is not None
    assert wide.stiffness == plain.stiffness
    assert wide.stiffness_sigma > 1.2 * plain.stiffness_sigma
    with pytest.raises(InputError, match=r"encoder needs current"):
        fit_full_contact_branch(x, force, path, 0, D, gripper, pose=pose, encoder=enc)


def test_a_twin_grasp_s_reading_error_is_removed_in_full_contact(calibration_log, twin_backend) -> None:
    """On a twin grasp (93 mm, symmetric fingers, seed 0) the error identified on the clamping
    half-contact pass, applied on the full-contact branch that follows, leaves less than 0.6 of the
    reading error's rms there (against the twin's true X; measured 6.5 -> 1.9 um, with the session's
    calibration log without stage dynamics) and less than half of its slope against F^ (the slope is
    what the disk's stiffness reads: measured -10.5 -> -1.1 um/N)."""
    import dataclasses

    from sensgrip.backends.twin import TwinBackend
    from sensgrip.estimation.analyze import _without_encoder_error
    from sensgrip.estimation.calibration_file import calibrate_log
    from sensgrip.estimation.pose import Path, detect_contact_onsets, label_paths
    from sensgrip.experiments import Grasp, run

    cal = calibrate_log(calibration_log, encoder_periods=PERIODS[:1])
    imp = dataclasses.replace(twin_backend.config.imperfections, finger_onset_spread=0.0)
    sym = TwinBackend.from_config(dataclasses.replace(twin_backend.config, imperfections=imp))
    log = run(Grasp(diameter=D, periods=1.5), sym, seed=0)
    t, i, x = log.time, log.channel("i_vcm_a"), log.channel("x_act_m")
    f = estimate_force_with_uncertainty(cal, i, x, t).force
    codes = label_paths(x)
    pose = detect_contact_onsets(t, f, x, interval=0.2 * MM, path=codes)
    full = pose.onset(Pose.FULL_CONTACT, Path.CLAMPING)
    assert full is not None
    notes: list[str] = []
    corrected, _, fit = _without_encoder_error(t, i, x, f, cal, codes, pose.pose, full.index, None, 0.2 * MM, notes)
    assert fit is not None, notes
    end = full.index + int(np.argmax(codes[full.index:] != codes[full.index]))
    rows = np.arange(full.index, end)
    err_read = x[rows] - log.ground_truth("true_x_act_m")[rows]
    err_left = corrected[rows] - log.ground_truth("true_x_act_m")[rows]

    def rms(e: np.ndarray) -> float:
        return float(np.std(e))  # the encoder's run zero is a constant: the spread is what matters

    assert rms(err_left) < 0.6 * rms(err_read)
    slope_read = abs(np.polyfit(f[rows], err_read, 1)[0])
    slope_left = abs(np.polyfit(f[rows], err_left, 1)[0])
    assert slope_left < 0.5 * slope_read
    assert math.isfinite(fit.rms)
