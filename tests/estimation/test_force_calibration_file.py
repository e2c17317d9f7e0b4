"""Eq 19 force with uncertainty; the calibration file: degeneracy checks, TOML round trip, validation."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from sensgrip.errors import InputError, LogFormatError, OutputFileError
from sensgrip.estimation.calibration_file import (
    dynamics_from_chirp,
    CalibrationFileError,
    calibrate_log,
    format_calibration,
    parse_calibration,
    read_calibration,
    write_calibration,
)
from sensgrip.estimation.force import (
    THESIS_ACTUATOR_FORCE,
    ForceCalibration,
    calibration_design_matrix,
    estimate_actuator_force,
    estimate_force_with_uncertainty,
)
from sensgrip.io.log import Log


def _synthetic_experiment1(masses=(0.0, 0.05, 0.1), currents=(0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4),
                           noise=0.01, seed=0) -> tuple[Log, np.ndarray]:
    """Settled rows of eq 19 with the thesis's parameters: X solved for each (m, I), F = m g plus noise."""
    rng = np.random.default_rng(seed)
    p = THESIS_ACTUATOR_FORCE
    rows_i, rows_x, rows_m = [], [], []
    for m in masses:
        for i in currents:
            # F_act(I, X) = m g has one root in the stroke: bisection on X
            lo, hi = -0.02, 0.03
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                if estimate_actuator_force(p, float(i), mid) > m * 9.80665:
                    lo = mid
                else:
                    hi = mid
            rows_i.append(i)
            rows_x.append(0.5 * (lo + hi))
            rows_m.append(m)
    i, x, m = np.array(rows_i), np.array(rows_x), np.array(rows_m)
    # the force noise goes onto the position (what the rig's reading error does), small enough to stay linear
    x = x + rng.normal(0.0, noise / p.k, x.size)
    t = np.arange(i.size, dtype=float)
    return Log(t, {"i_vcm_a": i, "x_act_m": x, "load_mass_kg": m}), np.array([p.a, p.b, p.c, p.k])


def test_calibration_recovers_known_parameters_within_three_sigma():
    """Seeded synthetic Experiment 1 on the thesis parameters: each fitted parameter within 3 standard errors."""
    log, truth = _synthetic_experiment1()
    cal = calibrate_log(log)
    values = np.array([cal.params.a, cal.params.b, cal.params.c, cal.params.k])
    assert np.all(np.abs(values - truth) <= 3.0 * cal.standard_errors)


def test_force_sigma_is_parameter_propagation_plus_residual_plus_current_terms():
    """sigma^2 = g^T C g + s^2 + (rho K_f I)^2 + r^2 (run repeatability), term by term, on a hand-made covariance."""
    cov = np.diag([100.0**2, 2.0**2, 0.01**2, 3.0**2])
    cal = ForceCalibration(params=THESIS_ACTUATOR_FORCE, parameter_names=("a", "b", "c", "k"), covariance=cov,
                           residual_std=0.02, residual_band=0.05, current_rel_uncertainty=0.01, n_samples=24,
                           run_repeatability_std=0.005)
    i, x = np.array([0.0, 0.5, 1.2]), np.array([0.0, 2e-3, 6e-3])
    est = estimate_force_with_uncertainty(cal, i, x)
    g = calibration_design_matrix(i, x)
    kf_i = (THESIS_ACTUATOR_FORCE.a * x**2 + THESIS_ACTUATOR_FORCE.b * x + THESIS_ACTUATOR_FORCE.c) * i
    expected = np.sqrt(np.einsum("ij,jk,ik->i", g, cov, g) + 0.02**2 + (0.01 * kf_i) ** 2 + 0.005**2)
    np.testing.assert_allclose(est.sigma, expected, rtol=1e-12)  # the same formula, only rounding apart
    np.testing.assert_allclose(est.force, estimate_actuator_force(THESIS_ACTUATOR_FORCE, i, x), rtol=0, atol=1e-15)
    # at I = 0, X = 0 only the residual scatter and the run repeatability are left
    assert est.sigma[0] == pytest.approx(np.hypot(0.02, 0.005), rel=1e-9)


@pytest.mark.parametrize("fit_offset", [False, True])
def test_force_sigma_with_a_full_covariance_equals_the_design_matrix_form(fit_offset):
    """The polynomial evaluation of g^T C g equals the (n, p) design-matrix form for any covariance."""
    rng = np.random.default_rng(2)
    p = 5 if fit_offset else 4
    a = rng.normal(size=(p, p)) * np.array([300.0, 5.0, 0.02, 3.0, 0.01][:p])
    cov = a @ a.T
    names = ("a", "b", "c", "k", "offset")[:p]
    params = dataclasses.replace(THESIS_ACTUATOR_FORCE, x0=0.4e-3)
    cal = ForceCalibration(params=params, parameter_names=names, covariance=cov, residual_std=0.0,
                           residual_band=0.0, current_rel_uncertainty=0.0, n_samples=24, run_repeatability_std=0.0)
    i, x = rng.uniform(-0.4, 1.4, 50), rng.uniform(-2e-3, 9e-3, 50)
    g = calibration_design_matrix(i, x, 0.4e-3, fit_offset)
    expected = np.sqrt(np.einsum("ij,jk,ik->i", g, cov, g))
    np.testing.assert_allclose(estimate_force_with_uncertainty(cal, i, x).sigma, expected, rtol=1e-9)


def test_calibration_file_round_trip(tmp_path):
    log, _ = _synthetic_experiment1()
    cal = calibrate_log(log, stage="rig-A", source_path="cal.csv", source_sha256="ab" * 32)
    path = tmp_path / "stage.toml"
    write_calibration(path, cal)
    back = read_calibration(path, stage="rig-A")
    assert back.params == cal.params  # repr() of a float round-trips exactly
    np.testing.assert_array_equal(back.covariance, cal.covariance)
    assert (back.stage, back.source_path, back.source_sha256, back.n_samples) == ("rig-A", "cal.csv", "ab" * 32, 24)
    assert back.residual_band == cal.residual_band and back.residual_std == cal.residual_std
    assert list(tmp_path.iterdir()) == [path]  # no temp file left behind


def test_calibration_file_refuses_another_stage_and_missing_fields(tmp_path):
    log, _ = _synthetic_experiment1()
    text = format_calibration(calibrate_log(log, stage="rig-A"))
    with pytest.raises(CalibrationFileError, match=r"belongs to stage 'rig-A', not to stage 'rig-B'"):
        parse_calibration(text, source="s.toml", stage="rig-B")
    with pytest.raises(CalibrationFileError, match=r"s.toml: missing field 'params.k'"):
        parse_calibration(text.replace("k = ", "kk = "), source="s.toml")
    with pytest.raises(CalibrationFileError, match=r"missing field 'covariance.matrix'"):
        parse_calibration(text.replace("matrix = ", "matrix_ = "), source="s.toml")
    with pytest.raises(CalibrationFileError, match=r"kind is 'sensgrip-size-model'"):
        parse_calibration(text.replace('kind = "sensgrip actuator-force calibration"', 'kind = "sensgrip-size-model"'))
    with pytest.raises(CalibrationFileError, match=r"not valid TOML"):
        parse_calibration("kind = ")
    for err in (CalibrationFileError,):
        assert issubclass(err, InputError)  # the CLI turns it into one line and exit code 2


def test_write_failure_leaves_no_file(tmp_path):
    log, _ = _synthetic_experiment1()
    cal = calibrate_log(log)
    with pytest.raises(OutputFileError, match=r"stage.toml: cannot create a file in .*missing-dir.* \(No such file"):
        write_calibration(tmp_path / "missing-dir" / "stage.toml", cal)
    assert list(tmp_path.iterdir()) == []


def test_degenerate_experiment1_logs_get_clear_errors():
    one_load, _ = _synthetic_experiment1(masses=(0.0,))
    with pytest.raises(InputError, match=r"one load only \(0 g in every row, like thesis Table 8\)"):
        calibrate_log(one_load)
    few, _ = _synthetic_experiment1(masses=(0.0, 0.05, 0.1, 0.15, 0.2), currents=(0.4, 1.0))
    with pytest.raises(InputError, match=r"too few steps: the 0 g load has 2 current step\(s\), at least 3"):
        calibrate_log(few)
    flat, _ = _synthetic_experiment1(currents=(0.6,) * 4)
    with pytest.raises(InputError, match=r"the current never changes \(0.6 A in every row\)"):
        calibrate_log(flat)
    tiny, _ = _synthetic_experiment1(masses=(0.0, 0.1), currents=(0.2, 0.6, 1.0))
    with pytest.raises(InputError, match=r"too few steps: 6 row\(s\)"):
        calibrate_log(tiny)
    log, _ = _synthetic_experiment1()
    no_mass = Log(log.time, {"i_vcm_a": log.channel("i_vcm_a"), "x_act_m": log.channel("x_act_m")})
    with pytest.raises(LogFormatError, match=r"load_mass_kg"):
        calibrate_log(no_mass)


def test_force_calibration_validates_its_fields():
    good = dict(params=THESIS_ACTUATOR_FORCE, parameter_names=("a", "b", "c", "k"), covariance=np.eye(4),
                residual_std=0.01, residual_band=0.03, current_rel_uncertainty=0.0, n_samples=10)
    ForceCalibration(**good)
    with pytest.raises(InputError, match=r"covariance must be a finite 4 x 4 matrix"):
        ForceCalibration(**{**good, "covariance": np.eye(3)})
    with pytest.raises(InputError, match=r"residual_std must be >= 0"):
        ForceCalibration(**{**good, "residual_std": -1.0})
    with pytest.raises(InputError, match=r"n_samples must be an integer > 4"):
        ForceCalibration(**{**good, "n_samples": 4})
    assert dataclasses.is_dataclass(ForceCalibration)


def test_twin_force_band_covers_most_true_samples(stage_calibration, grasp_log_92, twin_backend):
    """On a grasp log not used for the fit, the 95 % band covers at least 80 % of the true force samples.

    The calibration is the default (kriging gain error) with the stage dynamics of a chirp of the same rig
    (seed 3), and the estimate is given the log's time: the true force is the force on the load, which
    eq 19 alone misses by m x'' while the slider accelerates.  The figure (93-97 % over seeds) is measured
    by benchmarks/estimation_figures.py; this bound only guards against a band that lost a term
    (parameter-only bands cover ~50-70 %, the quasi-static band on this log 75 %)."""
    from sensgrip.experiments import Chirp, run

    cal = stage_calibration
    cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(run(Chirp(), twin_backend, seed=3), cal.params.k))
    est = estimate_force_with_uncertainty(cal, grasp_log_92.channel("i_vcm_a"), grasp_log_92.channel("x_act_m"),
                                          grasp_log_92.time)
    lo, hi = est.band()
    truth = grasp_log_92.ground_truth("true_f_act_n")
    assert np.mean((truth >= lo) & (truth <= hi)) >= 0.80


def test_cli_calibrate_with_encoder_periods_from_a_grasp(calibration_log, stage_calibration, grasp_log_92, tmp_path,
                                                          capsys):
    """`sensgrip calibrate LOG --encoder-periods-from GRASP` writes the period found in the grasp (the twin's
    0.125 mm line, to 0.5 %) and the parameters of calibrate_log with that period, to the file's 17 digits."""
    from sensgrip.cli.main import main
    from sensgrip.estimation.calibration_file import encoder_periods_from_log, read_calibration
    from sensgrip.io.formats import write_log

    write_log(calibration_log, tmp_path / "cal.npz")
    write_log(grasp_log_92, tmp_path / "g92.npz")
    out = tmp_path / "stage.toml"
    assert main(["calibrate", str(tmp_path / "cal.npz"), "--out", str(out),
                 "--encoder-periods-from", str(tmp_path / "g92.npz")]) == 0
    assert "encoder lines: 0.125" in capsys.readouterr().out  # the printed record names the line it took
    cal = read_calibration(out)
    periods = encoder_periods_from_log(grasp_log_92, stage_calibration)
    # the JSON says how the periods were chosen: the base lines, then the accepted candidates, in order
    assert main(["calibrate", str(tmp_path / "cal.npz"), "--out", str(tmp_path / "j.toml"), "--json",
                 "--encoder-periods-from", str(tmp_path / "g92.npz")]) == 0
    lines = json.loads(capsys.readouterr().out)["gain_error"]
    taken = lines["encoder_lines"]["base_m"] + [t["period_m"] for t in lines["encoder_lines"]["tests"] if t["accepted"]]
    assert lines["encoder_periods_m"] == pytest.approx(taken, rel=1e-15)
    assert all(t["gain"] is None or (t["gain"] > t["threshold"]) == t["accepted"]
               for t in lines["encoder_lines"]["tests"])
    assert cal.gain_error.encoder_periods == pytest.approx(periods, rel=1e-15)
    assert periods[0] == pytest.approx(0.125e-3, rel=5e-3)
    # the same two steps from Python: periods_from finds the period on a first fit, then refits with it
    # (the file's parameters are those of that refit: rtol 1e-12, the file's 17-digit reprs rebuilt)
    pooled = calibrate_log(calibration_log, periods_from=grasp_log_92)
    assert pooled.gain_error.encoder_periods == pytest.approx(periods, rel=1e-15)
    np.testing.assert_allclose(cal.gain_error.theta, pooled.gain_error.theta, rtol=1e-12)
    with pytest.raises(InputError, match="give encoder_periods or periods_from, not both"):
        calibrate_log(calibration_log, encoder_periods=periods, periods_from=grasp_log_92)
    with pytest.raises(InputError, match="gain_model='constant' \\(eq 20\\) has no such term"):
        calibrate_log(calibration_log, gain_model="constant", periods_from=grasp_log_92)
    assert main(["calibrate", str(tmp_path / "cal.npz"), "--out", str(tmp_path / "c.toml"), "--gain-model",
                 "constant", "--encoder-periods-from", str(tmp_path / "g92.npz")]) == 2
    assert not (tmp_path / "c.toml").exists()
    # a log with no stroke (the calibration log itself) finds no period: said, not silent
    assert main(["calibrate", str(tmp_path / "cal.npz"), "--out", str(tmp_path / "d.toml"),
                 "--encoder-periods-from", str(tmp_path / "cal.npz")]) == 0
    assert read_calibration(tmp_path / "d.toml").gain_error.encoder_periods == ()
    assert "no periodic reading error found" in capsys.readouterr().err


def _raw_step_log(noise_a: float, seed: int = 0, n_per_step: int = 400) -> Log:
    """Raw samples of a current-step sequence (0.1 to 1.4 A, each step held n_per_step samples at 1 kHz)
    read with white noise of noise_a, quantised to the shunt ADC's 61 uA, with a first-order settling at
    each step (a 3-sample time constant: the drive's current loop)."""
    rng = np.random.default_rng(seed)
    levels = np.repeat([0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4], n_per_step)
    current = np.empty(levels.size)
    current[0] = levels[0]
    for k in range(1, levels.size):
        current[k] = current[k - 1] + (levels[k] - current[k - 1]) / 3.0
    reading = np.round((current + rng.normal(0.0, noise_a, current.size)) / 61e-6) * 61e-6
    t = np.arange(levels.size) * 1e-3
    return Log(t, {"i_vcm_a": reading, "x_act_m": np.zeros(levels.size), "load_mass_kg": np.zeros(levels.size)})


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_current_noise_measured_on_a_raw_step_log(seed):
    """The reading's per-sample noise from the second differences of a raw step log, within 8 %: the median's
    relative standard error on 3200 samples is ~2 % (1.1 / sqrt(n)), the 61 uA quantisation adds (61 / sqrt(12))^2
    uA^2, 1.2 % of 0.5 mA's variance, and the steps' settling edges are 3 % of the samples."""
    from sensgrip.estimation.calibration_file import current_noise_from_log

    sigma, n = current_noise_from_log(_raw_step_log(0.5e-3, seed), "i_vcm_a")
    assert n == 3198
    assert sigma == pytest.approx(0.5e-3, rel=0.08)
    # a settled commanded current (no sensor noise) measures 0 up to the step edges' few samples
    quiet, _ = current_noise_from_log(_raw_step_log(0.0, seed), "i_vcm_a")
    assert quiet < 1e-6


def test_current_noise_refuses_step_averages_and_short_logs():
    from sensgrip.estimation.calibration_file import current_noise_from_log

    rows, _ = _synthetic_experiment1()
    with pytest.raises(InputError, match="fewer than the 1002"):
        current_noise_from_log(rows, "i_vcm_a")
    marked = Log(rows.time, dict(rows.channels), {}, {"rows": "one settled row per step"})
    with pytest.raises(InputError, match="step averages"):
        current_noise_from_log(marked, "i_vcm_a")


def test_calibrate_log_records_the_current_noise_and_the_band_widens_by_it():
    """calibrate_log measures the noise on noise_from; the band's variance grows by (K_f(X) sigma_I)^2 per sample,
    and nothing else moves (the force, the other terms)."""
    from sensgrip.devices.vcm import force_constant

    rows, _ = _synthetic_experiment1()
    bare = calibrate_log(rows)
    assert bare.current_noise_std == 0.0 and bare.current_noise_source.startswith("not measured")
    cal = calibrate_log(rows, noise_from=_raw_step_log(0.5e-3))
    assert cal.current_noise_std == pytest.approx(0.5e-3, rel=0.08)  # as the test above
    assert "noise_from" in cal.current_noise_source
    commanded = Log(rows.time, {"i_cmd_a": rows.channel("i_vcm_a"), "x_act_m": rows.channel("x_act_m"),
                                "load_mass_kg": rows.channel("load_mass_kg")})
    assert calibrate_log(commanded, noise_from=_raw_step_log(0.5e-3)).current_noise_std == 0.0
    i = np.linspace(0.1, 1.4, 30)
    x = np.linspace(0.0, 6e-3, 30)
    with_noise = estimate_force_with_uncertainty(cal, i, x)
    without = estimate_force_with_uncertainty(dataclasses.replace(cal, current_noise_std=0.0), i, x)
    np.testing.assert_array_equal(with_noise.force, without.force)
    p = cal.params
    added = (force_constant(x, p.a, p.b, p.c) * cal.current_noise_std) ** 2  # eq 19's dF/dI = K_f(X)
    # 1e-12 relative: the same sum in another order
    np.testing.assert_allclose(with_noise.sigma ** 2 - without.sigma ** 2, added, rtol=1e-9, atol=1e-12 * float(added.max()))
    # ~2.5 mN at 0.5 mA through c ~ 4.96 N/A
    assert float(np.sqrt(added.max())) == pytest.approx(0.5e-3 * p.c, rel=0.1)


def test_calibration_file_keeps_the_current_noise_and_older_files_read_not_measured(tmp_path):
    rows, _ = _synthetic_experiment1()
    cal = calibrate_log(rows, noise_from=_raw_step_log(0.5e-3))
    path = tmp_path / "stage.toml"
    write_calibration(path, cal)
    back = read_calibration(path)
    assert back.current_noise_std == cal.current_noise_std  # repr() round-trips
    assert back.current_noise_source == cal.current_noise_source
    text = format_calibration(cal)
    old = "\n".join(line for line in text.splitlines() if not line.startswith(("current_noise_std_a", "current_noise_origin")))
    assert old != text
    legacy = parse_calibration(old)
    assert legacy.current_noise_std == 0.0 and legacy.current_noise_source.startswith("not measured")
    with pytest.raises(CalibrationFileError, match="current_noise_std_a must be a finite number >= 0"):
        parse_calibration(text.replace(f"current_noise_std_a = {cal.current_noise_std!r}", "current_noise_std_a = -1.0"))
    with pytest.raises(InputError, match=r"current_noise_std must be a non-negative finite number \[A\], got -0.001"):
        dataclasses.replace(cal, current_noise_std=-1e-3)
