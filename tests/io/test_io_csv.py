"""CSV logs: exact round trips, the hand-exported layout, deterministic bytes, bad-file errors.

Run this file as a script to regenerate tests/data/log_reference_v1.csv (only when the format
changes on purpose; the test below pins the bytes so an accidental change is caught).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensgrip.errors import LogFormatError
from sensgrip.io import Log, format_csv, parse_csv, read_csv, write_csv

DATA = Path(__file__).resolve().parents[1] / "data"
REFERENCE = DATA / "log_reference_v1.csv"


def reference_log() -> Log:
    """Five samples at 1 kHz: a current ramp 0.1 A per sample, a 1 mm/s displacement, pose codes.

    Values are chosen to exercise repr formatting: 0.1 * 3 is 0.30000000000000004 and
    -0.0015 + 1e-6 is -0.0014990000000000001, both of which need all 17 digits.
    """
    k = np.arange(5.0)
    return Log(
        k / 1000.0,
        {
            "i_vcm_a": 0.1 * k,
            "x_act_m": -0.0015 + 1e-6 * k,
            "true_pose": np.array([0.0, 0.0, 1.0, 2.0, 2.0]),
        },
        metadata={"seed": 7, "design": "nylon", "protocol": {"name": "ramp", "rate_a_per_s": 100.0}},
    )


def test_reference_file_bytes() -> None:
    """The writer's output is pinned: same log, same bytes, today and in the future."""
    assert format_csv(reference_log()).encode("utf-8") == REFERENCE.read_bytes()


def test_reference_file_reads_back() -> None:
    assert read_csv(REFERENCE) == reference_log()


def test_header_layout() -> None:
    lines = format_csv(reference_log()).split("\n")
    assert lines[:6] == [
        "# sensgrip-log v1",
        '# metadata: {"design": "nylon", "protocol": {"name": "ramp", "rate_a_per_s": 100.0}, "seed": 7}',
        "# units: t_s=s,i_vcm_a=A,x_act_m=m,true_pose=1",
        "# rows: 5",
        "t_s,i_vcm_a,x_act_m,true_pose",
        "0.0,0.0,-0.0015,0.0",
    ]
    assert lines[-1] == ""  # ends with exactly one newline


def test_round_trip_file(tmp_path: Path) -> None:
    log = reference_log()
    path = tmp_path / "run.csv"
    write_csv(log, path)
    back = read_csv(path)
    assert back == log
    assert back.metadata["protocol"] == {"name": "ramp", "rate_a_per_s": 100.0}


def test_write_is_deterministic(tmp_path: Path) -> None:
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    write_csv(reference_log(), a)
    write_csv(reference_log(), b)
    assert a.read_bytes() == b.read_bytes()
    assert b"\r" not in a.read_bytes()


_names = st.sampled_from(["i_vcm_a", "x_act_m", "true_f_act_n", "v_cmd_v", "temp_coil_c"])
_floats = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=60, deadline=None, database=None)  # no example database in the tree
@given(
    times=st.lists(_floats, min_size=2, max_size=12, unique=True),
    names=st.lists(_names, max_size=4, unique=True),
    data=st.data(),
)
def test_round_trip_random_floats(times: list[float], names: list[str], data: st.DataObject) -> None:
    """Any finite float64 (subnormals, extremes, -0.0) survives the text round trip exactly."""
    t = np.sort(np.array(times))
    channels = {n: np.array(data.draw(st.lists(_floats, min_size=t.size, max_size=t.size))) for n in names}
    log = Log(t, channels)
    back = parse_csv(format_csv(log), check_units=False)
    assert back == log
    for name in names:  # array_equal treats -0.0 == 0.0; the bytes must match too
        assert back.channels[name].tobytes() == log.channels[name].tobytes()


# -- hand-exported files --------------------------------------------------------------------


@pytest.mark.parametrize("delimiter", [",", ";", "\t"])
def test_plain_export(delimiter: str) -> None:
    """What a user writes by hand: names only, no comments; units come from the suffixes."""
    text = delimiter.join(["t_s", "i_vcm_a", "x_act_m"]) + "\n"
    text += "\n".join(delimiter.join(row) for row in [["0", "0.1", "0.001"], ["0.001", "0.2", "0.002"]])
    log = parse_csv(text)
    assert log.channel_names == ("i_vcm_a", "x_act_m")
    np.testing.assert_array_equal(log.channel("i_vcm_a"), [0.1, 0.2])
    assert log.units["x_act_m"] == "m" and dict(log.metadata) == {}


def test_spreadsheet_quirks() -> None:
    """Byte-order mark, CRLF, quoted header names, a note line, padding and trailing blank lines."""
    text = '\ufeff# exported from the scope\r\n"t_s";"x_act_m"  \r\n0;0.001 \r\n\r\n0.001;0.002\r\n\r\n  \r\n'
    log = parse_csv(text.encode("utf-8"))
    np.testing.assert_array_equal(log.time, [0.0, 0.001])
    np.testing.assert_array_equal(log.channel("x_act_m"), [0.001, 0.002])


def test_read_csv_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.csv"
    path.write_text("t_s,x_act_m\n0,0\n0.001,oops\n")
    with pytest.raises(LogFormatError, match=r"bad.csv: line 3, column 2 \('x_act_m'\): cannot read 'oops' as a number"):
        read_csv(path)


def test_check_units_opt_out() -> None:
    text = "t_s,x_act_m\n0,4.0\n0.001,8.0\n"
    with pytest.raises(LogFormatError, match=r"(?s)x_act_m reaches 8.0 .*millimetres.*divide by 1000"):
        parse_csv(text, source="mm.csv")
    assert parse_csv(text, check_units=False).channel("x_act_m")[1] == 8.0


# -- bad files ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", r"f.csv: file is empty"),
        ("  \n\n", r"f.csv: file is empty"),
        ("# sensgrip-log v1\n", r"no header row of column names"),
        ("t_s,x_act_m\n", r"header row \['t_s', 'x_act_m'\] but no data rows"),
        # 'time', 'tout' and 't' are the time too (as in a .mat file): tests/io/test_io_channel_names.py
        ("Zeit,x_act_m\n0,0\n1,0\n",
         r"line 1: the first column must be the time in seconds, named 't_s' or 'tout' or 'time' or 't', got 'Zeit'"),
        ("t_s,x_act_m,x_act_m\n0,0,0\n1,0,0\n", r"duplicated column name\(s\) \['x_act_m'\]"),
        ("t_s,x_act_m;i_vcm_a\n", r"mixes the delimiters ',' and ';'"),
        ("t_s,,x_act_m\n0,0,0\n", r"header column 2 has no name"),
        ("t_s,position\n0,0\n1,0\n", r"f.csv: channel 'position' has no unit suffix"),
        ("t_s,x_act_m\n0,0\n0.001,\n", r"line 3, column 2 \('x_act_m'\): empty cell"),
        ("t_s;x_act_m\n0;0\n0.001;0,5\n", r"cannot read '0,5' as a number \(decimal comma\?"),
        ("t_s,x_act_m\n0,0\n0.001\n0.002,0\n", r"line 3 has 1 cell\(s\), the header has 2 columns$"),
        ("t_s,x_act_m\n0,0\n0.001,0,1\n", r"line 3 has 3 cell\(s\)"),
        ("t_s,x_act_m\n0,0\n0.001,0\n0.002\n", r"line 4 has 1 cell\(s\), the header has 2 columns - the file looks truncated"),
        ("t_s,x_act_m\n0,0\n0.001,nan\n", r"line 3 \(sample 1\), column 2 \('x_act_m'\) holds nan; values must be finite"),
        ("t_s,x_act_m\n0,0\n0.001,-inf\n", r"line 3 \(sample 1\), column 2 \('x_act_m'\) holds -inf"),
        (
            "t_s,x_act_m\n0,0\n0.001,0\n\n0.001,0\n",
            r"line 5 \(sample 2\): t_s = 0.001 does not exceed 0.001 on line 3 \(a duplicated time stamp\)",
        ),
        ("t_s,x_act_m\n0,0\n-1,0\n", r"line 3 \(sample 1\): t_s = -1.0 does not exceed 0.0 on line 2 \(time goes backwards\)"),
        ("# sensgrip-log v2\nt_s\n0\n1\n", r"line 1: sensgrip-log format v2 is not supported"),
        ("# metadata: {bad\nt_s\n0\n1\n", r"line 1 \(metadata\) is not valid JSON"),
        ("# metadata: [1]\nt_s\n0\n1\n", r"must be a JSON object, got list"),
        ("# metadata: {}\n# metadata: {}\nt_s\n0\n1\n", r"line 2: a second '# metadata:' line"),
        ("# units: t_s=s,x_act_m\nt_s,x_act_m\n0,0\n1,0\n", r"units entry 'x_act_m' is not name=unit"),
        ("# units: t_s=s,x_act_m=mm\nt_s,x_act_m\n0,0\n1,0\n", r"'x_act_m' is declared in 'mm' but its name implies 'm'"),
        ("# units: t_s=s,y_m=m\nt_s,x_act_m\n0,0\n1,0\n", r"'# units:' names column\(s\) \['y_m'\] that the header row lacks"),
        ("# sensgrip-log v1\nt_s\n0\n0.001", r"must end with a newline; the last line '0.001' looks truncated"),
    ],
)
def test_bad_csv(text: str, message: str) -> None:
    with pytest.raises(LogFormatError, match=message):
        parse_csv(text, source="f.csv")


def test_not_utf8() -> None:
    with pytest.raises(LogFormatError, match=r"f.csv: not UTF-8 text \(byte 4\)"):
        parse_csv(b"t_s,\xff\n", source="f.csv")


def test_missing_file_is_file_not_found(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        read_csv(tmp_path / "absent.csv")


if __name__ == "__main__":  # regenerate the reference file
    REFERENCE.write_bytes(format_csv(reference_log()).encode("utf-8"))
    print(f"wrote {REFERENCE}")
