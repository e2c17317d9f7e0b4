"""The stage's input delay: identified from the chirp's FRF, stored, and applied to F^.

A logged command is applied over the sample after it (zero-order hold on the sample clock that
latches the encoder), so the position at t_k belongs to a current earlier than the logged one;
uncorrected, F^ - F follows the slider's velocity at ~(K + K_gripper) tau.  The synthetic stage
here is the exact ZOH discretisation of a mass-spring-damper (scipy cont2discrete), whose FRF
from the held sequence to the sampled position has the phase of a delay of exactly half a
sample, plus ``hold`` whole samples by which the drive applies the command late.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.signal import cont2discrete, dlsim

from sensgrip.errors import InputError
from sensgrip.estimation.calibration_file import (
    CalibrationFileError,
    dynamics_from_chirp,
    format_calibration,
    parse_calibration,
)
from sensgrip.estimation.force import (
    ActuatorForceParams,
    ForceCalibration,
    StageDynamics,
    estimate_force_with_uncertainty,
    slider_motion,
)
from sensgrip.estimation.frf import identify_stage
from sensgrip.io.log import Log

FS = 1000.0  # [Hz] the rig's sample rate
K = 620.0  # [N/m] guide stiffness, the twin's stage (0.62 N/mm)
KF = 5.0  # [N/A] force constant, constant in X (a = b = 0)
FN, ZETA = 9.5, 0.03  # the twin's stage: 9.5 Hz (5.5.5), zeta 0.03
M = K / (2 * np.pi * FN) ** 2  # [kg]
C = 2 * ZETA * np.sqrt(K * M)  # [N s/m]


def _zoh_stage(command: np.ndarray, hold: int) -> np.ndarray:
    """Sampled position [m] of the bare stage under ``command`` [A] held over each sample, applied
    ``hold`` samples late (sample k: the state before command k - hold is applied)."""
    a = np.array([[0.0, 1.0], [-K / M, -C / M]])
    b = np.array([[0.0], [KF / M]])
    ad, bd, cd, dd, _ = cont2discrete((a, b, np.array([[1.0, 0.0]]), np.zeros((1, 1))), 1.0 / FS, method="zoh")
    applied = np.r_[np.full(hold, command[0]), command[:command.size - hold]]
    x0 = np.array([KF * command[0] / K, 0.0])  # at rest under the first command
    _, y, _ = dlsim((ad, bd, cd, dd, 1.0 / FS), applied, x0=x0)
    return y[:, 0]


def _chirp_log(hold: int, seed: int = 0, seconds: float = 60.0) -> Log:
    """Seeded white-noise excitation (as tests/estimation/test_estimation_frf.py) with 0.1 um encoder noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * FS)) / FS
    u = 0.1 + 0.02 * rng.standard_normal(t.size)
    x = _zoh_stage(u, hold) + 1e-7 * rng.standard_normal(t.size)
    return Log(t, {"i_cmd_a": u, "x_act_m": x})


def _calibration(dynamics: StageDynamics | None) -> ForceCalibration:
    """The synthetic stage's eq 19, exact, with a negligible covariance: what is left in F^ - F is the pairing."""
    return ForceCalibration(params=ActuatorForceParams(a=0.0, b=0.0, c=KF, k=K), parameter_names=("a", "b", "c", "k"),
                            covariance=np.diag([1e-6, 1e-8, 1e-10, 1e-6]), residual_std=1e-4, residual_band=2e-4,
                            current_rel_uncertainty=0.0, n_samples=24, dynamics=dynamics, run_repeatability_std=0.0)


def _grasp_like(hold: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A grasp's slow current ramps, smooth so that they do not ring the 9.5 Hz stage (which the
    51 ms derivative filter would then show as its own error): 0.3 (1 - cos(pi t)) A over 6 s (peak
    dI/dt 0.94 A/s, ~7 mN of K_f dI/dt tau at 1.5 ms); time, current, position."""
    t = np.arange(6000) / FS
    current = 0.3 * (1.0 - np.cos(np.pi * t))
    return t, current, _zoh_stage(current, hold)


@pytest.mark.parametrize("hold", [0, 1, 2])
def test_frf_fit_recovers_a_known_delay(hold):
    """tau = (hold + 1/2) / fs: the ZOH's phase is exactly -w T / 2.  Within 3 of the fit's own
    1-sigma (seed 0 is 0.3 sigma off; seeds 0-2 of this log fall within 2.1 sigma), and that sigma
    below 0.03 ms: 3 % of the 1 ms the correction is about."""
    fit = identify_stage(_chirp_log(hold), "i_cmd_a", "x_act_m")
    expected = (hold + 0.5) / FS
    assert 0.0 < fit.delay_std < 3e-5
    assert abs(fit.delay - expected) < 3.0 * fit.delay_std


def test_dynamics_from_chirp_carries_the_delay_with_m_and_c():
    """m and c as from f_n and zeta (within the FRF fit's 1 % on f_n and 10 % on zeta, window bias),
    the delay and its sigma as the FRF fit gave them, sourced "chirp"."""
    log = _chirp_log(1)
    fit = identify_stage(log, "i_cmd_a", "x_act_m")
    dyn = dynamics_from_chirp(log, K, source="chirp.npz")
    assert dyn.moving_mass == pytest.approx(M, rel=0.02)
    assert dyn.damping == pytest.approx(C, rel=0.15)
    assert (dyn.delay, dyn.delay_std, dyn.delay_source) == (fit.delay, fit.delay_std, "chirp")


def test_acausal_delay_is_refused():
    """A position logged 2 samples early (a shifted channel) fits tau = 0.5 - 2 = -1.5 ms: acausal."""
    log = _chirp_log(0)
    u, x = log.channel("i_cmd_a"), log.channel("x_act_m")
    shifted = Log(log.time[:-2], {"i_cmd_a": u[:-2], "x_act_m": x[2:]})
    with pytest.raises(InputError, match=r"ahead of the current .* acausal"):
        dynamics_from_chirp(shifted, K)


@pytest.mark.parametrize("hold", [1, 2])
def test_applied_delay_removes_the_velocity_proportional_error(hold):
    """Bare stage, true force on the load 0, so F^ is its error.  Without the delay it is
    K_f dI/dt tau (tau = 1.5 / 2.5 ms), i.e. ~K tau per unit of slider velocity (0.93 / 1.55 N s/m)
    on these quasi-static ramps (10 %: the residual m x'' + c x' of the filter); with the delay the
    FRF identified, both slopes fall below 3 % of that (the fit's tau is within ~0.03 ms of the
    truth: 2 % of tau) and the rms below 5 % (what the 51 ms filter leaves of m x'')."""
    dyn = dynamics_from_chirp(_chirp_log(hold), K)
    t, current, x = _grasp_like(hold)
    v = slider_motion(t, x)[0]
    di = np.gradient(current, t)
    inner = slice(100, -100)  # the derivative filter's end windows are not the question here
    slopes, per_di, rms = [], [], []
    for d in (dataclasses.replace(dyn, delay=0.0, delay_std=0.0, delay_source="not identified"), dyn):
        error = estimate_force_with_uncertainty(_calibration(d), current, x, t).force[inner]
        slopes.append(float(np.polyfit(v[inner], error, 1)[0]))
        per_di.append(float(np.polyfit(KF * di[inner], error, 1)[0]))
        rms.append(float(np.sqrt(np.mean(error ** 2))))
    tau = (hold + 0.5) / FS
    assert per_di[0] == pytest.approx(tau, rel=0.05)  # the error is the pairing's (5 %: filter residue)
    assert slopes[0] == pytest.approx(K * tau, rel=0.1)
    assert abs(per_di[1]) < 0.03 * tau
    assert abs(slopes[1]) < 0.03 * K * tau
    assert rms[1] < 0.05 * rms[0]


def test_window_at_a_time_with_previous_current_equals_the_whole_log():
    """previous_current makes a window's delayed current exactly the whole log's (same
    interpolation), so F^ agrees to rounding away from the derivative filter's window ends; without
    it the first ceil(tau / dt) samples hold the window's first current and carry the delay's
    effect as variance, and later samples agree with the previous_current call."""
    t, current, x = _grasp_like(1)
    dyn = StageDynamics(moving_mass=M, damping=C, delay=1.3e-3, delay_std=1e-5, delay_source="given")
    cal = _calibration(dyn)
    whole = estimate_force_with_uncertainty(cal, current, x, t)
    a, b = 2000, 2500
    window = estimate_force_with_uncertainty(cal, current[a:b], x[a:b], t[a:b], previous_current=current[:a])
    mid = slice(60, -60)  # beyond the 51-sample filter's half-window at both window ends
    np.testing.assert_allclose(window.force[mid], whole.force[a:b][mid], rtol=0, atol=1e-12)
    np.testing.assert_allclose(window.sigma[mid], whole.sigma[a:b][mid], rtol=1e-12)
    bare = estimate_force_with_uncertainty(cal, current[a:b], x[a:b], t[a:b])
    assert np.all(bare.sigma[:2] > window.sigma[:2])  # ceil(1.3) = 2 samples held
    np.testing.assert_array_equal(bare.sigma[2:], window.sigma[2:])
    np.testing.assert_array_equal(bare.force[2:], window.force[2:])


def test_previous_current_needs_a_delay():
    t, current, x = _grasp_like(0)
    with pytest.raises(InputError, match=r"previous_current is used only with time"):
        estimate_force_with_uncertainty(_calibration(StageDynamics(moving_mass=M, damping=C)), current, x, t,
                                        previous_current=current[:5])


def test_stage_dynamics_validates_the_delay():
    with pytest.raises(InputError, match=r"delay must be a non-negative finite number \[s\], got -0.001"):
        StageDynamics(moving_mass=M, damping=C, delay=-1e-3)
    with pytest.raises(InputError, match=r"delay_source must be one of .*'chirp'.*got 'fitted'"):
        StageDynamics(moving_mass=M, damping=C, delay=1e-3, delay_source="fitted")
    with pytest.raises(InputError, match=r"not identified is 0 s"):
        StageDynamics(moving_mass=M, damping=C, delay=1e-3, delay_source="not identified")
    assert StageDynamics(moving_mass=M, damping=C).delay_source == "not identified"
    assert StageDynamics(moving_mass=M, damping=C, delay=1e-3).delay_source == "given"


def test_calibration_file_round_trip_keeps_the_delay():
    dyn = StageDynamics(moving_mass=M, damping=C, source="chirp.npz", delay=1.0336e-3, delay_std=1.02e-5,
                        delay_source="chirp")
    back = parse_calibration(format_calibration(_calibration(dyn)))
    assert back.dynamics == dyn


def test_file_without_the_delay_reads_not_identified():
    """A [dynamics] table written before the delay was stored: tau = 0, "not identified"."""
    dyn = StageDynamics(moving_mass=M, damping=C, source="chirp.npz", delay=1e-3, delay_std=1e-5, delay_source="chirp")
    text = format_calibration(_calibration(dyn))
    old = "\n".join(line for line in text.splitlines() if not line.startswith("delay"))
    back = parse_calibration(old).dynamics
    assert (back.delay, back.delay_std, back.delay_source) == (0.0, 0.0, "not identified")
    assert (back.moving_mass, back.damping, back.source) == (dyn.moving_mass, dyn.damping, dyn.source)
    half = "\n".join(line for line in text.splitlines() if not line.startswith("delay_s "))
    with pytest.raises(CalibrationFileError, match=r"dynamics.delay_std_s without dynamics.delay_s"):
        parse_calibration(half)
    bad = text.replace('delay_source = "chirp"', 'delay_source = "guessed"')
    with pytest.raises(CalibrationFileError, match=r"delay_source must be one of"):
        parse_calibration(bad)


def test_calibrate_summary_reports_the_delay():
    """`sensgrip calibrate --json` shows what the file stores: the delay with its sigma and source."""
    from sensgrip.cli.estimate_cmd import calibration_summary

    dyn = StageDynamics(moving_mass=M, damping=C, delay=1.0e-3, delay_std=1e-5, delay_source="chirp")
    summary = calibration_summary(_calibration(dyn))["dynamics"]
    assert (summary["delay_s"], summary["delay_std_s"], summary["delay_source"]) == (1.0e-3, 1e-5, "chirp")
