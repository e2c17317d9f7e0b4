"""Log readers that dropped or invented data (issue 8 section 5): each case is now refused with
one line naming the file and what is wrong, and no warning is printed before the error."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from sensgrip.errors import LogFormatError
from sensgrip.io import Log, format_csv, parse_csv, read_log

T = np.arange(5) * 1e-3


def _log() -> Log:
    return Log(T, {"i_vcm_a": np.full(5, 0.1), "x_act_m": np.linspace(0, 1e-3, 5)})


def _refused(path_or_text, pattern: str, tmp_path: Path | None = None) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow warning before the error fails the test
        with pytest.raises(LogFormatError, match=pattern) as info:
            if isinstance(path_or_text, Path):
                read_log(path_or_text)
            else:
                parse_csv(path_or_text, source="x.csv")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("extra", "pattern"),
    [
        ({"i_coil_a": T + 1j}, r"variable 'i_coil_a' is complex \(complex128\)"),
        ({"z": T * 1j}, r"variable 'z' is complex"),
        ({"note_v": "hello"}, r"variable 'note_v' is a string \('hello'\); a channel holds numbers"),
        ({"f_act_n": np.zeros((5, 2))}, r"variable 'f_act_n' is a 5 x 2 array; sensgrip channels are single columns"),
    ],
)
def test_mat_reader_refuses_channels_it_cannot_read(extra, pattern, tmp_path) -> None:
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, {"t_s": T, "i_vcm_a": np.full(5, 0.1), **extra})
    _refused(path, pattern)


def test_mat_reader_still_skips_what_is_not_a_channel(tmp_path) -> None:
    """Simulink's state log xout and a description string carry no unit suffix: not channels."""
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, {"t_s": T, "i_vcm_a": np.full(5, 0.1), "xout": np.zeros((5, 2)), "description": "run 3"})
    assert list(read_log(path).channels) == ["i_vcm_a"]


def test_csv_cut_at_a_row_boundary_is_detected() -> None:
    text = format_csv(_log())
    lines = text.splitlines(keepends=True)
    _refused("".join(lines[:-2]), r"x.csv: the header declares 5 data rows but the file holds 3 - the file looks truncated")


def test_underscore_in_a_number_is_not_digit_grouping() -> None:
    """float('1_0') is 10 in Python; in a log it is a typo."""
    text = format_csv(_log()).replace("\n0.002,", "\n0.002_0,")
    _refused(text, r"x.csv: line \d+, column 1 \('t_s'\): cannot read '0.002_0' as a number \(underscore\)")


@pytest.mark.parametrize("value", [1e300, -1e300])
def test_absurd_force_fails_the_unit_check_on_one_line(value: float) -> None:
    log = Log(T, {"f_act_n": np.array([0.0, 1.0, value, 1.0, 0.0]), "x_act_m": np.full(5, 2.0)})
    _refused(format_csv(log), rf"x.csv: implausible magnitude: f_act_n reaches {re.escape(repr(value))} at sample 2 \(plausible "
             r"range \[-10000, 10000\]\) — that looks like millinewtons or a corrupted value; .*; x_act_m reaches 2.0")


def test_absurd_time_axis_raises_without_overflow_warning() -> None:
    log = Log(np.array([-1e308, 0.0, 1e308]), {"x_act_m": np.zeros(3)})
    _refused(format_csv(log), r"x.csv: implausible magnitude: t_s reaches 1e\+308 s \(plausible \|t\| <= 1e\+12 s\)")
