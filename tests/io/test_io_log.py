"""The Log type: validation, ground-truth protection, convenience methods, unit plausibility."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sensgrip.errors import InputError, LogFormatError, ProtectedChannelError
from sensgrip.io import Log, check_unit_plausibility, unit_from_name, unit_problems


def make_log(n: int = 11, rate: float = 1000.0) -> Log:
    """A 1 kHz log with a measured current and displacement and two ground-truth channels."""
    t = np.arange(n) / rate
    return Log(
        t,
        {
            "i_vcm_a": 0.5 * np.sin(t),
            "x_act_m": 1e-3 * t,
            "true_f_act_n": 2.0 * t,
            "true_pose": np.zeros(n),
        },
        metadata={"design": "nylon", "seed": 7},
    )


# -- unit_from_name -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "unit"),
    [
        ("t_s", "s"),
        ("i_cmd_a", "A"),
        ("x_act_m", "m"),
        ("load_mass_kg", "kg"),
        ("v_cmd_v", "V"),
        ("f_act_n", "N"),
        ("temp_coil_c", "degC"),
        ("temp_coil_k", "K"),
        ("theta_rad", "rad"),
        ("k_drive_n_per_m", "N/m"),  # longest suffix wins over _m
        ("f_cut_hz", "Hz"),
        ("r_coil_ohm", "ohm"),
        ("p_coil_w", "W"),
        ("v_act_m_per_s", "m/s"),  # longest suffix wins over _s
        ("true_f_act_n", "N"),
        ("true_pose", "1"),
    ],
)
def test_unit_from_name(name: str, unit: str) -> None:
    assert unit_from_name(name) == unit


def test_unit_from_name_rejects_missing_suffix() -> None:
    with pytest.raises(LogFormatError, match=r"'position' has no unit suffix"):
        unit_from_name("position")


def test_unit_from_name_explains_non_si_suffix() -> None:
    with pytest.raises(LogFormatError, match=r"'x_act_mm' has a non-SI unit suffix '_mm' \(millimetres: divide by 1000"):
        unit_from_name("x_act_mm")


def test_unit_from_name_rejects_bad_identifier() -> None:
    with pytest.raises(LogFormatError, match=r"channel name 'x act_m' is not valid"):
        unit_from_name("x act_m")


# -- construction ---------------------------------------------------------------------------


def test_units_are_completed_from_suffixes() -> None:
    log = make_log()
    assert dict(log.units) == {"t_s": "s", "i_vcm_a": "A", "x_act_m": "m", "true_f_act_n": "N", "true_pose": "1"}


def test_arrays_are_read_only_copies() -> None:
    t = np.array([0.0, 1.0, 2.0])
    x = np.array([0.0, 1e-3, 2e-3])
    log = Log(t, {"x_act_m": x})
    x[0] = 5.0  # the caller's array must not alias the frozen log
    assert log.channels["x_act_m"][0] == 0.0
    with pytest.raises(ValueError, match="read-only"):
        log.channels["x_act_m"][0] = 1.0
    with pytest.raises(TypeError):
        log.channels["new_m"] = x  # type: ignore[index]
    with pytest.raises(dataclasses.FrozenInstanceError):
        log.time = t  # type: ignore[misc]


def test_integer_input_becomes_float64() -> None:
    log = Log(np.array([0, 1, 2]), {"n_a": np.array([1, 2, 3])})
    assert log.time.dtype == np.float64 and log.channels["n_a"].dtype == np.float64


def test_declared_unit_must_match_suffix() -> None:
    with pytest.raises(LogFormatError, match=r"'x_act_m' is declared in 'mm' but its name implies 'm'"):
        Log(np.arange(3.0), {"x_act_m": np.zeros(3)}, units={"x_act_m": "mm"})


def test_time_unit_must_be_seconds() -> None:
    with pytest.raises(LogFormatError, match=r"'t_s' is declared in 'ms'"):
        Log(np.arange(3.0), {}, units={"t_s": "ms"})


def test_units_for_unknown_channel_rejected() -> None:
    with pytest.raises(LogFormatError, match=r"units given for channels the log does not hold: \['y_m'\]"):
        Log(np.arange(3.0), {"x_act_m": np.zeros(3)}, units={"y_m": "m"})


def test_duplicated_time_names_sample_and_values() -> None:
    with pytest.raises(LogFormatError, match=r"sample 2 \(t = 0.001 s\) does not exceed sample 1 \(t = 0.001 s\), a duplicated"):
        Log(np.array([0.0, 0.001, 0.001, 0.003]), {})


def test_backwards_time() -> None:
    with pytest.raises(LogFormatError, match=r"sample 3 \(t = 0.0015 s\).*time goes backwards"):
        Log(np.array([0.0, 0.001, 0.002, 0.0015]), {})


def test_non_finite_channel_names_channel_and_sample() -> None:
    x = np.zeros(5)
    x[3] = np.nan
    x[4] = np.inf
    with pytest.raises(LogFormatError, match=r"'x_act_m' holds nan at sample 3 \(t = 3.0 s\); 2 non-finite"):
        Log(np.arange(5.0), {"x_act_m": x})


def test_non_finite_time() -> None:
    with pytest.raises(LogFormatError, match=r"time 't_s' holds inf at sample 2"):
        Log(np.array([0.0, 1.0, np.inf]), {})


def test_length_mismatch() -> None:
    with pytest.raises(LogFormatError, match=r"'x_act_m' has 2 samples but time 't_s' has 3"):
        Log(np.arange(3.0), {"x_act_m": np.zeros(2)})


def test_two_d_channel() -> None:
    with pytest.raises(LogFormatError, match=r"'x_act_m' must be 1-D \(time on axis 0\), got shape \(3, 1\)"):
        Log(np.arange(3.0), {"x_act_m": np.zeros((3, 1))})


def test_too_few_samples() -> None:
    with pytest.raises(LogFormatError, match=r"at least 2 samples, got 1"):
        Log(np.array([0.0]), {})


def test_time_as_channel_rejected() -> None:
    with pytest.raises(LogFormatError, match=r"'t_s' is the time axis"):
        Log(np.arange(3.0), {"t_s": np.arange(3.0)})


def test_non_numeric_channel() -> None:
    with pytest.raises(LogFormatError, match=r"channel 'x_act_m' must hold numbers \[m\], got dtype bool"):
        Log(np.arange(3.0), {"x_act_m": np.array([True, False, True])})


def test_metadata_is_normalised_to_json() -> None:
    log = Log(np.arange(3.0), {}, metadata={"seed": np.int64(3), "gains": (1, 2.5), "versions": {"numpy": "2.0"}})
    assert dict(log.metadata) == {"seed": 3, "gains": [1, 2.5], "versions": {"numpy": "2.0"}}
    assert type(log.metadata["seed"]) is int


@pytest.mark.parametrize(
    ("metadata", "message"),
    [
        ({"x": object()}, r"metadata\['x'\] = <object.*is not a finite JSON value"),
        ({"x": float("nan")}, r"metadata\['x'\] = nan is not a finite JSON value"),
        ({1: "a"}, r"metadata keys must be strings, got 1"),
        ({"seed": True}, r"metadata\['seed'\] must be int or null, got True"),
        ({"versions": {"numpy": 2}}, r"metadata\['versions'\]\['numpy'\] must be a version string, got 2"),
    ],
)
def test_bad_metadata(metadata: dict, message: str) -> None:
    with pytest.raises(LogFormatError, match=message):
        Log(np.arange(3.0), {}, metadata=metadata)


# -- ground truth ---------------------------------------------------------------------------


def test_channel_refuses_ground_truth() -> None:
    log = make_log()
    with pytest.raises(ProtectedChannelError, match=r"'true_f_act_n' is ground truth; estimators may not read it"):
        log.channel("true_f_act_n")


def test_protected_error_is_a_value_error() -> None:
    assert issubclass(ProtectedChannelError, ValueError)


def test_ground_truth_accessor() -> None:
    log = make_log()
    np.testing.assert_array_equal(log.ground_truth("true_f_act_n"), 2.0 * log.time)
    with pytest.raises(InputError, match=r"reads only true_\* channels, got 'x_act_m'; use channel\('x_act_m'\)"):
        log.ground_truth("x_act_m")


def test_measured_drops_ground_truth() -> None:
    log = make_log()
    measured = log.measured()
    assert measured.channel_names == ("i_vcm_a", "x_act_m") == log.measured_names
    assert log.ground_truth_names == ("true_f_act_n", "true_pose")
    assert "true_pose" not in measured.units
    assert measured.metadata == log.metadata


def test_channel_returns_time_and_measured() -> None:
    log = make_log()
    assert log.channel("t_s") is log.time
    assert log.channel("x_act_m") is log.channels["x_act_m"]


def test_require_lists_missing_and_present() -> None:
    log = make_log()
    log.require("t_s", "i_vcm_a", "true_pose")
    with pytest.raises(LogFormatError, match=r"missing channel\(s\) \['v_cmd_v'\]; it holds \['t_s', 'i_vcm_a'"):
        log.require("i_vcm_a", "v_cmd_v")
    with pytest.raises(LogFormatError, match=r"missing channel\(s\) \['f_act_n'\]"):
        log.channel("f_act_n")


# -- convenience ----------------------------------------------------------------------------


def test_sizes_and_rates() -> None:
    """11 samples at 1 kHz span 10 ms."""
    log = make_log()
    assert log.n_samples == 11
    assert log.duration == pytest.approx(0.01, rel=1e-12)  # float rounding of k / 1000 only
    assert log.sample_rate == pytest.approx(1000.0, rel=1e-9)


def test_sample_rate_is_median_so_a_gap_does_not_matter() -> None:
    t = np.concatenate([np.arange(10) * 0.01, [1.0]])
    assert Log(t, {}).sample_rate == pytest.approx(100.0, rel=1e-9)


def test_with_channels_adds_and_replaces() -> None:
    log = make_log()
    new = log.with_channels(v_cmd_v=np.ones(11), x_act_m=np.zeros(11))
    assert new.channel_names == ("i_vcm_a", "x_act_m", "true_f_act_n", "true_pose", "v_cmd_v")
    assert new.units["v_cmd_v"] == "V"
    assert np.all(new.channel("x_act_m") == 0.0)
    assert np.any(log.channel("x_act_m") != 0.0)  # the original is unchanged


def test_slice_is_half_open() -> None:
    log = make_log()
    part = log.slice(0.002, 0.005)
    np.testing.assert_array_equal(part.time, log.time[2:5])
    assert part.channel_names == log.channel_names and part.metadata == log.metadata
    assert log.slice(0.009).n_samples == 2
    with pytest.raises(LogFormatError, match=r"slice \[0.5, inf\) s holds 0 sample\(s\)"):
        log.slice(0.5)


def test_concat_round_trips_slices() -> None:
    log = make_log()
    assert Log.concat([log.slice(0.0, 0.004), log.slice(0.004)]) == log


def test_concat_rejects_overlap_and_mismatch() -> None:
    log = make_log()
    with pytest.raises(LogFormatError, match=r"strictly increasing: sample 11"):
        Log.concat([log, log])
    with pytest.raises(LogFormatError, match=r"log 1 has channels"):
        Log.concat([log, log.measured()])
    other = dataclasses.replace(log, time=log.time + 1.0, metadata={"seed": 8})
    with pytest.raises(LogFormatError, match=r"log 1 has different metadata from log 0; pass metadata="):
        Log.concat([log, other])
    assert Log.concat([log, other], metadata={"seed": 0}).metadata == {"seed": 0}
    with pytest.raises(LogFormatError, match=r"at least one log"):
        Log.concat([])


def test_equality() -> None:
    assert make_log() == make_log()
    assert make_log() != make_log(12)
    assert make_log() != dataclasses.replace(make_log(), metadata={})
    with pytest.raises(TypeError):
        hash(make_log())


def test_repr_is_compact() -> None:
    assert repr(make_log()).startswith("Log(n_samples=11, t=[0.0, 0.01] s, channels=['i_vcm_a'")


# -- unit plausibility ----------------------------------------------------------------------


def test_millimetres_detected() -> None:
    t = np.arange(3.0) * 1e-3
    log = Log(t, {"x_act_m": np.array([0.0, 4.0, 8.0])})
    with pytest.raises(
        LogFormatError,
        match=r"(?s)run.csv: .*x_act_m reaches 8.0 at sample 2 .* — that looks like millimetres; "
        r"sensgrip expects metres \(divide by 1000\)",
    ):
        check_unit_plausibility(log, "run.csv")


@pytest.mark.parametrize(
    ("name", "value", "mistake"),
    [
        ("i_vcm_a", 350.0, "milliamperes"),
        ("true_x_act_m", -0.2, "millimetres"),
        ("d_obj_m", 40.0, "millimetres"),
        ("v_cmd_v", 2400.0, "millivolts"),
        ("load_mass_kg", 200.0, "grams"),
        ("temp_coil_c", 300.0, "kelvin"),
        ("theta_rad", 45.0, "degrees"),
        ("true_pose", 4.0, "not a pose code"),
    ],
)
def test_range_rules(name: str, value: float, mistake: str) -> None:
    log = Log(np.arange(2.0) * 1e-3, {name: np.array([0.0, value])})
    (problem,) = unit_problems(log)
    assert problem.startswith(f"{name} reaches {value!r}") and mistake in problem


def test_every_pose_code_of_the_mechanics_passes() -> None:
    """The twin writes Pose.DISTAL_ONLY (3) where the fingertips reach a large disk first: a 96 mm grasp
    log was refused as "not a pose code" (user walkthrough)."""
    from sensgrip.mechanics import Pose

    log = Log(np.arange(4.0) * 1e-3, {"true_pose": np.array([float(p) for p in Pose])})
    assert unit_problems(log) == []


def test_plausible_values_pass() -> None:
    """The stroke is +-15 mm: 0.015 m is fine, so are currents of a few A and a 90 mm fingertip x."""
    log = Log(
        np.arange(2.0) * 1e-3,
        {"x_act_m": np.array([-0.015, 0.015]), "i_vcm_a": np.array([-3.0, 3.0]), "x_tip_m": np.array([0.08, 0.09])},
    )
    assert unit_problems(log) == []


def test_milliseconds_time_detected() -> None:
    """2000 samples at 1 ms logged in milliseconds: median spacing 1.0 'seconds'."""
    log = Log(np.arange(2000.0), {})
    with pytest.raises(LogFormatError, match=r"t_s has 2000 samples spaced 1.0 apart .*milliseconds; sensgrip expects seconds"):
        check_unit_plausibility(log)
    assert unit_problems(Log(np.arange(1000.0), {})) == []  # a short slow log is plausible


def test_all_problems_listed() -> None:
    log = Log(np.arange(2.0) * 1e-3, {"x_act_m": np.array([0.0, 8.0]), "i_vcm_a": np.array([0.0, 500.0])})
    assert len(unit_problems(log)) == 2
