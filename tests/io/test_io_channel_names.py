"""A lab's own channel names, units and dropouts on reading (sensgrip.io.channel_map, checks, log, csv).

Each test reproduces a lab log that sensgrip refused without saying how to fix it (finder user6, F7):
Simulink signal names, encoder counts, a NaN dropout, a CSV time column named like MATLAB's.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.io

from sensgrip.errors import LogFormatError
from sensgrip.io import ChannelMap, ChannelMapEntry, Log, TIME_ALIASES, read_log, write_log
from sensgrip.io.channel_map import rename_channels

RATE = 1000.0  # [Hz]


def _signals(n: int = 1000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A slow sine of current and a slider position of a few mm, like Experiment 2's [s, A, m]."""
    t = np.arange(n) / RATE
    current = 0.5 + 0.4 * np.sin(2.0 * np.pi * t)
    position = 4e-3 * (1.0 - np.cos(2.0 * np.pi * t))
    return t, current, position


def _simulink_struct(path, t: np.ndarray, signals: dict[str, np.ndarray]) -> None:
    """A Scope's "Structure with time" as MATLAB saves it: each signal labelled by the model's name."""
    sig = np.zeros((1, len(signals)), dtype=[("values", object), ("label", object), ("blockName", object)])
    for j, (label, values) in enumerate(signals.items()):
        sig[0, j] = (values.reshape(-1, 1), label, "rig/Scope/" + label)
    scipy.io.savemat(path, {"ScopeData": {"time": t.reshape(-1, 1), "signals": sig}})


# -- a) a lab's names ----------------------------------------------------------------------------

def test_foreign_names_are_refused_naming_what_sensgrip_reads_and_the_option(tmp_path) -> None:
    """The old message listed unit suffixes only; now it names the channels sensgrip needs and --channels."""
    t, i, x = _signals()
    path = tmp_path / "lab.mat"
    _simulink_struct(path, t, {"Icmd": i, "Pos": x})
    with pytest.raises(LogFormatError, match=r"lab.mat: channels 'Icmd', 'Pos' have no unit suffix .*sensgrip reads "
                                             r"t_s, i_vcm_a \(or i_cmd_a\), x_act_m \(and load_mass_kg to calibrate\)"
                                             r".*--channels Icmd=NAME,Pos=NAME"):
        read_log(path)


@pytest.mark.parametrize("ext", [".mat", ".csv", ".npz"])
def test_channel_map_reads_foreign_names_as_sensgrip_ones(tmp_path, ext) -> None:
    """Renaming is exact (same float64 values) in every format that takes it; a factor multiplies."""
    t, i, x = _signals()
    path = tmp_path / f"lab{ext}"
    if ext == ".mat":
        _simulink_struct(path, t, {"Icmd": i, "Pos_mm": x * 1e3})
    elif ext == ".csv":
        rows = "\n".join(",".join(repr(float(v)) for v in r) for r in zip(t, i, x * 1e3))
        path.write_text("t_s,Icmd,Pos_mm\n" + rows + "\n")
    else:
        np.savez(path, t_s=t, Icmd=i, Pos_mm=x * 1e3)
    log = read_log(path, channels="Icmd=i_cmd_a,Pos_mm*1e-3=x_act_m")
    assert list(log.channels) == ["i_cmd_a", "x_act_m"]
    np.testing.assert_array_equal(log.channel("i_cmd_a"), i)
    # mm -> m by one multiplication: within an ulp or two of the original metres
    np.testing.assert_allclose(log.channel("x_act_m"), x, rtol=4e-16, atol=0.0)


def test_unknown_source_lists_the_logs_channels(tmp_path) -> None:
    t, i, x = _signals()
    path = tmp_path / "lab.mat"
    _simulink_struct(path, t, {"Icmd": i, "Pos": x})
    with pytest.raises(LogFormatError, match=r"lab.mat: the channel map \(--channels\) names 'Imcd', which the log "
                                             r"does not hold; it holds Icmd, Pos"):
        read_log(path, channels="Imcd=i_cmd_a,Pos=x_act_m")


def test_a_map_for_other_logs_of_the_rig_skips_absent_sources() -> None:
    """required=False (a chirp log of the rig has no load mass): absent sources are skipped, present ones mapped."""
    t, i, x = _signals()
    mapping = ChannelMap.parse("Icmd=i_cmd_a,Pos=x_act_m,Mass=load_mass_kg")
    with pytest.raises(LogFormatError, match=r"names 'Mass', which the log does not hold"):
        rename_channels({"Icmd": i, "Pos": x}, {}, mapping, source="chirp.mat")
    renamed, _ = rename_channels({"Icmd": i, "Pos": x}, {}, ChannelMap(mapping.entries, required=False),
                                 source="chirp.mat")
    assert list(renamed) == ["i_cmd_a", "x_act_m"]
    # a log that already holds the target of an absent source (a sensgrip-named load) is no clash there
    held = {"Icmd": i, "Pos": x, "load_mass_kg": np.zeros_like(t)}
    renamed, _ = rename_channels(held, {}, ChannelMap(mapping.entries, required=False), source="g.mat")
    assert list(renamed) == ["i_cmd_a", "x_act_m", "load_mass_kg"]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("Icmd=i_cmd", r"entry 'Icmd=i_cmd': the target is no sensgrip channel name: channel 'i_cmd' has no unit"),
        ("Icmd=true_i_vcm_a", r"'true_i_vcm_a' is a ground-truth name"),
        ("Zeit=t_s", r"'t_s' is the time axis, which sensgrip finds by its name \(one of t_s, tout, time, t\)"),
        ("Icmd", r"entry 'Icmd' is not SOURCE=NAME or SOURCE\*FACTOR=NAME"),
        ("Pos*=x_act_m", r"entry 'Pos\*=x_act_m' is not SOURCE=NAME"),
        ("Pos*mm=x_act_m", r"the factor 'mm' is not a number"),
        ("Pos*0=x_act_m", r"the factor must be a finite non-zero number, got 0.0"),
        ("Pos*nan=x_act_m", r"the factor must be a finite non-zero number, got nan"),
        ("Icmd=i_cmd_a,Imeas=i_cmd_a", r"names the target 'i_cmd_a' twice: Icmd=i_cmd_a, Imeas=i_cmd_a"),
        ("Pos=x_act_m,Pos=x_cmd_m", r"names the source 'Pos' twice"),
        ("", r"channel map must be SOURCE=NAME entries"),
    ],
)
def test_bad_channel_maps_are_refused(text: str, message: str) -> None:
    with pytest.raises(LogFormatError, match=message):
        ChannelMap.parse(text)


def test_a_target_the_log_already_holds_is_refused() -> None:
    t, i, x = _signals()
    with pytest.raises(LogFormatError, match=r"maps a channel to 'i_cmd_a', which the log already holds"):
        rename_channels({"Icmd": i, "i_cmd_a": i, "Pos": x}, {}, ChannelMap.parse("Icmd=i_cmd_a"), source="f")


def test_drop_removes_a_channel_sensgrip_has_no_name_for(tmp_path) -> None:
    t, i, x = _signals()
    path = tmp_path / "lab.mat"
    _simulink_struct(path, t, {"Icmd": i, "Pos": x, "Status": np.ones_like(t)})
    log = read_log(path, channels={"Icmd": "i_cmd_a", "Pos": "x_act_m", "Status": "-"})
    assert list(log.channels) == ["i_cmd_a", "x_act_m"]


def test_mcap_takes_a_channel_map_like_the_other_readers(tmp_path) -> None:
    """A foreign MCAP log with fields named otherwise (no unit suffix: skipped without a map) reads with
    ``--channels`` as a .mat or .csv one does."""
    pytest.importorskip("mcap")
    from mcap.writer import Writer

    t, i, x = _signals()
    path = tmp_path / "x.mcap"
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start()
        schema = w.register_schema(name="row", encoding="jsonschema", data=b"{}")
        chan = w.register_channel(topic="/sensgrip/log", message_encoding="json", schema_id=schema)
        for k in range(t.size):
            msg = json.dumps({"t_s": float(t[k]), "Icmd": float(i[k]), "Pos": float(x[k])}).encode()
            w.add_message(channel_id=chan, log_time=int(t[k] * 1e9), data=msg, publish_time=int(t[k] * 1e9))
        w.finish()
    with pytest.warns(UserWarning, match="Icmd, Pos"):
        plain = read_log(path)  # no map: the two fields are named and skipped, never dropped silently
    assert not plain.channels
    log = read_log(path, channels="Icmd=i_cmd_a,Pos=x_act_m")
    assert np.array_equal(log.channel("i_cmd_a"), i) and np.array_equal(log.channel("x_act_m"), x)


def test_entry_text_round_trips() -> None:
    mapping = ChannelMap.parse(" Icmd = i_cmd_a , EncCounts*-1e-6=x_act_m")
    assert mapping.entries == (ChannelMapEntry("Icmd", "i_cmd_a"), ChannelMapEntry("EncCounts", "x_act_m", -1e-6))
    assert ChannelMap.parse(mapping.text()) == mapping


# -- b) encoder counts ---------------------------------------------------------------------------

def test_position_in_encoder_counts_is_called_so_with_the_map_that_converts_it(tmp_path) -> None:
    """Whole numbers up to 8000 under x_act_m: counts of a 1 um encoder, not millimetres (the old message)."""
    t, i, x = _signals()
    counts = np.round(x / 1e-6)
    path = tmp_path / "g.npz"
    np.savez(path, t_s=t, i_cmd_a=i, x_act_m=counts)
    with pytest.raises(LogFormatError, match=r"x_act_m looks like encoder counts \(integers up to 8000, at sample "
                                             r"\d+\); sensgrip expects metres: multiply by the encoder's resolution "
                                             r"\(1 um per count: --channels x_act_m\*1e-6=x_act_m"):
        read_log(path)
    log = read_log(path, channels="x_act_m*1e-6=x_act_m")
    # counts x 1e-6 m: the 1 um quantisation of np.round is all that separates it from the original
    np.testing.assert_allclose(log.channel("x_act_m"), x, atol=0.5e-6 + 1e-15)


def test_millimetres_still_read_as_millimetres_with_the_map_shown(tmp_path) -> None:
    """Whole millimetres stay below COUNTS_MIN (the stroke is 15 mm): the millimetre message, now with the map."""
    t, i, x = _signals()
    path = tmp_path / "g.npz"
    np.savez(path, t_s=t, i_cmd_a=i, x_act_m=np.round(x * 1e3))
    with pytest.raises(LogFormatError, match=r"x_act_m reaches 8.0 .* looks like millimetres; sensgrip expects metres "
                                             r"\(divide by 1000\); on reading: --channels x_act_m\*1e-3=x_act_m"):
        read_log(path)


def test_a_counts_suffix_gets_its_map() -> None:
    t, i, x = _signals()
    with pytest.raises(LogFormatError, match=r"channel 'x_act_counts' has a non-SI unit suffix '_counts' \(encoder "
                                             r"counts: .*--channels x_act_counts\*1e-6=x_act_m"):
        Log(t, {"i_cmd_a": i, "x_act_counts": np.round(x / 1e-6)})


# -- e) a NaN dropout ----------------------------------------------------------------------------

def _dropout(n: int = 1000, k0: int = 60, width: int = 15) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    t, i, x = _signals(n)
    i, x = i.copy(), x.copy()
    i[k0:k0 + width] = np.nan
    x[k0:k0 + width] = np.nan
    return t, {"i_cmd_a": i, "x_act_m": x}


def test_nan_dropout_says_where_how_many_and_what_to_do(tmp_path) -> None:
    t, channels = _dropout()
    path = tmp_path / "g.mat"
    scipy.io.savemat(path, {"tout": t, **channels})
    with pytest.raises(LogFormatError, match=r"g.mat: channel 'i_cmd_a' holds nan at sample 60 \(t = 0.06 s\); 15 "
                                             r"non-finite sample\(s\) in all, samples 60 to 74 \(t = 0.06 to 0.074 s\),"
                                             r" also in 'x_act_m': a logger dropout\? .*delete those rows"):
        read_log(path)


def test_nan_dropout_in_csv_names_the_line_and_the_fix(tmp_path) -> None:
    t, channels = _dropout()
    channels["x_act_m"][150] = np.nan  # a second stretch, in one channel
    log_text = "t_s,i_cmd_a,x_act_m\n" + "\n".join(
        ",".join(repr(float(v)) for v in row) for row in zip(t, channels["i_cmd_a"], channels["x_act_m"])) + "\n"
    with pytest.raises(LogFormatError, match=r"line 62 \(sample 60\), column 2 \('i_cmd_a'\) holds nan; values must "
                                             r"be finite; 16 non-finite sample\(s\) in all, samples 60 to 150 .*in 2 "
                                             r"stretches.*delete those rows"):
        from sensgrip.io import parse_csv

        parse_csv(log_text)


# -- f) the CSV time column --------------------------------------------------------------------------

@pytest.mark.parametrize("alias", TIME_ALIASES)
def test_csv_time_column_takes_the_mat_aliases(tmp_path, alias: str) -> None:
    """Any name a .mat time vector may have names the CSV's first column too (one list, log.TIME_ALIASES)."""
    t, i, x = _signals()
    reference = Log(t, {"i_cmd_a": i, "x_act_m": x})
    path = tmp_path / "g.csv"
    write_log(reference, path)
    lines = path.read_text().splitlines()
    header = next(k for k, line in enumerate(lines) if not line.startswith("#"))
    lines[header] = lines[header].replace("t_s", alias, 1)
    units = next(k for k, line in enumerate(lines) if line.startswith("# units:"))
    lines[units] = lines[units].replace("t_s=s", f"{alias}=s")  # the units line names the column as the header does
    path.write_text("\n".join(lines) + "\n")
    assert read_log(path) == reference
