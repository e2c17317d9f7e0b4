"""``--channels`` on calibrate, analyze, fit-size and frf, and frf's current channel (finder user6, F7 a-c).

A lab log as MATLAB saves a Simulink Scope (Structure with time, signals labelled ``Icmd``, ``Pos``,
``Mass``), made from a twin log by renaming its measured channels only: the mapped log must give
exactly the estimates of the original.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.io

from sensgrip.cli.main import main
from sensgrip.io import read_log

FOREIGN = {"i_cmd_a": "Icmd", "x_act_m": "Pos", "load_mass_kg": "Mass"}
MAP = "Icmd=i_cmd_a,Pos=x_act_m,Mass=load_mass_kg"


def _lab_copy(src, dst, names=FOREIGN, scale: float = 1.0) -> None:
    """The measured channels of ``src`` under the lab's names (``Pos`` times ``scale``), no metadata."""
    log = read_log(src)
    # a load mass only where it changes (the calibration log): a lab logs no constant zero
    kept = [n for n in names if n in log.channels and (n != "load_mass_kg" or np.ptp(log.channel(n)) > 0)]
    signals = {names[n]: log.channel(n) * (scale if n == "x_act_m" else 1.0) for n in kept}
    sig = np.zeros((1, len(signals)), dtype=[("values", object), ("label", object)])
    for j, (label, values) in enumerate(signals.items()):
        sig[0, j] = (values.reshape(-1, 1), label)
    scipy.io.savemat(dst, {"ScopeData": {"time": log.time.reshape(-1, 1), "signals": sig}})


def _run(capsys, *args: str) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    d = tmp_path_factory.mktemp("rig")
    assert main(["twin", "calibration", "--seed", "2", "--out", str(d / "cal.npz"), "--quiet"]) == 0
    assert main(["twin", "grasp", "--diameter-mm", "92", "--periods", "1.5", "--seed", "2", "--rate-hz", "500",
                 "--out", str(d / "g92.npz"), "--quiet"]) == 0
    assert main(["twin", "chirp", "--duration-s", "20", "--rate-hz", "500", "--seed", "2", "--out",
                 str(d / "chirp.npz"), "--quiet"]) == 0
    # the measured channels the estimators read, as the twin wrote them but without i_vcm_a (a lab logging
    # its command) and without metadata: the reference every lab copy is compared with
    for name in ("cal", "g92", "chirp"):
        _lab_copy(d / f"{name}.npz", d / f"{name}_ref.mat", names={n: n for n in FOREIGN})
        _lab_copy(d / f"{name}.npz", d / f"{name}_lab.mat")
    assert main(["calibrate", str(d / "cal_ref.mat"), "--out", str(d / "stage.toml")]) == 0
    return d


def test_analyze_of_a_mapped_lab_log_equals_the_original(rig, capsys) -> None:
    """Renaming is exact: the same JSON, key by key (a scaled position differs by rounding only)."""
    code, ref, err = _run(capsys, "analyze", rig / "g92_ref.mat", "--calibration", rig / "stage.toml", "--json")
    assert code == 0, err
    code, out, err = _run(capsys, "analyze", rig / "g92_lab.mat", "--calibration", rig / "stage.toml", "--json",
                          "--channels", "Icmd=i_cmd_a,Pos=x_act_m")
    assert code == 0, err
    assert json.loads(out) == json.loads(ref)


def test_analyze_of_foreign_names_says_which_channels_and_the_option(rig, capsys) -> None:
    code, _, err = _run(capsys, "analyze", rig / "g92_lab.mat", "--calibration", rig / "stage.toml")
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert "sensgrip reads t_s, i_vcm_a (or i_cmd_a), x_act_m (and load_mass_kg to calibrate)" in err
    assert "--channels Icmd=NAME,Pos=NAME" in err


def test_calibrate_maps_every_log_it_reads(rig, capsys) -> None:
    """--channels applies to LOG (strictly) and to --frf's chirp, which has no Mass to map."""
    code, ref, err = _run(capsys, "calibrate", rig / "cal_ref.mat", "--out", rig / "ref.toml", "--frf",
                          rig / "chirp_ref.mat", "--json")
    assert code == 0, err
    code, out, err = _run(capsys, "calibrate", rig / "cal_lab.mat", "--out", rig / "lab.toml", "--frf",
                          rig / "chirp_lab.mat", "--json", "--channels", MAP)
    assert code == 0, err
    ref, lab = json.loads(ref), json.loads(out)
    for summary in (ref, lab):
        summary.pop("source")  # the calibration log's path and hash, which differ by design
        summary["dynamics"].pop("source")
    assert lab == ref


def test_calibrate_names_the_missing_load_mass_and_the_option(rig, capsys) -> None:
    code, _, err = _run(capsys, "calibrate", rig / "cal_lab.mat", "--out", rig / "x.toml",
                        "--channels", "Icmd=i_cmd_a,Pos=x_act_m,Mass=-")
    assert code == 2
    assert "cal_lab.mat: the log lacks load_mass_kg; sensgrip reads" in err
    assert "holds t_s, i_cmd_a, x_act_m: name its channels on reading with --channels" in err
    assert not (rig / "x.toml").exists()


def test_misspelt_source_lists_the_logs_channels(rig, capsys) -> None:
    code, _, err = _run(capsys, "fit-size", rig / "g92_lab.mat", "--diameters-mm", "92", "--calibration",
                        rig / "stage.toml", "--out", rig / "size.toml", "--channels", "Icmd=i_cmd_a,Position=x_act_m")
    assert code == 2
    assert "g92_lab.mat: the channel map (--channels) names 'Position', which the log does not hold; it holds " \
           "Icmd, Pos" in err


@pytest.mark.parametrize(("value", "message"), [
    ("Icmd", "--channels 'Icmd': channel map entry 'Icmd' is not SOURCE=NAME"),
    ("Pos=pos", "the target is no sensgrip channel name: channel 'pos' has no unit suffix"),
])
def test_malformed_channels_option_is_one_line(rig, capsys, value: str, message: str) -> None:
    code, _, err = _run(capsys, "analyze", rig / "g92_lab.mat", "--calibration", rig / "stage.toml",
                        "--channels", value)
    assert code == 2 and err.count("\n") == 1 and message in err


def test_encoder_counts_are_named_and_converted_by_a_factor(rig, capsys) -> None:
    """A position in 1 um counts: the message says counts; the factor of the map reads it as metres."""
    _lab_copy(rig / "g92.npz", rig / "g92_counts.mat", names={"i_cmd_a": "i_cmd_a", "x_act_m": "x_act_m"},
              scale=1e6)
    counts = scipy.io.loadmat(rig / "g92_counts.mat")
    values = counts["ScopeData"]["signals"][0, 0]["values"][0, 1]
    counts["ScopeData"]["signals"][0, 0]["values"][0, 1] = np.round(values)
    scipy.io.savemat(rig / "g92_counts.mat", {"ScopeData": counts["ScopeData"]})
    code, _, err = _run(capsys, "analyze", rig / "g92_counts.mat", "--calibration", rig / "stage.toml")
    assert code == 2 and "x_act_m looks like encoder counts (integers up to" in err
    assert "--channels x_act_m*1e-6=x_act_m" in err
    code, out, err = _run(capsys, "analyze", rig / "g92_counts.mat", "--calibration", rig / "stage.toml", "--json",
                          "--channels", "x_act_m*1e-6=x_act_m")
    assert code == 0, err
    code, ref, _ = _run(capsys, "analyze", rig / "g92_ref.mat", "--calibration", rig / "stage.toml", "--json")
    onsets, ref_onsets = json.loads(out)["contact_onsets"], json.loads(ref)["contact_onsets"]
    assert len(onsets) == len(ref_onsets) > 0
    for o, r in zip(onsets, ref_onsets):
        # a 1 um count is the rounding; the onsets' own 1-sigma is ~10 um (analyze's uncertainty_m)
        assert o["x_act_m"] == pytest.approx(r["x_act_m"], abs=max(3e-6, r["uncertainty_m"]))


def test_frf_takes_the_commanded_current_when_no_measured_one(rig, capsys) -> None:
    """As calibrate --frf does (dynamics_from_chirp): i_vcm_a when present, else i_cmd_a, and it says which."""
    from sensgrip.estimation.frf import identify_stage

    code, out, err = _run(capsys, "frf", rig / "chirp_ref.mat", "--json")
    assert code == 0, err
    result = json.loads(out)
    assert result["input_channel"] == "i_cmd_a" and result["output_channel"] == "x_act_m"
    fit = identify_stage(read_log(rig / "chirp_ref.mat"), "i_cmd_a", "x_act_m")
    assert result["eigenfrequency_hz"] == fit.eigenfrequency_hz  # the same fit, not a re-derived one
    code, out, _ = _run(capsys, "frf", rig / "chirp_ref.mat")
    assert code == 0 and "the log has no i_vcm_a: its i_cmd_a is the input" in out


def test_frf_with_a_missing_input_names_the_one_the_log_has(rig, capsys) -> None:
    code, _, err = _run(capsys, "frf", rig / "chirp_ref.mat", "--input", "i_vcm_a")
    assert code == 2
    assert "frf: --input i_vcm_a: the log holds no such channel (it holds i_cmd_a, x_act_m); its current is " \
           "i_cmd_a (--input i_cmd_a)" in err


def test_frf_reads_a_lab_chirp_through_the_map(rig, capsys) -> None:
    code, ref, _ = _run(capsys, "frf", rig / "chirp_ref.mat", "--json")
    code, out, err = _run(capsys, "frf", rig / "chirp_lab.mat", "--json", "--channels", "Icmd=i_cmd_a,Pos=x_act_m")
    assert code == 0, err
    assert json.loads(out) == json.loads(ref)
