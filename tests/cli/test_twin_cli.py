"""``sensgrip twin ...`` and ``sensgrip frf`` through the real entry point ``sensgrip.cli.main.main``."""

from __future__ import annotations

import json

import pytest

from sensgrip.cli.main import main
from sensgrip.io import read_log


def _run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("ext", [".npz", ".csv", ".mat"])
def test_grasp_writes_a_log(capsys, tmp_path, ext) -> None:
    out = tmp_path / f"g{ext}"
    code, stdout, err = _run(capsys, "twin", "grasp", "--diameter-mm", "92", "--rate-hz", "50", "--seed", "3",
                             "--out", str(out))
    assert code == 0, err
    assert f"wrote {out}" in stdout
    assert err == ""  # no progress bar when stderr is not a terminal
    log = read_log(out)
    assert log.metadata["seed"] == 3 and log.metadata["disk"]["diameter_m"] == pytest.approx(0.092)
    assert {"i_cmd_a", "v_cmd_v", "i_vcm_a", "x_act_m", "true_pose"} <= set(log.channels)


def test_same_seed_same_file(capsys, tmp_path) -> None:
    paths = [tmp_path / "a.npz", tmp_path / "b.npz"]
    for p in paths:
        assert _run(capsys, "twin", "grasp", "--rate-hz", "50", "--seed", "9", "--out", str(p), "--quiet")[0] == 0
    assert paths[0].read_bytes() == paths[1].read_bytes()


def test_plot_is_written(capsys, tmp_path) -> None:
    png = tmp_path / "c.png"
    code, _, err = _run(capsys, "twin", "calibration", "--rate-hz", "100", "--dwell-s", "1", "--out",
                        str(tmp_path / "c.npz"), "--plot", str(png))
    assert code == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_chirp_then_frf_json(capsys, tmp_path) -> None:
    log = tmp_path / "chirp.npz"
    assert _run(capsys, "twin", "chirp", "--duration-s", "20", "--rate-hz", "500", "--out", str(log))[0] == 0
    code, out, _ = _run(capsys, "frf", str(log), "--json")
    assert code == 0
    result = json.loads(out)
    assert result["eigenfrequency_hz"] == pytest.approx(9.5, abs=0.3)  # 5.5.5, Fig. 22
    assert 0 < result["damping_ratio"] < 0.1
    code, out, _ = _run(capsys, "frf", str(log))
    assert code == 0 and "eigenfrequency" in out and "damping ratio" in out
    # the text states the command-to-position delay the JSON holds (the band's delay term, README)
    assert f"delay           {result['delay_s'] * 1e3:.3f} +- {result['delay_std_s'] * 1e3:.3f} ms" in out


def test_frf_says_when_the_log_is_no_chirp(capsys, tmp_path) -> None:
    """An Experiment 1 log (step averages) and a grasp are refused in one line that says a chirp is needed."""
    cal, grasp = tmp_path / "cal.npz", tmp_path / "g.npz"
    assert _run(capsys, "twin", "calibration", "--out", str(cal))[0] == 0
    assert _run(capsys, "twin", "grasp", "--periods", "0.5", "--rate-hz", "200", "--out", str(grasp))[0] == 0
    for path, why in ((cal, "holds step averages"), (grasp, "holds 1 excited frequencies")):
        code, _out, err = _run(capsys, "frf", str(path))
        assert code == 2 and len(err.strip().splitlines()) == 1
        assert why in err and "chirp" in err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("twin", "grasp", "--diameter-mm", "-92"), "--diameter-mm must be a positive number of millimetres"),
        (("twin", "grasp", "--design", "unobtainium"), "unknown design 'unobtainium'"),
        (("twin", "step", "--voltage-v", "100"), "voltage must be a finite number"),
        # the protocol's own checks name their fields (Grasp: rate_hz): the CLI names its options
        (("twin", "grasp", "--rate-hz", "0"), "--rate-hz must be a positive number, got 0.0"),
        (("twin", "grasp", "--periods", "nan"), "--periods must be a positive number, got nan"),
        (("twin", "calibration", "--dwell-s", "0"), "--dwell-s must be a positive number"),
        (("twin", "chirp", "--duration-s", "-1"), "--duration-s must be a positive number"),
        # a disk the twin cannot grip is refused for the diameter the user gave, not the run's effective
        # one (the twin's truth: 97.02 mm on seed 0)
        (("twin", "grasp", "--diameter-mm", "97"), "the 97 mm disk is too large for design 'nylon' on this twin"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, tmp_path, args, message) -> None:
    code, _out, err = _run(capsys, *args, "--out", str(tmp_path / "x.npz"))
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.npz").exists()


def test_bad_extension_fails_before_running(capsys, tmp_path) -> None:
    code, _, err = _run(capsys, "twin", "grasp", "--out", str(tmp_path / "x.txt"))
    assert code == 2 and "unsupported extension '.txt'" in err


def test_frf_refuses_ground_truth(capsys, tmp_path) -> None:
    log = tmp_path / "chirp.npz"
    assert _run(capsys, "twin", "chirp", "--duration-s", "5", "--rate-hz", "200", "--out", str(log))[0] == 0
    code, _, err = _run(capsys, "frf", str(log), "--output", "true_x_act_m")
    assert code == 2 and "ground truth" in err
