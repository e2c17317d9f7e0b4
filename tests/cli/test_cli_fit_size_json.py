"""``sensgrip fit-size --json`` holds what the size file holds (user7 report 7).

It used to leave out the fit itself (coefficients, covariance, residual std: only in the TOML),
and with ``--predictor finger-mean`` its per-disk ``onset_x_m`` was the first touch while the
file's ``[data].onset_x_m`` holds the means of both touches the fit was made on.
"""

from __future__ import annotations

import json
import tomllib

import pytest

from sensgrip.cli.main import main


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """Twin seed 2: its calibration and 1.5-period grasps of 90, 92 and 94 mm (both touches detected on each)."""
    d = tmp_path_factory.mktemp("rig")
    assert main(["twin", "calibration", "--seed", "2", "--out", str(d / "cal.npz"), "--quiet"]) == 0
    assert main(["calibrate", str(d / "cal.npz"), "--out", str(d / "stage.toml")]) == 0
    for mm in (90, 92, 94):
        assert main(["twin", "grasp", "--diameter-mm", str(mm), "--periods", "1.5", "--seed", "2",
                     "--out", str(d / f"g{mm}.npz"), "--quiet"]) == 0
    return d


@pytest.mark.parametrize("basis, predictor", [("model", "finger-mean"), ("polynomial", "first-onset")])
def test_the_json_is_the_size_file(rig, tmp_path, capsys, basis, predictor):
    out = tmp_path / "size.toml"
    capsys.readouterr()
    assert main(["fit-size", *(str(rig / f"g{mm}.npz") for mm in (90, 92, 94)), "--diameters-mm", "90,92,94",
                 "--calibration", str(rig / "stage.toml"), "--out", str(out), "--basis", basis, "--predictor",
                 predictor, "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    toml = tomllib.loads(out.read_text())
    # the same numbers, exactly: both are the model's floats, written by repr (TOML) and json (shortest repr)
    for key in ("coefficients", "covariance", "residual_std_m", "intrinsic_std_m", "degree", "design", "source"):
        assert fit[key] == toml[key], key
    assert fit["coefficient_units"] == ["m", "1"]  # a line in X [m], or the model basis's a0 [m], a1 [-]
    data = toml["data"]
    assert [r["predictor_x_m"] for r in fit["disks"]] == data["onset_x_m"]
    assert [r["predictor_sigma_m"] for r in fit["disks"]] == data["onset_sigma_m"]
    assert [r["diameter_m"] for r in fit["disks"]] == data["diameter_m"]
    if predictor == "finger-mean":
        assert (fit["finger_lag"], fit["finger_lag_std_m"]) == (toml["finger_lag"], toml["finger_lag_std_m"])
        for r in fit["disks"]:
            # the fitted predictor is the mean of the touches, named apart from them (1e-12 m: float rounding
            # of a mean of millimetre positions, far below the encoder's 1 um)
            assert r["first_touch_x_m"] < r["predictor_x_m"] < r["second_touch_x_m"]
            assert r["predictor_x_m"] == pytest.approx(0.5 * (r["first_touch_x_m"] + r["second_touch_x_m"]),
                                                       abs=1e-12)
    else:
        assert "finger_lag" not in fit
        assert all(r["predictor_x_m"] == r["first_touch_x_m"] and "second_touch_x_m" not in r for r in fit["disks"])
    assert all("onset_x_m" not in r for r in fit["disks"])  # the name that meant two things
