"""MCAP logs: a Log round-trips exactly, live logs read back, bad files are refused naming the file."""

from __future__ import annotations

import json

import numpy as np
import pytest

mcap = pytest.importorskip("mcap", reason="MCAP logs need the mcap extra")

from sensgrip.errors import LogFormatError  # noqa: E402
from sensgrip.io import Log, read_log, write_log  # noqa: E402
from sensgrip.io.mcap import TOPIC, McapStreamWriter  # noqa: E402


def _log() -> Log:
    rng = np.random.default_rng(4)
    t = np.arange(50) / 1000.0
    return Log(t, {"i_vcm_a": rng.normal(0.3, 0.1, 50), "x_act_m": rng.normal(1e-3, 1e-4, 50),
                   "pose": np.repeat([0.0, 1.0], 25)}, {}, {"twin": {"seed": 4}, "note": "test"})


def test_round_trip_is_exact(tmp_path):
    """JSON keeps every float64 exactly (shortest repr), so the log reads back equal."""
    log = _log()
    p = tmp_path / "run.mcap"
    write_log(log, p)
    assert read_log(p) == log
    assert not (tmp_path / "run.mcap.partial").exists()


def test_messages_foxglove_reads_and_nulls_that_are_not_channels(tmp_path):
    p = tmp_path / "live.mcap"
    with McapStreamWriter(p, ["x_act_m", "k_drive_n_per_m"]) as w:
        w.write(0.0, {"x_act_m": 1e-3, "k_drive_n_per_m": float("nan")}, annotations={"mode": "closing"})
        w.write(0.01, {"x_act_m": 1.1e-3, "k_drive_n_per_m": 400.0})
    with open(p, "rb") as f:
        reader = mcap.reader.make_reader(f)
        schema, channel, message = next(iter(reader.iter_messages(topics=[TOPIC])))
        assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
        assert "k_drive_n_per_m" in json.loads(schema.data)["properties"]
        assert json.loads(message.data) == {"t_s": 0.0, "x_act_m": 1e-3, "k_drive_n_per_m": None,
                                            "annotations": {"mode": "closing"}}
        assert message.log_time == 0
    log = read_log(p)
    assert list(log.channels) == ["x_act_m"]
    assert log.metadata["mcap"]["dropped"] == ["k_drive_n_per_m"]


def test_an_error_while_streaming_leaves_no_final_file(tmp_path):
    p = tmp_path / "live.mcap"
    with pytest.raises(RuntimeError, match="boom"), McapStreamWriter(p, ["x_act_m"]) as w:
        w.write(0.0, {"x_act_m": 1e-3})
        raise RuntimeError("boom")
    assert not p.exists() and (tmp_path / "live.mcap.partial").exists()


def test_bad_files_are_refused_naming_the_file(tmp_path):
    p = tmp_path / "junk.mcap"
    p.write_bytes(b"not an mcap file at all")
    with pytest.raises(LogFormatError, match=r"junk.mcap: not a readable MCAP file"):
        read_log(p)
    empty = tmp_path / "empty.mcap"
    McapStreamWriter(empty, ["x_act_m"]).close()
    with pytest.raises(LogFormatError, match=r"empty.mcap: no message on topic /sensgrip/log"):
        read_log(empty)
    bad_t = tmp_path / "bad_t.mcap"
    with McapStreamWriter(bad_t, ["x_act_m"]) as w:
        w.write(0.0, {"x_act_m": 1e-3})
        w.write(0.0, {"x_act_m": 1e-3})
    with pytest.raises(LogFormatError, match=r"bad_t.mcap: .*increasing"):
        read_log(bad_t)
