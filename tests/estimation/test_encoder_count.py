"""The position reading's count as a property of the calibration (sensgrip.estimation.calibration_file).

The noise floor of the motion the derivative filters do not resolve is five times the reading's
quantisation noise ``count / sqrt(12)`` through the short window's x'' taps (sensgrip.estimation.force,
"Motion the filters do not resolve").  The count was a module constant, the thesis rig's 1 um: a rig
with a 0.1 um or 5 um encoder, or an interpolated reading that is not quantised at all, got a floor that
was not its own, silently.  Now ``calibrate`` measures it on the rig's raw samples (the quantum of
x_act_m, or for a reading that is not quantised the count of the same white noise), the file keeps it
with its source (format 8; older files read the thesis's 1 um, said so), and F^ takes the calibration's.

The twin's reading is quantised at 1 um (``sensgrip.devices.encoder``: 0.2 um of white noise before the
rounding), so on the default twin nothing moves: the measured count is the constant to the bit.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.errors import InputError
from sensgrip.estimation.calibration_file import (
    CalibrationFileError,
    calibrate_log,
    dynamics_from_chirp,
    encoder_count_from_log,
    format_calibration,
    parse_calibration,
    position_quantum,
    read_calibration,
)
from sensgrip.estimation.force import (
    DEFAULT_ENCODER_COUNT_SOURCE,
    ENCODER_COUNT,
    ForceCalibration,
    estimate_force_with_uncertainty,
    resolved_motion,
)
from sensgrip.experiments import Calibration, Chirp, run
from sensgrip.io.log import Log
from sensgrip.units import UM

DATA = Path(__file__).resolve().parents[1] / "data"
RATE = 500.0  # [Hz] a lab logger's rate (as tests/estimation/test_calibration_raw_log.py): 72,000 samples


def _lab(log: Log, *names: str) -> Log:
    """The log as a lab logger saves it: the named measured channels only, no metadata."""
    return Log(log.time, {n: log.channel(n) for n in names}, {}, {})


@pytest.fixture(scope="module")
def raw_experiment_1():
    """Experiment 1 of rig seed 3 as raw samples (every sample of every dwell, one time axis), and the
    twin's true slider position at those samples (for readings of other encoders)."""
    backend = TwinBackend()
    raw = Log.concat([backend.execute(p, seed=3) for p in Calibration(rate_hz=RATE).profiles()], metadata={})
    return _lab(raw, "i_cmd_a", "x_act_m", "load_mass_kg"), raw.ground_truth("true_x_act_m")


def _reading(raw: Log, x: np.ndarray) -> Log:
    """The raw log with its position channel replaced by ``x`` [m] (another encoder on the same rig)."""
    return Log(raw.time, {"i_cmd_a": raw.channel("i_cmd_a"), "x_act_m": x,
                          "load_mass_kg": raw.channel("load_mass_kg")}, {}, {})


def test_the_twins_experiment_1_reading_has_a_1_um_count(raw_experiment_1):
    """The twin's Experiment 1 reading, raw: every one of its ~44,000 nonzero sample-to-sample differences
    is an integer multiple of 1 um (the LM13's count, thesis II.D), and calibrate_log records the count
    measured on the calibration log equal to the thesis's constant to the bit (so the floor is main's)."""
    raw, _ = raw_experiment_1
    q, hits, steps = position_quantum(raw.channel("x_act_m"))
    assert q == 1.0 * UM and hits == steps > 40000
    cal = calibrate_log(raw, gain_model="constant", fit_offset="no")
    assert cal.encoder_count == ENCODER_COUNT  # exact: the quantum is kept to 6 digits, 1e-06
    assert cal.encoder_count_source.startswith("measured: the quantum of x_act_m")
    assert cal.encoder_count_source.endswith("(on the calibration log)")


# the counts as a datasheet gives them (5e-6 is 4.9999999999999996e-06, not the 5e-06 a file holds)
@pytest.mark.parametrize("count", [5e-6, 1e-7])
def test_another_encoders_count_is_found(raw_experiment_1, count):
    """The same rig read by a 5 um encoder (the twin's 1 um reading re-quantised) and by a 0.1 um one (the
    twin's true position with a fifth of a count of white noise, as the twin's 1 um reading has, rounded to
    0.1 um): the count found is that encoder's, exactly (6 significant digits), not the 1 um constant's."""
    raw, x_true = raw_experiment_1
    if count > ENCODER_COUNT:
        x = count * np.round(raw.channel("x_act_m") / count)
    else:
        noise = np.random.default_rng(7).normal(0.0, 0.2 * count, x_true.size)
        x = count * np.round((x_true + noise) / count)
    measured, source = encoder_count_from_log(_reading(raw, x))
    assert measured == count
    assert source.startswith("measured: the quantum of x_act_m")


def test_a_few_odd_samples_do_not_hide_the_count(raw_experiment_1):
    """20 glitched samples (0.37 um off the grid: 40 of ~44,000 differences no multiple of the count) leave
    the quantum at 1 um: at most 1 % of the differences may be odd."""
    raw, _ = raw_experiment_1
    x = raw.channel("x_act_m").copy()
    x[np.random.default_rng(3).choice(x.size, 20, replace=False)] += 0.37 * UM
    q, hits, steps = position_quantum(x)
    assert q == 1.0 * UM and steps - hits == 40


def test_a_reading_that_is_not_quantised_takes_the_count_of_its_noise(raw_experiment_1):
    """An interpolated reading, not quantised: the true position with 0.05 um of white noise.  No quantum
    (a continuous difference lands within 2 % of a multiple by chance 4 % of the time, not 99 %); the count
    is sqrt(12) sigma_x, the count whose quantisation noise equals the reading's, sigma_x measured within
    5 % of the 0.05 um (this draw: +0.16 %; the MAD of 72,000 fourth differences of white noise scatters by
    0.4 % over 20 seeds, and the stage's ringing after each step reads 1.3e-10 m, 0.3 % of the noise, on
    the fourth differences: 5 % is ten of that scatter)."""
    raw, x_true = raw_experiment_1
    x = x_true + np.random.default_rng(11).normal(0.0, 0.05 * UM, x_true.size)
    assert position_quantum(x)[0] is None
    count, source = encoder_count_from_log(_reading(raw, x))
    assert count == pytest.approx(math.sqrt(12.0) * 0.05 * UM, rel=0.05)
    assert source.startswith("measured: x_act_m not quantised; sqrt(12) x its white noise")


def test_a_count_below_the_noise_or_the_files_digits_takes_the_noise(raw_experiment_1):
    """A continuous reading with 0.3 um of noise written with 8 decimals (10 nm: its file's digits, a
    "quantum" far below its noise) takes the count of its noise, not 10 nm: a 10 nm floor would count its
    noise as motion on every sample.  sqrt(12) sigma within 5 % (as above; this draw -0.17 %)."""
    raw, x_true = raw_experiment_1
    x = np.round(x_true + np.random.default_rng(5).normal(0.0, 0.3 * UM, x_true.size), 8)
    assert position_quantum(x)[0] == pytest.approx(1e-8, rel=1e-6)
    count, source = encoder_count_from_log(_reading(raw, x))
    assert count == pytest.approx(math.sqrt(12.0) * 0.3 * UM, rel=0.05)
    assert "quantised at 1e-08 m, finer than its noise" in source


def test_a_reading_with_neither_steps_nor_noise_keeps_the_thesis_count(raw_experiment_1):
    """The twin's true position, neither quantised nor noisy (its white noise reads 1e-10 m, below the
    finest count's): the stated fallback, the thesis's 1 um, its source saying so."""
    raw, x_true = raw_experiment_1
    count, source = encoder_count_from_log(_reading(raw, x_true))
    assert count == ENCODER_COUNT
    assert source.startswith(DEFAULT_ENCODER_COUNT_SOURCE) and "not quantised" in source


def test_a_log_of_step_averages_keeps_the_thesis_count(calibration_log):
    """The twin's settled rows (means of the steps, not counts) cannot show the count: the thesis's 1 um,
    the source saying it was not measured; the count measurement itself refuses such a log by name."""
    cal = calibrate_log(calibration_log, gain_model="constant", fit_offset="no")
    assert cal.encoder_count == ENCODER_COUNT
    assert cal.encoder_count_source.startswith(DEFAULT_ENCODER_COUNT_SOURCE) and "not measured" in cal.encoder_count_source
    with pytest.raises(InputError, match=r"encoder_count_from_log: the log holds step averages"):
        encoder_count_from_log(calibration_log)


def test_x_in_millimetres_is_refused(raw_experiment_1):
    """X logged in mm as if metres reads a 1 mm "count": no encoder's (above 0.1 mm), refused in one line."""
    raw, _ = raw_experiment_1
    with pytest.raises(InputError, match=r"x_act_m's count 0\.001 m .* exceeds the coarsest encoder count, "
                                         r"0\.0001 m; is X in metres\?"):
        encoder_count_from_log(_reading(raw, raw.channel("x_act_m") * 1e3))


# -- the calibration file --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def calibration_5um(calibration_log):
    """A calibration of the twin with a 5 um count, as a rig with a coarser encoder records it."""
    cal = calibrate_log(calibration_log, gain_model="constant", fit_offset="no")
    return dataclasses.replace(cal, encoder_count=5e-6, encoder_count_source="measured: a 5 um rig")


def test_the_count_survives_the_file(calibration_5um):
    """Format 8 writes the count and its source; read back they are the same (repr round-trips)."""
    text = format_calibration(calibration_5um)
    assert "format_version = 8" in text and "encoder_count_m = 5e-06" in text
    back = parse_calibration(text)
    assert (back.encoder_count, back.encoder_count_source) == (5e-6, "measured: a 5 um rig")


def test_a_format_7_file_reads_the_thesis_count(calibration_5um):
    """A format-7 file (no count: every file written before it) reads the thesis's 1 um, its source saying
    it is the default; so do the committed reference calibrations (format 4) of tests/data."""
    lines = [ln for ln in format_calibration(calibration_5um).splitlines() if not ln.startswith("encoder_count")]
    old = parse_calibration("\n".join(lines).replace("format_version = 8", "format_version = 7"))
    assert old.encoder_count == ENCODER_COUNT
    assert old.encoder_count_source == f"{DEFAULT_ENCODER_COUNT_SOURCE}: a format-7 file records no count"
    for name in ("analyze_reference_92mm.toml", "analyze_reference_design.toml"):
        ref = read_calibration(DATA / name)
        assert ref.encoder_count == ENCODER_COUNT and "default" in ref.encoder_count_source


@pytest.mark.parametrize("value", ["1.0", "-1e-06", "0.0", "nan", "1e-12"])
def test_a_bad_count_in_a_file_is_refused(calibration_5um, value):
    """A count of 1 m (a units slip), negative, zero, NaN or 1e-12 m (below any encoder's) is refused in one
    line naming the key, the value and the expectation."""
    text = format_calibration(calibration_5um).replace("encoder_count_m = 5e-06", f"encoder_count_m = {value}")
    with pytest.raises(CalibrationFileError, match=r"^calibration file <calibration>: encoder_count_m must be a finite "
                                                   r"number >= 1e-09 and <= 0\.0001 \[m\] \(a position reading's count, "
                                                   r"1 nm to 0\.1 mm\), got "):
        parse_calibration(text)


def test_a_format_8_file_without_the_count_is_refused(calibration_5um):
    """From format 8 on the count is required: a file that lost it would floor a 5 um rig at 1 um."""
    text = "\n".join(ln for ln in format_calibration(calibration_5um).splitlines() if not ln.startswith("encoder_count_m"))
    with pytest.raises(CalibrationFileError, match=r"missing field 'encoder_count_m'"):
        parse_calibration(text)
    text = format_calibration(calibration_5um).replace('encoder_count_origin = "measured: a 5 um rig"',
                                                       'encoder_count_origin = ""')
    with pytest.raises(CalibrationFileError, match=r"encoder_count_origin must say where encoder_count_m came from"):
        parse_calibration(text)


def test_the_calibration_validates_its_count(calibration_5um):
    """ForceCalibration refuses a count outside 1 nm to 0.1 mm and an empty source; resolved_motion, which
    takes a count of its own, the same count."""
    with pytest.raises(InputError, match=r"ForceCalibration: encoder_count must be a finite number >= 1e-09"):
        dataclasses.replace(calibration_5um, encoder_count=1.0)
    with pytest.raises(InputError, match=r"ForceCalibration: encoder_count_source must say where"):
        dataclasses.replace(calibration_5um, encoder_count_source="")
    assert isinstance(calibration_5um, ForceCalibration)
    t = np.arange(100) / 1000.0
    with pytest.raises(InputError, match=r"resolved_motion: encoder_count must be a finite number >= 1e-09"):
        resolved_motion(t, np.zeros(100), encoder_count=1e-6 * 1e6)


# -- F^ takes the calibration's count --------------------------------------------------------------

def test_the_noise_floor_scales_with_the_count(grasp_log_92):
    """A reading five times as coarse (the twin's 92 mm grasp reading scaled by 5, quantised at 5 um) with
    its own count leaves the same samples above the noise floor, each five times as far (the filters and
    the floor are linear in X and in the count; 1e-9: the scaling's round-off).  With the thesis's 1 um
    floor, which such a rig got before, the short window's noise of that reading counts as motion on many
    more samples (on this grasp 1210 of 31417 samples with its own count, 13769 with the 1 um floor)."""
    t, x = grasp_log_92.time, grasp_log_92.channel("x_act_m")
    own = resolved_motion(t, x).unresolved
    coarse = resolved_motion(t, 5.0 * x, encoder_count=5e-6).unresolved
    # samples within round-off of the floor may fall either side of it
    assert np.count_nonzero((own > 0.0) != (coarse > 0.0)) <= 2
    both = (own > 0.0) & (coarse > 0.0)
    np.testing.assert_allclose(coarse[both], 5.0 * own[both], rtol=1e-9)
    thesis_floor = resolved_motion(t, 5.0 * x).unresolved
    assert np.count_nonzero(thesis_floor) > 3 * max(np.count_nonzero(own), 1)


def test_results_on_the_default_twin_do_not_move(raw_experiment_1, twin_backend, grasp_log_92):
    """The twin's encoder is 1 um: a calibration whose count was measured on the raw Experiment 1 log (with
    the chirp's stage dynamics, so the unresolved-motion term is on) gives F^ and its band on the 92 mm
    grasp identical to the bit to those of the same calibration with the thesis's constant (main's
    floor)."""
    raw, _ = raw_experiment_1
    cal = calibrate_log(raw, gain_model="constant", fit_offset="no")
    cal = dataclasses.replace(cal, dynamics=dynamics_from_chirp(run(Chirp(), twin_backend, seed=3), cal.params.k))
    default = dataclasses.replace(cal, encoder_count=ENCODER_COUNT, encoder_count_source=DEFAULT_ENCODER_COUNT_SOURCE)
    log = grasp_log_92
    args = (log.channel(cal.current_channel), log.channel("x_act_m"), log.time)
    measured, thesis = (estimate_force_with_uncertainty(c, *args) for c in (cal, default))
    np.testing.assert_array_equal(measured.force, thesis.force)
    np.testing.assert_array_equal(measured.sigma, thesis.sigma)
    # and the count matters: a 5 um count moves the band where the lock rings
    coarse = estimate_force_with_uncertainty(dataclasses.replace(cal, encoder_count=5e-6), *args)
    assert np.any(coarse.sigma != thesis.sigma)


def test_calibrate_reports_the_count(raw_experiment_1, calibration_log, tmp_path, capsys):
    """``sensgrip calibrate --json`` reports the count and its source; on the raw log it is measured (1 um),
    on the twin's settled rows it is the thesis's default, said so; the text output names it too."""
    from sensgrip.cli.main import main
    from sensgrip.io.formats import write_log

    raw, _ = raw_experiment_1
    for log, name in ((raw, "raw.npz"), (calibration_log, "rows.npz")):
        write_log(log, tmp_path / name)
    out = tmp_path / "stage.toml"
    assert main(["calibrate", str(tmp_path / "raw.npz"), "--out", str(out), "--gain-model", "constant", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["encoder_count_m"] == 1e-6 and data["encoder_count_source"].startswith("measured: the quantum")
    assert read_calibration(out).encoder_count == 1e-6
    assert main(["calibrate", str(tmp_path / "rows.npz"), "--out", str(out), "--gain-model", "constant"]) == 0
    assert f"encoder count: 1 um ({DEFAULT_ENCODER_COUNT_SOURCE}: not measured" in capsys.readouterr().out
