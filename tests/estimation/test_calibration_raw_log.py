"""A lab user's Experiment 1 and repeatability logs (sensgrip.estimation.calibration_file, run_repeatability).

* A raw Experiment 1 log (every sample of every dwell, as a logger records it) is reduced to one settled
  row per (load, current) step before eq 20 is fitted; fitted sample by sample, the ringing after each
  step biased K 12 % low (539.8 +- 0.8 N/m against the twin's 616.2) and the kriging fit ran out of memory.
* A non-physical calibration is refused: K <= 0 (an encoder counting the other way), c <= 0 (a current of
  the other sign), K outside a factor 2 of the stage preset (weights logged in newtons: x 9.81).
* A repeatability series logged on one time axis without sensgrip's ``runs`` metadata is cut at its pauses.

The twin's raw logs are the runs ``sensgrip.experiments.run`` averages into its settled rows (same
profiles, same seed), so the raw and the settled-row calibrations see the same rig.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.errors import InputError
from sensgrip.estimation.calibration_file import (
    SETTLED_AVERAGE,
    calibrate_log,
    calibration_steps,
    format_calibration,
    holds_raw_samples,
    parse_calibration,
)
from sensgrip.estimation.run_repeatability import run_repeatability_from_runs, runs_from_pauses
from sensgrip.experiments import Calibration, run
from sensgrip.io.log import Log

RATE = 500.0  # [Hz] the finder's logger rate (72,000 samples over Experiment 1's 144 s)


def _lab(log: Log, *names: str) -> Log:
    """The log as a lab logger saves it: the named measured channels only, no metadata."""
    return Log(log.time, {n: log.channel(n) for n in names}, {}, {})


def _raw_and_rows(protocol: Calibration, sensor: str = "perfect", seed: int = 3) -> tuple[Log, Log]:
    """The raw samples of Experiment 1 on one time axis, and the twin's settled rows of the same runs."""
    backend = TwinBackend(current_sensor=sensor)
    logs = [backend.execute(p, seed=seed) for p in protocol.profiles()]
    return Log.concat(logs, metadata={}), run(protocol, backend, seed=seed)


@pytest.fixture(scope="module")
def commanded():
    raw, rows = _raw_and_rows(Calibration(rate_hz=RATE))
    return _lab(raw, "i_cmd_a", "x_act_m", "load_mass_kg"), _lab(rows, "i_cmd_a", "x_act_m", "load_mass_kg")


def _within(raw_cal, rows_cal, sigmas: float) -> dict[str, float]:
    """|raw - rows| / sigma_rows of a, b, c, K."""
    se = dict(zip(rows_cal.parameter_names, rows_cal.standard_errors, strict=True))
    return {n: abs(getattr(raw_cal.params, n) - getattr(rows_cal.params, n)) / se[n] for n in ("a", "b", "c", "k")}


def test_the_settled_average_is_experiment_1s():
    """One number, one place: the raw reduction averages what the protocol's settled rows average."""
    assert SETTLED_AVERAGE == Calibration().average


@pytest.mark.parametrize("gain_model", ["constant", "kriging"])
def test_a_raw_log_calibrates_like_its_settled_rows(commanded, gain_model):
    """72,000 raw samples (i_cmd_a only, no metadata) calibrate within 2 sigma of the 24 settled rows of the
    same runs; fitted sample by sample (the code before) K was 539.8 N/m, 93 sigma off (and the kriging fit
    ran out of memory).  2 sigma: both fits see the same rig, so any gap is the reduction's."""
    raw, rows = commanded
    assert holds_raw_samples(raw, "i_cmd_a") and not holds_raw_samples(rows, "i_cmd_a")
    cal_raw = calibrate_log(raw, gain_model=gain_model, fit_offset="no")
    cal_rows = calibrate_log(rows, gain_model=gain_model, fit_offset="no")
    assert max(_within(cal_raw, cal_rows, 2.0).values()) < 2.0, _within(cal_raw, cal_rows, 2.0)
    assert (cal_raw.n_samples, cal_raw.n_raw_samples, cal_rows.n_raw_samples) == (24, 72000, None)
    assert cal_raw.rows_origin.startswith("72000 raw samples reduced to 24 settled rows")
    assert cal_rows.rows_origin == "" and cal_raw.notes == ()


def test_the_reduction_is_the_twins_own_average(commanded):
    """With commanded steps the reduced rows are the twin's settled rows sample for sample (one average,
    sensgrip.estimation.calibration.settled_means, used by both): equal to the last bit."""
    from sensgrip.estimation.calibration_file import settled_calibration_rows

    raw, rows = commanded
    reduced, _ = settled_calibration_rows(raw, "i_cmd_a")
    for name in ("i_cmd_a", "x_act_m", "load_mass_kg"):
        np.testing.assert_array_equal(reduced.channel(name), rows.channel(name))
    np.testing.assert_array_equal(reduced.time, rows.time)


def test_a_measured_current_alone_is_stepped_by_change_detection():
    """A shunt reading (0.5 mA per sample) as the only current: the 24 steps are found by change detection,
    the per-sample noise is measured on the raw samples, and the calibration agrees with the settled rows'
    of the same runs within 2 sigma (as above)."""
    raw, rows = _raw_and_rows(Calibration(rate_hz=RATE), sensor="shunt")
    raw, rows = _lab(raw, "i_vcm_a", "x_act_m", "load_mass_kg"), _lab(rows, "i_vcm_a", "x_act_m", "load_mass_kg")
    starts, stops, how = calibration_steps(raw, "i_vcm_a")
    assert starts.size == 24 and "change detection" in how
    # each step found starts within 10 ms of its commanded step (6 s dwells from t = 0; the current loop's edge)
    np.testing.assert_allclose(raw.time[starts], 6.0 * np.arange(24), atol=0.01)
    cal_raw = calibrate_log(raw, gain_model="constant", fit_offset="yes")
    cal_rows = calibrate_log(rows, gain_model="constant", fit_offset="yes", noise_from=raw)
    assert max(_within(cal_raw, cal_rows, 2.0).values()) < 2.0, _within(cal_raw, cal_rows, 2.0)
    assert "calibration log" in cal_raw.current_noise_source
    # measured on the raw samples (not on the rows, whose means hide it): what noise_from=raw measures
    assert cal_raw.current_noise_std > 0.0
    assert cal_raw.current_noise_std == pytest.approx(cal_rows.current_noise_std, rel=1e-12)


def test_dwells_too_short_to_settle_are_refused():
    """2 s dwells: the bare stage needs 5 x 0.56 s to settle and 5 ringing periods to average (3.32 s);
    the message names the first such step, its dwell and what it needed."""
    raw, _ = _raw_and_rows(Calibration(rate_hz=RATE, dwell=2.0, average=0.5))
    raw = _lab(raw, "i_cmd_a", "x_act_m", "load_mass_kg")
    with pytest.raises(InputError, match=r"step 1 of 24 \(0 g, i_cmd_a = 0\.1 A, t = 0\.000 to 1\.998 s\) dwells "
                                         r"2 s, too short to settle.*a dwell of 3\.32 s \(23 other step\(s\) too\)"):
        calibrate_log(raw)


def test_raw_fit_keeps_the_old_behaviour_on_request(commanded):
    """raw_samples="fit" fits every sample (the ringing biases K low: why "auto" reduces)."""
    raw, rows = commanded
    cal = calibrate_log(raw, gain_model="constant", fit_offset="no", raw_samples="fit")
    ref = calibrate_log(rows, gain_model="constant", fit_offset="no")
    assert cal.n_samples == 72000 and cal.n_raw_samples is None
    assert cal.params.k < 0.95 * ref.params.k  # 12 % low on this log


def test_the_reduction_is_kept_in_the_file(commanded):
    raw, _ = commanded
    cal = calibrate_log(raw, gain_model="constant")
    back = parse_calibration(format_calibration(cal))
    assert (back.n_raw_samples, back.rows_origin, back.notes) == (cal.n_raw_samples, cal.rows_origin, cal.notes)


# -- non-physical calibrations ------------------------------------------------------------------------

def _rows_with(rows: Log, *, x=1.0, i=1.0, mass=1.0) -> Log:
    return Log(rows.time, {"i_cmd_a": i * rows.channel("i_cmd_a"), "x_act_m": x * rows.channel("x_act_m"),
                           "load_mass_kg": mass * rows.channel("load_mass_kg")}, {}, {})


def test_a_reversed_encoder_is_refused_with_its_cause(commanded):
    """X counting the other way gives K = -616 N/m (accepted before, with exit 0)."""
    with pytest.raises(InputError, match=r"K = -616\.\d N/m is not positive.*counts the other way.*negate x_act_m"):
        calibrate_log(_rows_with(commanded[1], x=-1.0))


def test_a_reversed_current_is_refused_with_its_cause(commanded):
    with pytest.raises(InputError, match=r"c = -4\.9\d+ N/A, is not positive.*negate the current channel"):
        calibrate_log(_rows_with(commanded[1], i=-1.0))


def test_weights_logged_in_newtons_are_refused_against_the_preset(commanded):
    """load_mass_kg holding m g: every force g times too large, K = 6047 N/m (accepted before)."""
    with pytest.raises(InputError, match=r"K = 6047 N/m is 9\.81 x the 616\.2 N/m of the stage preset 'stage'"
                                         r".*newtons.*divide it by 9\.81"):
        calibrate_log(_rows_with(commanded[1], mass=9.81))


def test_another_stage_is_only_noted(commanded):
    """A stage named as no preset is not held to one; the comparison with the thesis's stage is a note."""
    cal = calibrate_log(_rows_with(commanded[1], mass=9.81), stage="mylab")
    assert cal.params.k == pytest.approx(9.81 * 616.4, rel=0.01)
    assert any("no preset" in n and "newtons" in n for n in cal.notes)


@pytest.mark.parametrize("factor, refused", [(1.5, False), (2.5, True)])
def test_the_preset_band_is_a_factor_2(commanded, factor, refused):
    """X read 1/factor too small scales K by factor and leaves c: 1.5 is a rig of the design, 2.5 is not."""
    rows = _rows_with(commanded[1], x=1.0 / factor)
    if refused:
        with pytest.raises(InputError, match=r"2\.5 x the 616\.2 N/m of the stage preset 'stage'.*outside the "
                                             r"factor 2.*units"):
            calibrate_log(rows)
    else:
        assert calibrate_log(rows).notes == ()


# -- repeatability series without metadata ------------------------------------------------------------

def _runs(n: int = 4, rate: float = 1000.0) -> list[Log]:
    """n runs of one 1.5-period command (a = b = 0 stage with a stiff contact above 4 mm; as
    test_run_repeatability's) each read with its own constant offset."""
    rng = np.random.default_rng(1)
    t = np.arange(int(15.0 * rate)) / rate
    i = 0.5 + 0.4 * np.sin(2.0 * math.pi * t / 10.0)
    out = []
    for k in range(n):
        x = 5.0 * i / 825.0
        above = x > 4e-3
        x[above] = (5.0 * i[above] - 200.0 * 4e-3 + 3000.0 * 4e-3) / 3625.0
        out.append(Log(t, {"i_cmd_a": i, "x_act_m": x + 1e-6 * k + 2e-7 * rng.standard_normal(t.size)}))
    return out


def _calibration():
    from sensgrip.estimation.force import ActuatorForceParams, ForceCalibration

    return ForceCalibration(params=ActuatorForceParams(a=0.0, b=0.0, c=5.0, k=625.0),
                            parameter_names=("a", "b", "c", "k"),
                            covariance=np.zeros((4, 4)), residual_std=0.0, residual_band=0.0,
                            current_rel_uncertainty=0.0, n_samples=24, current_channel="i_cmd_a")


@pytest.mark.parametrize("pause", ["gap", "hold"])
def test_runs_of_a_lab_log_are_cut_at_its_pauses(pause):
    """Runs logged on one axis with the logger stopped between them (a gap) or the drive held 1 s (a hold)
    are cut back into the same runs, and measure the same term as the runs given one by one."""
    runs = _runs()
    span = runs[0].time[-1] + 1e-3
    times, currents, xs = [], [], []
    for k, r in enumerate(runs):
        t0 = k * (span + 1.0)
        times.append(r.time + t0)
        currents.append(r.channel("i_cmd_a"))
        xs.append(r.channel("x_act_m"))
        if pause == "hold" and k < len(runs) - 1:  # 1 s of the last command held, logged
            hold = np.arange(1, 1000) * 1e-3 + t0 + r.time[-1]
            times.append(hold)
            currents.append(np.full(hold.size, r.channel("i_cmd_a")[-1]))
            xs.append(np.full(hold.size, r.channel("x_act_m")[-1]))
    log = Log(np.concatenate(times), {"i_cmd_a": np.concatenate(currents), "x_act_m": np.concatenate(xs)}, {}, {})
    found = runs_from_pauses(log)
    assert len(found) == len(runs)
    for got, want in zip(found, runs):
        n = want.n_samples
        np.testing.assert_array_equal(got.channel("x_act_m")[:n], want.channel("x_act_m"))
        assert got.n_samples == n  # the hold (the last command held) belongs to no run
    cal = _calibration()
    assert run_repeatability_from_runs(found, cal).term == pytest.approx(run_repeatability_from_runs(runs, cal).term,
                                                                          rel=1e-9)


def test_a_log_without_pauses_says_how_to_mark_its_runs():
    run0 = _runs(1)[0]
    with pytest.raises(InputError, match=r"shows 1 run\(s\): a lab log marks its runs by pausing between them.*"
                                         r"gap in t_s.*i_cmd_a constant for at least 0\.5 s"):
        runs_from_pauses(run0)


# -- the command line -------------------------------------------------------------------------------

def test_calibrate_says_how_a_raw_log_was_reduced(commanded, tmp_path, capsys):
    """`sensgrip calibrate RAW.mat`: the text and the JSON say N raw samples became M rows, and how."""
    from sensgrip.cli.main import main
    from sensgrip.io import write_log

    raw, _ = commanded
    write_log(raw, tmp_path / "raw.mat")
    assert main(["calibrate", str(tmp_path / "raw.mat"), "--out", str(tmp_path / "a.toml")]) == 0
    assert "rows: 72000 raw samples reduced to 24 settled rows" in capsys.readouterr().out
    assert main(["calibrate", str(tmp_path / "raw.mat"), "--out", str(tmp_path / "b.toml"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["n_samples"], data["n_raw_samples"]) == (24, 72000)
    assert "last 1 s" in data["rows_origin"] and data["notes"] == []


def test_repeatability_from_a_lab_log(commanded, tmp_path, capsys):
    """`--repeatability-from` a .mat of a twin series (no metadata: the runs are cut at the logger's pauses)
    measures the same term as the twin's own log with its metadata 'runs'."""
    from sensgrip.cli.main import main
    from sensgrip.io import read_log, write_log

    _, rows = commanded
    write_log(rows, tmp_path / "rows.mat")
    assert main(["twin", "repeatability", "--diameter-mm", "92", "--repetitions", "3", "--seed", "3",
                 "--out", str(tmp_path / "rep.npz"), "--quiet"]) == 0
    write_log(_lab(read_log(tmp_path / "rep.npz"), "i_cmd_a", "x_act_m"), tmp_path / "rep_lab.mat")
    terms = []
    for name in ("rep.npz", "rep_lab.mat"):
        capsys.readouterr()
        assert main(["calibrate", str(tmp_path / "rows.mat"), "--repeatability-from", str(tmp_path / name),
                     "--out", str(tmp_path / "c.toml"), "--json"]) == 0
        terms.append(json.loads(capsys.readouterr().out)["run_repeatability_std_n"])
    assert terms[1] == terms[0]
