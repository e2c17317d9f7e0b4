"""Command-line faults of issue 8 section 5, each now a one-line error with exit code 2 that
leaves every existing output untouched (in-process through sensgrip.cli.main.main)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sensgrip.cli.main import main
from sensgrip.io import Log, read_log, write_log

OLD = b"previous output\n"


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    code = main(list(args))
    _, err = capsys.readouterr()
    return code, err


def _one_line_error(err: str, pattern: str) -> None:
    import re

    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and re.search(pattern, lines[0]), err


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (("simulate", "--diameter-mm", "92", "--out", "nodir/a.csv"), r"--out nodir/a.csv: folder 'nodir' does not exist"),
        (("simulate", "--diameter-mm", "92", "--out", "/dev/full"), r"--out /dev/full: is not a regular file"),
        (("simulate", "--steps", "99999999999999999999", "--out", "s.csv"),
         r"simulate: the run would have 1e\+20 slider positions \(--steps\), above the limit of 100,000"),
        (("twin", "grasp", "--periods", "1e6", "--out", "g.npz"),
         r"twin grasp: the run would have 2.09e\+10 samples, above the limit of 2,000,000; .*--force-large"),
        (("twin", "step", "--duration-s", "1e9", "--out", "s.npz"), r"twin step: the run would have 1e\+10 samples"),
        (("twin", "grasp", "--rate-hz", "1e7", "--out", "g.npz"), r"twin grasp: the run would have 2.09e\+08 samples"),
        (("twin", "grasp", "--out", "g.csv", "--plot", "nodir/p.png"), r"--plot nodir/p.png: folder 'nodir' does not exist"),
        (("twin", "grasp", "--out", "g.csv", "--plot", "g.csv"), r"--plot g.csv: unsupported extension '.csv'"),
    ],
)
def test_refused_before_anything_runs(args: tuple[str, ...], pattern: str, capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    for name in ("g.csv", "s.csv", "a.csv"):
        (tmp_path / name).write_bytes(OLD)
    code, err = _run(capsys, *args)
    assert code == 2
    _one_line_error(err, pattern)
    # nothing written, nothing clobbered
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "g.csv", "s.csv"]
    assert all((tmp_path / n).read_bytes() == OLD for n in ("g.csv", "s.csv", "a.csv"))


def test_empty_output_name_is_a_usage_error(capsys, tmp_path, monkeypatch) -> None:
    """click reads --out '' as '.', the current folder: the option type refuses the empty name."""
    monkeypatch.chdir(tmp_path)
    code = main(["simulate", "--diameter-mm", "92", "--out", ""])
    err = capsys.readouterr().err
    assert code == 2 and err.strip().splitlines()[-1] == "Error: Invalid value for '--out': the output file name is empty"
    assert not any(tmp_path.iterdir())


def test_plot_into_missing_folder_leaves_the_csv(capsys, tmp_path) -> None:
    """Issue 8: with --plot nodir/p.png the CSV was overwritten before the plot failed."""
    out = tmp_path / "sweep.csv"
    out.write_bytes(OLD)
    code, err = _run(capsys, "simulate", "--diameter-mm", "92", "--steps", "11", "--out", str(out),
                     "--plot", str(tmp_path / "nodir" / "p.png"))
    assert code == 2 and "folder" in err and out.read_bytes() == OLD


def _chirp_log(tmp_path: Path, capsys) -> Log:
    path = tmp_path / "c.npz"
    assert main(["twin", "chirp", "--duration-s", "20", "--rate-hz", "500", "--out", str(path)]) == 0
    capsys.readouterr()
    return read_log(path)


def test_frf_refuses_what_it_cannot_know(capsys, tmp_path) -> None:
    """Issue 8: a chirp decimated to 20 Hz gave 9.69 Hz and a kilosecond time axis 9542 Hz, exit 0."""
    log = _chirp_log(tmp_path, capsys)
    no_protocol = {k: v for k, v in log.metadata.items() if k != "protocol"}
    every = 25  # 500 Hz -> 20 Hz
    decimated = Log(log.time[::every], {n: v[::every] for n, v in log.channels.items()}, log.units, no_protocol)
    write_log(decimated, tmp_path / "d20.npz")
    code, err = _run(capsys, "frf", str(tmp_path / "d20.npz"))
    assert code == 2
    _one_line_error(err, r"fit band .* reaches above the Nyquist frequency 10 Hz of a log sampled at 20 Hz")

    declared = Log(log.time[::every], {n: v[::every] for n, v in log.channels.items()}, log.units, log.metadata)
    write_log(declared, tmp_path / "d20m.npz")
    code, err = _run(capsys, "frf", str(tmp_path / "d20m.npz"))
    assert code == 2
    _one_line_error(err, r"sampling rate of 20 Hz but the log declares rate_hz = 500 Hz")

    kiloseconds = Log(log.time / 1000.0, log.channels, log.units, log.metadata)
    write_log(kiloseconds, tmp_path / "ks.npz")
    code, err = _run(capsys, "frf", str(tmp_path / "ks.npz"))
    assert code == 2
    _one_line_error(err, r"t_s has samples spaced .* apart \(median\), a rate of 5e\+05 Hz .* kiloseconds")


def test_frf_refuses_a_fit_that_is_not_credible(capsys, tmp_path) -> None:
    """Noise instead of a stage response: the best second-order fit misses it by far more than 0.25."""
    log = _chirp_log(tmp_path, capsys)
    rng = np.random.default_rng(8)
    channels = dict(log.channels)
    channels["x_act_m"] = 1e-4 * rng.standard_normal(log.n_samples)
    write_log(Log(log.time, channels, log.units, log.metadata), tmp_path / "noise.npz")
    code, err = _run(capsys, "frf", str(tmp_path / "noise.npz"))
    assert code == 2
    _one_line_error(err, r"no credible second-order fit: RMS relative residual .* exceeds 0.25")


def test_study_and_crosscheck_sizes_are_bounded(capsys, tmp_path) -> None:
    pytest.importorskip("pyarrow", reason="sensgrip tolerance needs sensgrip[dask]")
    out = str(tmp_path / "s.parquet")
    code, err = _run(capsys, "tolerance", "--scheduler", "serial", "--samples", "99999999999", "--out", out)
    assert code == 2
    _one_line_error(err, r"tolerance: the run would have 1e\+11 samples \(--samples\), above the limit of 100,000")
    code, err = _run(capsys, "tolerance", "--scheduler", "serial", "--samples", "2", "--batch-size", "0", "--out", out)
    assert code == 2  # 0 used to mean "the default" silently
    _one_line_error(err, r"--batch-size must be at least 1, got 0")
    code, err = _run(capsys, "tolerance", "--scheduler", "serial", "--samples", "2", "--diameters-mm", "1e6", "--out", out)
    assert code == 2  # every sample used to fail, with exit 0
    _one_line_error(err, r"--diameters-mm: 1e\+06 mm outside the [\d.]+ to [\d.]+ mm the nominal design 'nylon' grasps")
    code, err = _run(capsys, "crosscheck", "--steps", "99999999999999")
    assert code == 2
    _one_line_error(err, r"crosscheck: the run would have 1e\+14 slider positions")
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("option", "value", "pattern"),
    [
        ("--speed-mm-s", "1e6", r"--speed-mm-s 1e\+06: above 20 mm/s, where the 0.5 s speed ramp alone would cross "
                                r"the 10 mm stroke"),
        ("--force-n", "1e6", r"--force-n 1e\+06: above .* N, the most the calibrated actuator gives at its 1.4 A"),
    ],
)
def test_grasp_refuses_what_the_stage_cannot_do(option, value, pattern, capsys, tmp_path) -> None:
    cal_log, cal = tmp_path / "cal.npz", tmp_path / "stage.toml"
    assert main(["twin", "calibration", "--rate-hz", "100", "--dwell-s", "1", "--out", str(cal_log), "--quiet"]) == 0
    assert main(["calibrate", str(cal_log), "--out", str(cal)]) == 0
    capsys.readouterr()
    args = ["grasp", "--twin", "--force-n", "2", "--calibration", str(cal), option, value]
    if option == "--force-n":
        args = ["grasp", "--twin", "--calibration", str(cal), option, value]
    code, err = _run(capsys, *args)
    assert code == 2
    _one_line_error(err, pattern)


def test_frf_refuses_a_pair_of_channels_with_no_resonance(capsys, tmp_path) -> None:
    """The commanded voltage is the commanded current times a resistance: a flat ratio, no peak.
    Before, the fit ended on its band's bound and was printed as an eigenfrequency (exit 0)."""
    _chirp_log(tmp_path, capsys)
    code, err = _run(capsys, "frf", str(tmp_path / "c.npz"), "--input", "i_cmd_a", "--output", "v_cmd_v")
    assert code == 2
    _one_line_error(err, r"no resonance in the band .* the fit ends on the bound of f_n")


def test_memory_error_is_one_line(capsys, tmp_path, monkeypatch) -> None:
    """The size limits should prevent it; if memory still runs out, the answer is one line, exit 2."""
    import sensgrip.cli.simulate_cmd as simulate_cmd

    def exhausted(*args, **kwargs):  # noqa: ANN002, ANN003 - test double
        raise MemoryError

    monkeypatch.setattr(simulate_cmd, "GripperModel", exhausted)
    code, err = _run(capsys, "simulate", "--diameter-mm", "92", "--out", str(tmp_path / "a.csv"))
    assert code == 2
    _one_line_error(err, r"not enough memory for this run")
    assert not any(tmp_path.iterdir())


def test_an_output_may_not_be_an_input(capsys, tmp_path) -> None:
    """`calibrate cal.npz --out cal.npz` replaced the log by its calibration."""
    log = tmp_path / "cal.npz"
    assert main(["twin", "calibration", "--rate-hz", "100", "--dwell-s", "1", "--out", str(log), "--quiet"]) == 0
    capsys.readouterr()
    before = log.read_bytes()
    code, err = _run(capsys, "calibrate", str(log), "--out", str(log))
    assert code == 2 and log.read_bytes() == before
    _one_line_error(err, r"--out .*cal.npz: is also the file of LOG .*cal.npz \(an input\)")
