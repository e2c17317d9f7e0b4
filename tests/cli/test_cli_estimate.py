"""`sensgrip calibrate / analyze / fit-size`: JSON contracts, one-line errors with exit code 2, no partial files."""

from __future__ import annotations

import json
import math

import pytest

from sensgrip.cli.main import main

PARAMS = {"a", "b", "c", "K", "X0"}


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    assert main(["twin", "calibration", "--seed", "2", "--out", str(d / "cal.npz"), "--quiet"]) == 0
    assert main(["twin", "grasp", "--diameter-mm", "92", "--periods", "1.5", "--seed", "2",
                 "--out", str(d / "g92.npz"), "--quiet"]) == 0
    # 86 mm with a 0.3 A amplitude: the slider stays below ~4 mm, the disk is never touched
    return d


def test_calibrate_json_holds_params_and_residual_band(logs, capsys):
    out = logs / "stage.toml"
    assert main(["calibrate", str(logs / "cal.npz"), "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["params"]) == PARAMS
    for name in PARAMS:
        assert set(data["params"][name]) >= {"value", "std"}
    # same order as the thesis III.B band (+-0.08 N); the per-seed figure is in benchmarks/estimation_figures.py
    assert 0.0 < data["residual_band_n"] <= 0.16
    assert data["params"]["K"]["value"] == pytest.approx(616.2, rel=0.05)  # SI: N/m, not N/mm
    assert out.read_text().startswith("# actuator-force calibration")


def test_analyze_json_contract(logs, capsys):
    cal = logs / "stage.toml"
    main(["calibrate", str(logs / "cal.npz"), "--out", str(cal)])
    capsys.readouterr()
    plot = logs / "k.png"
    assert main(["analyze", str(logs / "g92.npz"), "--calibration", str(cal), "--design", "nylon", "--json",
                 "--plot", str(plot)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"contact_onsets", "object_diameter_m", "object_diameter_uncertainty_m", "object_diameter_method",
            "drive_stiffness_n_per_m", "contact_forces_n"} <= set(data)
    for o in data["contact_onsets"]:
        assert o["pose"] in {"half_contact", "full_contact"} and o["path"] in {"clamping", "releasing"}
        assert {"x_act_m", "t_s", "uncertainty_m"} <= set(o)
    assert data["object_diameter_m"] == pytest.approx(0.092, abs=0.5e-3)  # SI metres
    # the model's inverse and the onset it read: the full-contact one when the grasp locks, else the proximal
    # one (estimation.analyze, step 5)
    assert data["object_diameter_method"] in {"model:proximal", "model:distal"}
    assert data["object_diameter_beyond_calibration_m"] is None  # a regression's figure: the model has none
    assert set(data["contact_forces_n"]) >= {"proximal", "distal"}
    assert set(data["drive_stiffness_n_per_m"]) == {"no_contact", "half_contact", "full_contact"}
    # the model's diameter removed the hinges' relaxation fitted to the free path: stated in SI with its sigma
    relax = data["relaxation"]
    assert {"fraction", "time_constant_s", "offset_at_onset_m", "offset_at_onset_uncertainty_m"} <= set(relax)
    assert abs(relax["offset_at_onset_m"]) < 0.5e-3 and relax["offset_at_onset_uncertainty_m"] > 0.0
    assert plot.stat().st_size > 10_000


def test_grasp_without_contact_says_so(logs, tmp_path, capsys):
    from sensgrip.backends.twin import TwinBackend
    from sensgrip.experiments import Grasp, run
    from sensgrip.io.formats import write_log
    from sensgrip.units import MM

    # 0.2-0.8 A closes the slider to ~4.9 mm; the refitted nylon preset touches an 86 mm disk at 5.0 mm
    # (close enough for the creep to bring it on), an 84 mm one only at 6.0 mm
    log = run(Grasp(diameter=84.0 * MM, amplitude=0.3), TwinBackend(), seed=1)
    path = tmp_path / "free.npz"
    write_log(log, path)
    cal = logs / "stage.toml"
    main(["calibrate", str(logs / "cal.npz"), "--out", str(cal)])
    capsys.readouterr()
    assert main(["analyze", str(path), "--calibration", str(cal), "--design", "nylon", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["contact_onsets"] == [] and data["object_diameter_m"] is None
    assert data["contact_detected"] is False and data["contact_forces_n"] is None


def test_bad_inputs_one_line_exit_2_no_files(logs, tmp_path, capsys):
    cal = logs / "stage.toml"
    main(["calibrate", str(logs / "cal.npz"), "--out", str(cal), "--stage", "rig-A"])
    capsys.readouterr()
    plot = tmp_path / "p.png"
    # calibration of another stage
    assert main(["analyze", str(logs / "g92.npz"), "--calibration", str(cal), "--stage", "rig-B",
                 "--plot", str(plot)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "belongs to stage 'rig-A', not to stage 'rig-B'" in err
    # a calibration file with a missing field
    broken = tmp_path / "broken.toml"
    broken.write_text(cal.read_text().replace("residual_band_n", "residual_bnd_n"))
    assert main(["analyze", str(logs / "g92.npz"), "--calibration", str(broken)]) == 2
    assert "missing field 'residual_band_n'" in capsys.readouterr().err
    # one load only (thesis Table 8) cannot calibrate
    table8 = tmp_path / "t8.npz"
    assert main(["twin", "calibration", "--mass-g", "0", "--out", str(table8), "--quiet"]) == 0
    out = tmp_path / "s.toml"
    assert main(["calibrate", str(table8), "--out", str(out)]) == 2
    assert "one load only" in capsys.readouterr().err
    # a grasp log given as calibration: it has no settled load steps
    assert main(["calibrate", str(logs / "g92.npz"), "--out", str(out)]) == 2
    assert "one load only" in capsys.readouterr().err
    assert not out.exists() and not plot.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.toml", "t8.npz"]


def test_fit_size_writes_a_size_file(logs, tmp_path, capsys):
    cal = logs / "stage.toml"
    main(["calibrate", str(logs / "cal.npz"), "--out", str(cal)])
    paths = []
    for d in (90, 94):
        p = tmp_path / f"g{d}.npz"
        assert main(["twin", "grasp", "--diameter-mm", str(d), "--periods", "1.5", "--seed", "2", "--out", str(p),
                     "--quiet"]) == 0
        paths.append(str(p))
    paths.append(str(logs / "g92.npz"))
    out = tmp_path / "size.toml"
    capsys.readouterr()
    assert main(["fit-size", *paths, "--diameters-mm", "90,94,92", "--calibration", str(cal), "--out", str(out),
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["disks"]) == 3 and out.exists()
    assert main(["fit-size", *paths, "--diameters-mm", "90,94", "--calibration", str(cal), "--out",
                 str(tmp_path / "x.toml")]) == 2
    assert "gives 2 diameter(s) for 3 log(s)" in capsys.readouterr().err
    # diameters in metres: refused before any fit (it wrote a model and analyze printed 0.092 mm)
    assert main(["fit-size", *paths, "--diameters-mm", "0.090,0.094,0.092", "--calibration", str(cal), "--out",
                 str(tmp_path / "m.toml")]) == 2
    assert "--diameters-mm 0.09: a disk of 0.09 mm is outside 1-1000 mm" in capsys.readouterr().err
    assert not (tmp_path / "m.toml").exists()
    # the regression on the model's curve: a size file analyze reads back (92 mm within the regression's
    # reach: 0.5 mm is ~10x the worst benchmark error of this basis, a wrong basis or unit misses by mm)
    model_out = tmp_path / "size_model.toml"
    assert main(["fit-size", *paths, "--diameters-mm", "90,94,92", "--calibration", str(cal), "--out",
                 str(model_out), "--basis", "model", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["basis"] == "model"
    assert main(["analyze", str(logs / "g92.npz"), "--calibration", str(cal), "--size-model", str(model_out),
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["object_diameter_method"] == "regression"
    assert data["object_diameter_m"] == pytest.approx(0.092, abs=0.5e-3)
    assert data["object_diameter_beyond_calibration_m"] == 0.0  # 92 mm lies among the 90-94 mm calibration disks
    # both fingers' touches as the predictor: the file names it, analyze reads the mean back (the
    # same 0.5 mm reach as above), and the JSON gives the second touch with its sigma
    mean_out = tmp_path / "size_mean.toml"
    assert main(["fit-size", *paths, "--diameters-mm", "90,94,92", "--calibration", str(cal), "--out",
                 str(mean_out), "--predictor", "finger-mean", "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    assert fit["predictor"] == "finger-mean" and len(fit["finger_lag"]) == 2
    assert all(r["second_touch_x_m"] > r["first_touch_x_m"] and r["second_touch_uncertainty_m"] > 0 for r in fit["disks"])
    assert 'predictor = "finger_mean"' in mean_out.read_text()
    assert main(["analyze", str(logs / "g92.npz"), "--calibration", str(cal), "--size-model", str(mean_out),
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["object_diameter_m"] == pytest.approx(0.092, abs=0.5e-3)
    region = next(r for r in data["transition_regions"] if r["pose"] == "half_contact" and r["path"] == "clamping")
    assert region["x_end_uncertainty_m"] > 0
    # the width's sigma: both ends' in quadrature, the first touch's sigma being the onset's (rounding 1e-12)
    first = next(o for o in data["contact_onsets"] if o["pose"] == "half_contact" and o["path"] == "clamping")
    assert region["width_uncertainty_m"] == pytest.approx(math.hypot(region["x_end_uncertainty_m"],
                                                                     first["uncertainty_m"]), abs=1e-12)
    # the relaxed frame (--frame relaxed): the touches less the hinges' relaxation on the design; the file
    # names it, analyze reads it with --design (the same 0.5 mm reach) and refuses it without, one line
    relaxed_out = tmp_path / "size_relaxed.toml"
    assert main(["fit-size", *paths, "--diameters-mm", "90,94,92", "--calibration", str(cal), "--out",
                 str(relaxed_out), "--predictor", "finger-mean", "--frame", "relaxed", "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    assert fit["frame"] == "relaxed" and 'frame = "relaxed"' in relaxed_out.read_text()
    assert main(["analyze", str(logs / "g92.npz"), "--calibration", str(cal), "--size-model", str(relaxed_out),
                 "--design", "nylon", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["object_diameter_m"] == pytest.approx(0.092, abs=0.5e-3)
    assert main(["analyze", str(logs / "g92.npz"), "--calibration", str(cal), "--size-model", str(relaxed_out),
                 "--design", "nylon"]) == 0
    text = capsys.readouterr().out
    assert "regression on the calibration disks' touches" in text and "removed first" in text
    assert main(["analyze", str(logs / "g92.npz"), "--calibration", str(cal), "--size-model", str(relaxed_out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "frame 'relaxed'" in err[0] and "--design" in err[0]


def test_calibrate_measures_the_run_term_from_a_repeatability_log(logs, tmp_path, capsys):
    """--repeatability-from measures the band's run term on the rig (sensgrip.estimation.run_repeatability)
    and records its source; with --run-repeatability-n it is refused, as are logs it cannot use (exit 2, one
    line naming the argument and the file, no file written)."""
    rep = tmp_path / "rep.npz"
    assert main(["twin", "repeatability", "--diameter-mm", "92", "--repetitions", "3", "--rate-hz", "200",
                 "--seed", "2", "--out", str(rep), "--quiet"]) == 0
    capsys.readouterr()
    out = tmp_path / "stage.toml"
    assert main(["calibrate", str(logs / "cal.npz"), "--out", str(out), "--repeatability-from", str(rep),
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    src = data["run_repeatability_source"]
    assert src["kind"] == "measured" and src["path"] == str(rep) and src["n_runs"] == 2 and len(src["sha256"]) == 64
    # the twin's runs differ in F^'s error by ~0.01-0.05 mN at equal phase on the free path (not in
    # its reading zero): far below the thesis's 4.6 mN, and above 0
    assert 0.0 < data["run_repeatability_std_n"] < 1e-3
    # the current's per-sample noise is reported with its source; cal.npz holds step averages only,
    # so nothing raw was there to measure it on (calibrate_log's rule), and the band adds none
    assert data["current_noise_std_a"] == 0.0 and isinstance(data["current_noise_source"], str)
    assert "run_repeatability]\nsource = \"measured\"" in out.read_text()
    assert main(["calibrate", str(logs / "cal.npz"), "--out", str(out)]) == 0
    assert "run repeatability: 4.64 mN (thesis III.A default)" in capsys.readouterr().out
    assert main(["calibrate", str(logs / "cal.npz"), "--out", str(out), "--run-repeatability-n", "0.002"]) == 0
    assert "run repeatability: 2 mN (given)" in capsys.readouterr().out
    fresh = tmp_path / "none.toml"
    for args, message in (
            (["--repeatability-from", str(rep), "--run-repeatability-n", "0.001"],
             "--run-repeatability-n 0.001 and --repeatability-from"),
            (["--repeatability-from", str(logs / "g92.npz")], f"--repeatability-from {logs / 'g92.npz'}: not a "
                                                               "repeatability log")):
        assert main(["calibrate", str(logs / "cal.npz"), "--out", str(fresh), *args]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err
    one = tmp_path / "one.npz"
    assert main(["twin", "repeatability", "--diameter-mm", "92", "--repetitions", "2", "--rate-hz", "200",
                 "--seed", "2", "--out", str(one), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["calibrate", str(logs / "cal.npz"), "--out", str(fresh), "--repeatability-from", str(one)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"--repeatability-from {one}: run_repeatability_from_runs: runs holds 2" in err
    assert not fresh.exists()


def test_calibrate_measures_the_current_noise_from_a_raw_log(tmp_path, capsys):
    """--noise-from measures the current reading's per-sample noise on a raw log of the rig and records it (the
    shunt twin's 0.5 mA: within 10 %, the estimator's ~2 % standard error on ~3e4 samples plus the 1 uA counts'
    and the grasp's ramps' share); a log it cannot measure on is refused in one line naming the option, with no
    file written; with a commanded-current calibration it is not used, and says so."""
    cal, grasp = tmp_path / "cal.npz", tmp_path / "g.npz"
    assert main(["twin", "calibration", "--seed", "3", "--current-sensor", "shunt", "--out", str(cal), "--quiet"]) == 0
    assert main(["twin", "grasp", "--diameter-mm", "92", "--periods", "1.5", "--seed", "3", "--current-sensor", "shunt",
                 "--out", str(grasp), "--quiet"]) == 0
    capsys.readouterr()
    out = tmp_path / "stage.toml"
    assert main(["calibrate", str(cal), "--out", str(out), "--noise-from", str(grasp), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["current_noise_std_a"] == pytest.approx(0.5e-3, rel=0.10)
    assert "noise_from" in data["current_noise_source"]
    # without it the step averages hold no raw samples: not measured (calibrate_log's rule)
    assert main(["calibrate", str(cal), "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["current_noise_std_a"] == 0.0
    fresh = tmp_path / "none.toml"
    assert main(["calibrate", str(cal), "--out", str(fresh), "--noise-from", str(cal)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"--noise-from {cal}:" in err and "step averages" in err
    assert not fresh.exists()
    # the output may not be the noise log (it would replace it)
    assert main(["calibrate", str(cal), "--out", str(grasp), "--noise-from", str(grasp)]) == 2
    assert "is also the file of --noise-from" in capsys.readouterr().err
    from sensgrip.io.formats import read_log, write_log
    from sensgrip.io.log import Log

    commanded = tmp_path / "cmd.npz"
    rows = read_log(cal)
    write_log(Log(rows.time, {"i_cmd_a": rows.channel("i_cmd_a"), "x_act_m": rows.channel("x_act_m"),
                              "load_mass_kg": rows.channel("load_mass_kg")}, {}, {"rows": rows.metadata["rows"]}),
              commanded)
    assert main(["calibrate", str(commanded), "--out", str(fresh), "--noise-from", str(grasp), "--json"]) == 0
    captured = capsys.readouterr()
    assert "--noise-from" in captured.err and "not used" in captured.err
    assert json.loads(captured.out)["current_noise_std_a"] == 0.0


def test_calibrate_stores_an_encoder_count_given_by_hand(logs, tmp_path, capsys):
    """A rig whose Experiment 1 log holds step averages cannot show its encoder's count (the means are not
    quantised): --encoder-count-um stores the datasheet's, with its source; a measured one that disagrees is
    noted; a value outside 1 nm to 0.1 mm is refused in one line (exit 2), and no file is written."""
    out = tmp_path / "stage.toml"
    assert main(["calibrate", str(logs / "cal.npz"), "--out", str(out), "--encoder-count-um", "5", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["encoder_count_m"] == pytest.approx(5e-6, rel=1e-12)  # SI metres
    assert data["encoder_count_source"].startswith("given: --encoder-count-um 5")
    from sensgrip.estimation.calibration_file import read_calibration

    back = read_calibration(out)  # the file holds it as F^ will read it
    assert back.encoder_count == pytest.approx(5e-6, rel=1e-12) and back.encoder_count_source.startswith("given")
    # the 92 mm grasp's raw samples show the twin's 1 um count: the given 0.5 um is stored, and the gap said
    out2 = tmp_path / "stage2.toml"
    assert main(["calibrate", str(logs / "cal.npz"), "--out", str(out2), "--encoder-count-um", "0.5",
                 "--encoder-periods-from", str(logs / "g92.npz")]) == 0
    err = capsys.readouterr().err
    assert "note: --encoder-count-um 0.5: the reading's count measured on the raw samples is 1 um" in err
    for bad in ("0", "-1", "1000", "nan"):
        bad_out = tmp_path / f"bad{bad}.toml"
        assert main(["calibrate", str(logs / "cal.npz"), "--out", str(bad_out), "--encoder-count-um", bad]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith("error: --encoder-count-um must be a position reading's count of 0.001 to 100 um")
        assert not bad_out.exists()
