"""fit_offset="auto": eq 19's offset d chosen from the calibration rows by a stated test, and recorded."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from sensgrip.backends.twin import TwinBackend
from sensgrip.devices.vcm import KF_A, KF_B, KF_C, force_constant
from sensgrip.errors import InputError
from sensgrip.estimation.calibration import (
    OFFSET_TEST_LEVEL,
    OffsetChoice,
    fit_calibration,
    hung_weight_force,
    offset_test,
)
from sensgrip.estimation.calibration_file import (
    CalibrationFileError,
    calibrate_log,
    format_calibration,
    parse_calibration,
)
from sensgrip.estimation.force import SHUNT_CURRENT_REL_UNCERTAINTY
from sensgrip.experiments import Calibration, run


def test_offset_test_rejects_at_the_stated_level():
    """Two-sided Wald test: normal reference, |z| = 2.58 is the 1 % point (2.5758); Student t(11)'s 1 % point is
    3.106, so z = 3.0 is fitted against the normal and not against t(11)."""
    assert OFFSET_TEST_LEVEL == 0.01
    assert offset_test(2.6, None).fitted and not offset_test(2.55, None).fitted
    assert offset_test(-3.0, None).fitted and not offset_test(-3.0, 11).fitted
    c = offset_test(-3.0, 11)
    assert c.reference == "t(11)" and c.p_value == pytest.approx(2.0 * stats.t.sf(3.0, 11), rel=1e-12)
    assert offset_test(1.0, None, level=0.5).fitted  # p = 0.317 < 0.5
    assert "offset d not fitted: z = -3.00 (t(11)), two-sided p = 0.012 >= level 0.01" == c.summary
    with pytest.raises(InputError, match=r"offset_test: level must be a finite number > 0 and < 1 \(a test level\), got 1.5"):
        offset_test(1.0, None, level=1.5)


def test_offset_choice_is_validated():
    with pytest.raises(InputError, match=r"OffsetChoice: mode must be one of 'auto', 'no', 'yes', got 'maybe'"):
        OffsetChoice(mode="maybe", fitted=False)
    with pytest.raises(InputError, match=r"mode 'auto' records its test: z, p_value, level and reference"):
        OffsetChoice(mode="auto", fitted=True)
    with pytest.raises(InputError, match=r"mode 'no' means fitted=False, got True"):
        OffsetChoice(mode="no", fitted=True)
    with pytest.raises(InputError, match=r"mode 'yes' runs no test"):
        OffsetChoice(mode="yes", fitted=True, z=3.0)
    with pytest.raises(InputError, match=r"OffsetChoice: p_value must be a finite number >= 0 and <= 1 \(a probability\), got 2.0"):
        OffsetChoice(mode="auto", fitted=True, z=3.0, p_value=2.0, level=0.01, reference="normal")


def _stress_backend() -> TwinBackend:
    """The twin read through the shunt sensor (1 mA zero offset, sensgrip.devices.current_sensor)."""
    return TwinBackend(current_sensor="shunt")


@pytest.mark.parametrize("seed", [0, 1, 2, 4])
def test_auto_fits_the_shunt_offset_and_leaves_the_perfect_reading_alone(seed):
    """The shunt reads I + 1 mA, so eq 19 on the reading carries d = -K_f i_0 = -4.93 mN (K_f 4.93 N/A): auto
    (the default) fits it, |z| measured 4.9-8.2 on these seeds (asserted > 4; the test's threshold is 2.58), and the
    fitted d lies within 3 of its sigma of -K_f i_0.  The twin's own reading of the coil current (no offset) is left without d: |z|
    measured <= 0.7 on the same seeds."""
    shunt = calibrate_log(run(Calibration(), _stress_backend(), seed=seed),
                          current_rel_uncertainty=SHUNT_CURRENT_REL_UNCERTAINTY)
    c = shunt.offset_choice
    assert c.mode == "auto" and c.fitted and c.reference == "normal" and abs(c.z) > 4.0, c
    assert shunt.fit_offset and shunt.gain_error.fit_offset
    kf_i0 = shunt.params.c * 1e-3  # K_f near X = 0 times the 1 mA offset [N]
    assert abs(shunt.params.offset + kf_i0) <= 3.0 * shunt.standard_errors[4]
    plain = calibrate_log(run(Calibration(), TwinBackend(), seed=seed))
    assert not plain.offset_choice.fitted and not plain.fit_offset and abs(plain.offset_choice.z) < 2.0


def test_offset_choice_modes_and_record_in_file_and_json(tmp_path, capsys):
    """yes / no (and True / False) fit or leave out d without a test; auto's decision, z, p and level go into the
    calibration file ([offset_choice], format 5) and `sensgrip calibrate --json`; a file without the table
    (format 4) reads with no record; a damaged record is refused naming the field."""
    from sensgrip.cli.main import main
    from sensgrip.io.formats import write_log

    log = run(Calibration(), _stress_backend(), seed=0)
    for mode, fitted in (("yes", True), (True, True), ("no", False), (False, False)):
        cal = calibrate_log(log, fit_offset=mode, gain_model="constant")
        assert cal.offset_choice == OffsetChoice(mode={True: "yes", False: "no"}.get(mode, mode), fitted=fitted)
        assert cal.fit_offset == fitted
    with pytest.raises(InputError, match=r"calibrate_log: fit_offset must be one of 'auto', 'no', 'yes', got 'on'"):
        calibrate_log(log, fit_offset="on")
    cal = calibrate_log(log, current_rel_uncertainty=SHUNT_CURRENT_REL_UNCERTAINTY)
    text = format_calibration(cal)
    assert "format_version = 8" in text and "[offset_choice]" in text
    back = parse_calibration(text)
    assert back.offset_choice == cal.offset_choice
    old = "\n".join(ln for ln in text.replace("format_version = 8", "format_version = 4").splitlines()
                    if not ln.startswith(("mode =", "fitted =", "z =", "p_value =", "level =", "reference =",
                                          "[offset_choice]")))
    assert parse_calibration(old).offset_choice is None
    with pytest.raises(CalibrationFileError, match=r"field 'offset_choice.fitted' must be a bool"):
        parse_calibration(text.replace("fitted = true", "fitted = 1"))
    path = tmp_path / "cal.npz"
    write_log(log, path)
    for flag, fitted in (("auto", True), ("no", False)):
        assert main(["calibrate", str(path), "--out", str(tmp_path / f"{flag}.toml"), "--current-uncertainty",
                     "0.005", "--fit-offset", flag, "--json"]) == 0
        summary = json.loads(capsys.readouterr().out)
        assert summary["offset_choice"]["mode"] == flag and summary["offset_choice"]["fitted"] is fitted
        assert ("offset" in summary["params"]) is fitted
        assert (summary["offset_choice"]["z"] is None) is (flag != "auto")
        assert summary["gain_error"]["dropped_rounds"] == []
    assert main(["calibrate", str(path), "--out", str(tmp_path / "x.toml"), "--fit-offset", "maybe"]) == 2
    capsys.readouterr()
    # the text output states the decision and its statistic, and the fitted offset with its sigma
    assert main(["calibrate", str(path), "--out", str(tmp_path / "t.toml"), "--current-uncertainty", "0.005"]) == 0
    text = capsys.readouterr().out
    assert "  offset = " in text and " N\n" in text
    assert "offset d fitted: z = -" in text and "(normal), two-sided p = " in text and "< level 0.01" in text


def _rows_with_current_offset(i0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact Experiment 1 rows (Calibration()'s 8 currents x 3 loads) of eq 19 read through a current zero
    offset: the coil carries ``I - i0`` of the reading ``I``; X solves ``K_f(X) (I - i0) - K X = m g``."""
    current = np.tile([0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4], 3)
    force = hung_weight_force(np.repeat([0.0, 0.05, 0.1], 8))
    x = np.zeros_like(current)
    for _ in range(60):  # contraction |K_f' I / K| < 0.02 per pass: 60 passes reach rounding
        x = (force_constant(x, KF_A, KF_B, KF_C) * (current - i0) - force) / STIFFNESS
    return current, x, force


STIFFNESS = 616.2  # [N/m] the twin's guide (benchmarks/estimation_figures.py truth_of); any K of that order


@pytest.mark.parametrize("i0", [1e-3, -2e-3])
def test_a_current_zero_offset_moves_k_by_b_i0_where_the_offset_d_cannot_take_it(i0):
    """Why K misses on the stress twin (benchmarks/stiffness_spread.py): a reading offset i0 enters eq 19 as
    ``-K_f(X) i0 = -i0 (a X^2 + b X + c)``; d takes ``-c i0`` and K takes ``b i0`` (its X part), so K moves
    with no sign in the residuals.  Tolerances: d to 0.5 % of c i0 (measured 0.1 %, the X^2 part's projection
    on the constant column); K to 20 % of b i0 (measured 14 %: the a i0 X^2 part projects partly onto the
    X0 - X column over these rows, the rest onto a and b); residual rms below 5 % of |a i0| X_max^2 (what the
    X^2 part could show at most; measured 1.7 %: 3.3 uN per mA of i0), under what one stress-twin row's
    averaged shunt noise alone puts on it (0.5 mA / sqrt(1000 samples) through K_f ~ 5 N/A: ~80 uN)."""
    current, x, force = _rows_with_current_offset(i0)
    fit = fit_calibration(current, x, force, fit_offset=True)
    assert fit.params.offset == pytest.approx(-KF_C * i0, rel=5e-3)
    assert fit.params.k - STIFFNESS == pytest.approx(KF_B * i0, rel=0.2)
    assert abs(fit.params.k - STIFFNESS) > 0.5 * abs(KF_B * i0)  # the shift is there, of b i0's order
    assert fit.rms_residual < 0.05 * abs(KF_A * i0) * float(np.max(x)) ** 2
