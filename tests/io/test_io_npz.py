"""Compressed .npz logs and the extension registry (read_log / write_log)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sensgrip.errors import LogFormatError
from sensgrip.io import READERS, WRITERS, Log, read_log, read_npz, write_log, write_npz


def make_log(n: int = 50) -> Log:
    """A 2 kHz log with a measured current, displacement and the ground-truth pose code."""
    t = np.arange(n) / 2000.0
    return Log(
        t,
        {"i_vcm_a": 0.3 * np.sin(40 * t), "x_act_m": 5e-3 * t, "true_pose": (t > 0.01).astype(float)},
        metadata={"protocol": "step", "seed": 11, "versions": {"numpy": np.__version__}},
    )


def test_round_trip(tmp_path: Path) -> None:
    write_npz(make_log(), tmp_path / "run.npz")
    assert read_npz(tmp_path / "run.npz") == make_log()


def test_write_is_deterministic(tmp_path: Path) -> None:
    """np.savez_compressed stamps the current time; write_npz must not."""
    write_npz(make_log(), tmp_path / "a.npz")
    write_npz(make_log(), tmp_path / "b.npz")
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()


def test_readable_by_plain_numpy(tmp_path: Path) -> None:
    write_npz(make_log(), tmp_path / "run.npz")
    with np.load(tmp_path / "run.npz", allow_pickle=False) as archive:
        assert archive.files == ["t_s", "i_vcm_a", "x_act_m", "true_pose", "__sensgrip__"]
        header = json.loads(str(archive["__sensgrip__"]))
    assert header["units"]["x_act_m"] == "m" and header["metadata"]["seed"] == 11


def test_plain_savez_file(tmp_path: Path) -> None:
    """A hand-made np.savez with t_s and suffixed channels reads, units from the suffixes."""
    t = np.arange(4) * 1e-3
    np.savez(tmp_path / "hand.npz", t_s=t, x_act_m=1e-3 * t)
    log = read_npz(tmp_path / "hand.npz")
    assert log.channel_names == ("x_act_m",) and dict(log.metadata) == {}


def test_truncated(tmp_path: Path) -> None:
    write_npz(make_log(), tmp_path / "run.npz")
    data = (tmp_path / "run.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(LogFormatError, match=r"cut.npz: not a readable .npz archive \(truncated or corrupt\?\)"):
        read_npz(tmp_path / "cut.npz")


def test_empty(tmp_path: Path) -> None:
    (tmp_path / "empty.npz").write_bytes(b"")
    with pytest.raises(LogFormatError, match=r"empty.npz: file is empty"):
        read_npz(tmp_path / "empty.npz")


def test_missing_time(tmp_path: Path) -> None:
    np.savez(tmp_path / "nt.npz", x_act_m=np.zeros(3))
    with pytest.raises(LogFormatError, match=r"nt.npz: no 't_s' member \(the time axis\); members are \['x_act_m'\]"):
        read_npz(tmp_path / "nt.npz")


def test_two_d_member(tmp_path: Path) -> None:
    np.savez(tmp_path / "2d.npz", t_s=np.arange(3.0), x_act_m=np.zeros((3, 2)))
    with pytest.raises(LogFormatError, match=r"member 'x_act_m' must be a 1-D number array, got dtype float64 shape \(3, 2\)"):
        read_npz(tmp_path / "2d.npz")


def test_header_lists_missing_channel(tmp_path: Path) -> None:
    header = {"format": "sensgrip-log", "version": 1, "channels": ["x_act_m", "i_vcm_a"], "units": {}, "metadata": {}}
    np.savez(tmp_path / "h.npz", t_s=np.arange(3.0), x_act_m=np.zeros(3), __sensgrip__=np.array(json.dumps(header)))
    with pytest.raises(LogFormatError, match=r"lists channels \['x_act_m', 'i_vcm_a'\], but the archive is missing \['i_vcm_a'\]"):
        read_npz(tmp_path / "h.npz")


def test_header_wrong_version(tmp_path: Path) -> None:
    header = {"format": "sensgrip-log", "version": 9, "channels": [], "units": {}, "metadata": {}}
    np.savez(tmp_path / "h.npz", t_s=np.arange(3.0), __sensgrip__=np.array(json.dumps(header)))
    with pytest.raises(LogFormatError, match=r"announces format 'sensgrip-log' v9"):
        read_npz(tmp_path / "h.npz")


def test_npz_values_validated_with_file_name(tmp_path: Path) -> None:
    np.savez(tmp_path / "dup.npz", t_s=np.array([0.0, 1.0, 1.0]))
    with pytest.raises(LogFormatError, match=r"dup.npz: time 't_s' must be strictly increasing: sample 2"):
        read_npz(tmp_path / "dup.npz")
    np.savez(tmp_path / "nan.npz", t_s=np.arange(3.0), i_vcm_a=np.array([0.0, np.nan, 0.0]))
    with pytest.raises(LogFormatError, match=r"nan.npz: channel 'i_vcm_a' holds nan at sample 1"):
        read_npz(tmp_path / "nan.npz")


# -- registry ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["run.csv", "run.mat", "run.npz", "RUN.CSV"])
def test_dispatch_round_trip(tmp_path: Path, name: str) -> None:
    write_log(make_log(), tmp_path / name)
    assert read_log(tmp_path / name) == make_log()


def test_registry_covers_the_same_formats() -> None:
    assert set(READERS) == set(WRITERS) == {".csv", ".mat", ".npz", ".mcap"}


def test_unknown_extension(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match=r"run.xlsx: cannot read a log with extension '.xlsx'; supported: .csv, .mat, .mcap, .npz"):
        read_log(tmp_path / "run.xlsx")
    with pytest.raises(LogFormatError, match=r"cannot write a log with extension ''"):
        write_log(make_log(), tmp_path / "run")


def test_dispatch_passes_check_units(tmp_path: Path) -> None:
    (tmp_path / "ma.csv").write_text("t_s,i_vcm_a\n0,250\n0.001,300\n")
    with pytest.raises(LogFormatError, match=r"(?s)ma.csv: .*i_vcm_a reaches 300.0 .*milliamperes"):
        read_log(tmp_path / "ma.csv")
    assert read_log(tmp_path / "ma.csv", check_units=False).n_samples == 2
