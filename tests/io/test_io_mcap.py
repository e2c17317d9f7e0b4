"""MCAP logs: a Log round-trips exactly, live logs read back, bad files are refused naming the file."""

from __future__ import annotations

import json

import numpy as np
import pytest

mcap = pytest.importorskip("mcap", reason="MCAP logs need the mcap extra")

from sensgrip.errors import InputError, LogFormatError  # noqa: E402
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
    # the annotation is the writer's own (declared in the header); the null is not declared sparse
    with pytest.warns(UserWarning, match=r"live.mcap: 1 field\(s\) of the messages not read as channels: "
                                         r"k_drive_n_per_m \(why"):
        log = read_log(p)
    assert list(log.channels) == ["x_act_m"]
    assert list(log.metadata["mcap"]["skipped"]) == ["k_drive_n_per_m", "annotations.mode"]
    assert log.metadata["mcap"]["declared"] == ["annotations.mode"]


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


def _live(path, fields, rows) -> None:
    """A live log as sensgrip serve --mcap streams it: (t, values, annotations) per message."""
    with McapStreamWriter(path, fields) as w:
        for t, values, annotations in rows:
            w.write(t, values, annotations=annotations)


def test_every_field_of_a_live_log_is_read_or_named(tmp_path):
    """The drive stiffness has no value before its first interval and again at a new session (null);
    gOBJ, gFLT and the mode are annotations.  The reader had left the stiffness out (named only in
    the metadata) and the annotations without a word: each must be a channel, or be named with its
    reason and readable where it has values."""
    from sensgrip.io.mcap import read_mcap_field  # noqa: PLC0415 - the old reader had none (this test fails there)

    p = tmp_path / "live.mcap"
    t = [k / 100.0 for k in range(10)]
    k_drive = [None, None, None, 410.5, 402.25, 398.0, None, 395.0, 1e3 / 3.0, 388.0]
    modes = ["activating"] * 3 + ["closing"] * 3 + ["activating"] + ["gripping"] * 3
    gobj = [3, 3, 3, 0, 0, 0, 3, 0, 2, 2]
    rows = [(t[k], {"i_vcm_a": 0.1 * k, "x_act_m": 1e-4 * k, "k_drive_n_per_m": k_drive[k], "pose": float(k > 7)},
             {"mode": modes[k], "gobj": gobj[k], "gflt": 0}) for k in range(10)]
    _live(p, ["i_vcm_a", "x_act_m", "k_drive_n_per_m", "pose"], rows)
    with pytest.warns(UserWarning, match=r"1 field\(s\).*k_drive_n_per_m.*read_mcap_field"):
        log = read_log(p)
    assert list(log.channels) == ["i_vcm_a", "x_act_m", "pose"]
    assert np.array_equal(log.channel("i_vcm_a"), [0.1 * k for k in range(10)])  # JSON keeps float64 exactly
    skipped = log.metadata["mcap"]["skipped"]
    written = {"i_vcm_a", "x_act_m", "k_drive_n_per_m", "pose", "annotations.mode", "annotations.gobj",
               "annotations.gflt"}
    assert set(log.channels) | set(skipped) == written and not set(log.channels) & set(skipped)
    assert skipped["k_drive_n_per_m"].startswith("null (no value) in 4 of 10 messages (first at t_s = 0.0)")
    tk, kv = read_mcap_field(p, "k_drive_n_per_m")
    have = [k for k in range(10) if k_drive[k] is not None]
    assert np.array_equal(tk, [t[k] for k in have]) and np.array_equal(kv, [k_drive[k] for k in have])
    assert kv.dtype == np.float64
    tg, g = read_mcap_field(p, "annotations.gobj")
    assert np.array_equal(tg, t) and np.array_equal(g, gobj)
    _, m = read_mcap_field(p, "annotations.mode")
    assert m.dtype == object and list(m) == modes
    with pytest.raises(LogFormatError, match=r"live.mcap: no message holds a value for field 'f_hat_n'; fields: "):
        read_mcap_field(p, "f_hat_n")


def test_a_foreign_mcap_without_the_header_loses_no_field_unsaid(tmp_path):
    """No sensgrip header: the fields come from the messages.  One that first appears in the second
    message had been ignored (the first message's keys were the channels), a bool ignored, and a
    number with no unit suffix had made the whole file unreadable."""
    p = tmp_path / "foreign.mcap"
    with open(p, "wb") as f:
        w = mcap.writer.Writer(f)
        w.start(profile="", library="another")
        ch = w.register_channel(TOPIC, "json", w.register_schema("x", "jsonschema", b"{}"))
        for k, msg in enumerate([{"t_s": 0.0, "x_act_m": 1e-3, "ok": True, "temperature": 21.5},
                                 {"t_s": 0.5, "x_act_m": 2e-3, "i_vcm_a": 0.25, "ok": False, "temperature": 21.6},
                                 {"t_s": 1.0, "x_act_m": 3e-3, "i_vcm_a": 0.5, "ok": True, "temperature": 21.7}]):
            w.add_message(ch, log_time=k, publish_time=k, data=json.dumps(msg).encode(), sequence=k)
        w.finish()
    with pytest.warns(UserWarning, match=r"foreign.mcap: 3 field\(s\)"):
        log = read_log(p)
    assert list(log.channels) == ["x_act_m"]
    skipped = log.metadata["mcap"]["skipped"]
    assert skipped["i_vcm_a"].startswith("absent in 1 of 3 messages (first at t_s = 0.0)")
    assert skipped["ok"].startswith("not a number (bool True) in 3 of 3 messages")
    assert skipped["temperature"].startswith("not a channel name: channel 'temperature' has no unit suffix")


def test_a_log_without_gaps_reads_back_without_a_warning(tmp_path):
    """Nothing skipped, nothing said: write_mcap's log round-trips with no 'mcap' metadata entry."""
    import warnings  # noqa: PLC0415

    p = tmp_path / "run.mcap"
    write_log(_log(), p)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log = read_log(p)
    assert "mcap" not in log.metadata and log == _log()


def test_what_the_writer_declared_is_named_without_a_warning(tmp_path, recwarn):
    """A live log warned on every read about its own drive stiffness (null until the monitor's first
    interval) and its annotations, which the format says it has.  Declared sparse, a field that is
    only null where it has no value is named (skipped, declared) but not warned of; the same field
    holding a string, or another null field, still warns; a foreign file's header cannot declare."""
    p = tmp_path / "live.mcap"
    with McapStreamWriter(p, ["x_act_m", "k_drive_n_per_m"], sparse=["k_drive_n_per_m"]) as w:
        w.write(0.0, {"x_act_m": 1e-3, "k_drive_n_per_m": None}, annotations={"mode": "closing"})
        w.write(0.01, {"x_act_m": 1.1e-3, "k_drive_n_per_m": 400.0}, annotations={"mode": "gripping"})
    log = read_log(p)
    assert not [w for w in recwarn if issubclass(w.category, UserWarning)]
    assert set(log.metadata["mcap"]["skipped"]) == set(log.metadata["mcap"]["declared"]) == {
        "k_drive_n_per_m", "annotations.mode"}
    # declared sparse but holding a string, and an undeclared null: warned of, by name
    bad = tmp_path / "bad.mcap"
    with McapStreamWriter(bad, ["x_act_m", "k_drive_n_per_m", "f_hat_n"], sparse=["k_drive_n_per_m"]) as w:
        w.write(0.0, {"x_act_m": 1e-3, "k_drive_n_per_m": 1.0, "f_hat_n": None})
        w._writer.add_message(w._channel, log_time=10**7, publish_time=10**7, sequence=1, data=json.dumps(
            {"t_s": 0.01, "x_act_m": 1e-3, "k_drive_n_per_m": "n/a", "f_hat_n": 1.0}).encode())
    with pytest.warns(UserWarning, match=r"bad.mcap: 2 field\(s\) of the messages not read as channels: "
                                         r"k_drive_n_per_m, f_hat_n"):
        read_log(bad)
    with pytest.raises(InputError, match=r"McapStreamWriter: sparse fields must be among fields \['x_act_m'\], "
                                         r"got \['k_drive_n_per_m'\]"):
        McapStreamWriter(tmp_path / "x.mcap", ["x_act_m"], sparse=["k_drive_n_per_m"])
    assert not (tmp_path / "x.mcap.partial").exists()
