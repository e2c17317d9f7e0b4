"""Every output option names the extensions it writes and refuses others in one line, before any work.

user7 report 6: ``simulate --out s.txt`` wrote CSV, ``calibrate cal.npz --out stage.txt`` and
``fit-size ... --out size.json`` wrote TOML, ``tolerance --out t.csv`` wrote Parquet into a .csv
file (every ``check_outputs`` call that passed no extensions), and ``serve --log`` / ``--mcap`` were
not checked at all.  "Before any work": the inputs given here are not logs or calibrations at all
(an empty file), so a refusal that named --out came before anything read them, and a command that
got past the check would fail on them with another message.
"""

from __future__ import annotations

import pytest

from sensgrip.cli._common import check_outputs
from sensgrip.cli.main import main


@pytest.fixture
def junk(tmp_path):
    """An empty file, given where a command reads a log or a calibration."""
    path = tmp_path / "junk.npz"
    path.write_bytes(b"")
    return path


def _refused(capsys, tmp_path, option: str, name: str, expected: str, before: set[str]) -> None:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert f"{option} {tmp_path / name}: unsupported extension" in err and expected in err, err
    assert {p.name for p in tmp_path.iterdir()} == before  # nothing written


def test_simulate_out_is_csv(tmp_path, capsys):
    assert main(["simulate", "--diameter-mm", "92", "--steps", "11", "--out", str(tmp_path / "s.txt")]) == 2
    _refused(capsys, tmp_path, "--out", "s.txt", "supported: .csv", set())


def test_calibrate_out_is_toml(tmp_path, junk, capsys):
    assert main(["calibrate", str(junk), "--out", str(tmp_path / "stage.txt")]) == 2
    _refused(capsys, tmp_path, "--out", "stage.txt", "supported: .toml", {"junk.npz"})


def test_fit_size_out_is_toml(tmp_path, junk, capsys):
    assert main(["fit-size", str(junk), str(junk), str(junk), "--diameters-mm", "90,92,94", "--calibration", str(junk),
                 "--out", str(tmp_path / "size.json")]) == 2
    _refused(capsys, tmp_path, "--out", "size.json", "supported: .toml", {"junk.npz"})


def test_tolerance_out_is_parquet_and_csv_follows_it(tmp_path, capsys):
    """--out is the Parquet table; --csv writes the CSV beside it, the same name with .csv."""
    assert main(["tolerance", "--samples", "10", "--scheduler", "serial", "--out", str(tmp_path / "t.csv")]) == 2
    _refused(capsys, tmp_path, "--out", "t.csv", "supported: .parquet", set())
    # with --csv, --out t.csv named the CSV's file as well: the same one-line refusal, not a clash of two options
    assert main(["tolerance", "--samples", "10", "--scheduler", "serial", "--csv", "--out",
                 str(tmp_path / "t.csv")]) == 2
    _refused(capsys, tmp_path, "--out", "t.csv", "supported: .parquet", set())


@pytest.mark.parametrize("option, name, expected", [("--log", "run.txt", "supported: .csv, .mat, .mcap, .npz"),
                                                     ("--mcap", "live.npz", "supported: .mcap")])
def test_serve_log_and_mcap(tmp_path, capsys, option, name, expected):
    """Checked before the endpoint: a bad --modbus URL would be refused next (it kept the old code from serving)."""
    assert main(["serve", "--twin", "--modbus", "bogus://nowhere", option, str(tmp_path / name)]) == 2
    _refused(capsys, tmp_path, option, name, expected, set())


@pytest.mark.parametrize("suffixes", [None, set(), ".csv"])
def test_check_outputs_wants_the_extensions_of_every_option(suffixes, tmp_path):
    """A command that names no extensions for an option is a programming error, given or not (None allowed any)."""
    with pytest.raises(TypeError, match="--out must name the extensions it writes"):
        check_outputs({"--out": (None, suffixes)})
