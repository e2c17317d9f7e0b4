"""Time-domain twin: physics against the device models, contracts of the log, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from sensgrip.backends.twin import TwinBackend
from sensgrip.commands import CommandProfile
from sensgrip.devices.encoder import EncoderParams
from sensgrip.devices.vcm import (
    force_constant,
    steady_state_temperature_rise_at_voltage,
)
from sensgrip.errors import InputError, ProtectedChannelError, StrokeError
from sensgrip.io import read_log, write_log
from sensgrip.mechanics.contact import Disk
from sensgrip.twin.gripper_load import tabulate_gripper_load
from sensgrip.twin.imperfections import Imperfections
from sensgrip.twin.simulate import simulate
from sensgrip.units import MM

RATE = 500.0  # [Hz] the stage's 60 rad/s is resolved; the twin substeps stiffer contacts itself


@pytest.fixture(scope="module")
def ideal_backend():
    """Ideal encoder (no quantisation, no noise, no periodic error): positions compare exactly."""
    return TwinBackend(encoder=EncoderParams.ideal())


@pytest.fixture(scope="module")
def backend():
    return TwinBackend()


def _hold(values_and_durations, rate=RATE):
    return np.concatenate([np.full(round(d * rate), v) for v, d in values_and_durations])


def _kf(x, vcm):
    return force_constant(x, vcm.kf_a, vcm.kf_b, vcm.kf_c)


def test_settled_position_is_the_static_equilibrium_of_the_devices(ideal_backend) -> None:
    """Bare stage, 0 -> 0.4 A step held 8 s: K_f(x) i = K (x - x0).  The ringing decays as
    exp(-zeta w t) = exp(-0.03 * 59.7 * 8) = 6e-7 of a 3 mm step (2 nm): tolerance 10 nm."""
    profile = CommandProfile("test", "current", RATE, _hold([(0.0, 0.2), (0.4, 8.0)]))
    log = ideal_backend.execute(profile, seed=1)
    stage, vcm = ideal_backend.config.stage, ideal_backend.config.vcm
    i_end = float(log.ground_truth("true_i_vcm_a")[-1])  # the amplifier's real current (gain scatter)
    x_eq = brentq(lambda x: _kf(x, vcm) * i_end - stage.stiffness * (x - stage.rest_position), -0.05, 0.05)
    assert log.ground_truth("true_x_act_m")[-1] == pytest.approx(x_eq, abs=10e-9)
    assert log.channel("x_act_m")[-1] == pytest.approx(x_eq, abs=10e-9)  # ideal encoder reads the truth
    assert abs(i_end - 0.4) < 0.4 * 0.04  # App. B: the gain scatters by ~1.3 % (2 mA/V of 150)


def test_coupled_equilibrium_includes_gripper_and_wire() -> None:
    """Gripper on a 92 mm disk, creep off, 0.9 A held: K_f(x) i - K x = F_grip(x_g) with
    x_g = x - F_grip / k_w (wire).  Tolerance 50 nm: the coupled stage (K ~ 1000 N/m, zeta ~ 0.023)
    rings down as exp(-1.8 t): 12 s leave 1e-9 of a 3 mm step."""
    backend = TwinBackend(encoder=EncoderParams.ideal(),
                          imperfections=dataclasses.replace(Imperfections(), creep_fraction=0.0))
    profile = CommandProfile("test", "current", RATE, _hold([(0.2, 0.2), (0.9, 12.0)]), gripper_coupled=True,
                             disk_diameter=92 * MM)
    log = backend.execute(profile, seed=3)
    stage, vcm = backend.config.stage, backend.config.vcm
    x = float(log.ground_truth("true_x_act_m")[-1])
    xg = float(log.ground_truth("true_x_slider_m")[-1])
    f = float(log.ground_truth("true_f_act_n")[-1])
    i = float(log.ground_truth("true_i_vcm_a")[-1])
    assert f > 0 and log.ground_truth("true_pose")[-1] >= 1  # 0.9 A closes the gripper onto the disk
    assert _kf(x, vcm) * i - stage.stiffness * x == pytest.approx(f, abs=stage.stiffness * 50e-9)
    assert x - xg == pytest.approx(f / stage.wire_stiffness, rel=1e-6)  # wire stretch, a few um


def test_voltage_step_peak_and_thermal_settling(backend) -> None:
    """5.5.2: after the stage stops (2 s >> 1 / (zeta w) ~ 0.1 s with back-EMF damping) the current
    peaks within 2 % of E / R0 and falls as the coil heats to the steady state of eqs 5-7
    (2500 s = 5.6 thermal time constants: within 1 %)."""
    from sensgrip.experiments import VoltageStep, run

    log = run(VoltageStep(duration=2500.0, rate_hz=2.0), backend, seed=0)
    vcm = backend.config.vcm
    i = log.channel("i_vcm_a")  # voltage mode: an exact ammeter
    settled = log.time >= 2.0
    e_over_r = 10.7 / vcm.resistance
    assert float(np.max(i[settled])) == pytest.approx(e_over_r, rel=0.02)
    assert float(np.max(i[settled])) <= e_over_r
    rise = steady_state_temperature_rise_at_voltage(10.7, vcm)
    assert log.ground_truth("true_temp_coil_c")[-1] - 20.0 == pytest.approx(rise, rel=0.01)
    assert i[-1] == pytest.approx(e_over_r / (1 + vcm.temperature_coefficient * rise), rel=0.01)
    assert log.ground_truth("true_temp_coil_c")[0] == 20.0  # cold start at the 20 degC ambient


def _grasp_profile(rate=200.0, diameter=92 * MM, seconds=21.0):
    t = np.arange(int(seconds * rate) + 1) / rate
    return CommandProfile("grasp", "current", rate, 0.5 + 0.9 * np.sin(0.3 * t), gripper_coupled=True,
                          disk_diameter=diameter)


def test_same_seed_same_bytes_different_seed_differs(backend, tmp_path) -> None:
    profile = _grasp_profile()
    a, b, c = (backend.execute(profile, seed=s) for s in (5, 5, 6))
    write_log(a, tmp_path / "a.npz")
    write_log(b, tmp_path / "b.npz")
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    assert a == b
    assert not np.array_equal(a.channel("x_act_m"), c.channel("x_act_m"))
    assert read_log(tmp_path / "a.npz") == a


def test_two_experiments_on_one_rig_read_independent_noise() -> None:
    """One seed is one rig: two profiles share its hardware and physics but not their noise samples.

    Before the run key, every experiment on one seed drew the encoder's and the current sensor's
    noise sample for sample alike (a grasp and the Experiment 1 log that calibrated its stage were
    not independent runs).  Two runs whose commands agree over their first n samples (the second
    holds on for longer) have the same true motion there, so their readings differ only by the
    per-run draws: shared draws made them equal at every sample.  With independent draws, the
    encoder's white noise (0.2 um rms, below the 1 um count) moves a reading to another count
    at a share ~2 sigma / (sqrt(pi) q) ~ 0.2 of the samples, and the shunt sensor's noise changes
    every current reading; the bounds (5 %, 50 %) are far from 0 and below those shares.
    """
    t = np.arange(4201) / 200.0
    short = CommandProfile("ramp", "current", 200.0, 0.5 + 0.9 * np.sin(0.3 * t))
    long = dataclasses.replace(short, command=np.concatenate([short.command, np.full(400, short.command[-1])]))
    shunt = TwinBackend(current_sensor="shunt")
    a, b = shunt.execute(short, seed=5), shunt.execute(long, seed=5)
    n = a.n_samples
    np.testing.assert_array_equal(a.ground_truth("true_x_act_m"), b.ground_truth("true_x_act_m")[:n])
    assert np.mean(a.channel("x_act_m") != b.channel("x_act_m")[:n]) > 0.05
    assert np.mean(a.channel("i_vcm_a") != b.channel("i_vcm_a")[:n]) > 0.5


def test_log_contract(backend) -> None:
    log = backend.execute(_grasp_profile(), seed=2)
    for name in ("i_cmd_a", "v_cmd_v", "i_vcm_a", "x_act_m", "load_mass_kg", "true_f_act_n", "true_x_act_m",
                 "true_i_vcm_a", "true_pose", "true_temp_coil_c", "true_f_proximal_n", "true_f_distal_n"):
        assert name in log.channels
    meta = log.metadata
    assert meta["seed"] == 2 and meta["design"]["name"] == "nylon"
    assert set(meta["versions"]) == {"sensgrip", "numpy", "scipy"}
    assert meta["protocol"]["profile"]["rate_hz"] == 200.0
    assert meta["twin"]["current_sensor"] == "perfect"
    assert meta["disk"] == {"diameter_m": 92 * MM}  # the nominal disk: what the lab wrote on it
    truth = log.ground_truth_metadata()
    assert truth["imperfections"] == backend.config.imperfections.to_dict()  # the run's, not a default
    assert abs(truth["disk"]["effective_diameter_m"] - 92 * MM) <= 0.1 * MM  # imperfection (d)
    # perfect source (II.F): the reading is the command; v_cmd = I / 150 mA/V (App. B)
    np.testing.assert_array_equal(log.channel("i_vcm_a"), log.channel("i_cmd_a"))
    np.testing.assert_allclose(log.channel("v_cmd_v"), log.channel("i_cmd_a") / 0.150, rtol=1e-12)
    # the encoder counts 1 um (II.D)
    counts = log.channel("x_act_m") / 1e-6
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    pose = log.ground_truth("true_pose")
    assert set(np.unique(pose)) <= {0.0, 1.0, 2.0} and pose.max() >= 1.0
    with pytest.raises(ProtectedChannelError):
        log.channel("true_pose")


def test_shunt_sensor_measures_the_coil(backend) -> None:
    shunt = TwinBackend.from_config(dataclasses.replace(backend.config, current_sensor="shunt"))
    log = shunt.execute(CommandProfile("test", "current", RATE, _hold([(0.3, 1.0)])), seed=1)
    err = log.channel("i_vcm_a") - log.ground_truth("true_i_vcm_a")
    assert float(np.mean(err)) == pytest.approx(1e-3 + 0.002 * 0.3, abs=1e-4)  # offset + gain error (defaults)
    assert 2e-4 < float(np.std(err)) < 1e-3  # 0.5 mA RMS noise


def test_decoupled_stage_feels_no_gripper(backend) -> None:
    log = backend.execute(CommandProfile("test", "current", RATE, _hold([(0.5, 1.0)])), seed=1)
    assert np.all(log.ground_truth("true_pose") == 0) and np.all(log.ground_truth("true_f_act_n") == 0)


def _bump(rate=200.0):
    """0 -> 1.4 A -> 0 raised cosine over 20 s: one clamp and one release, any geometry."""
    t = np.arange(int(20 * rate) + 1) / rate
    return CommandProfile("bump", "current", rate, 0.7 * (1 - np.cos(2 * np.pi * t / 20.0)), gripper_coupled=True,
                          disk_diameter=92 * MM)


def _clamp_release(log):
    x = log.ground_truth("true_x_slider_m")
    on = log.ground_truth("true_f_proximal_n") > 0
    k_on = int(np.argmax(on))
    k_off = int(len(on) - np.argmax(on[::-1]))  # first sample after the last contact
    return float(x[k_on]), float(x[k_off])


def test_creep_makes_release_earlier_than_clamping() -> None:
    """III.H: the relaxed gripper loses contact at a larger X than it made it.  Without creep the
    two agree to the grid step and the stage lag (20 um); with the default creep the release
    comes at least 0.1 mm earlier (about 0.3 mm on the current geometry)."""
    imp = dataclasses.replace(Imperfections(), disk_diameter_tolerance=0.0)
    on, off = _clamp_release(TwinBackend(imperfections=imp).execute(_bump(), seed=0))
    assert off - on > 0.1 * MM
    on0, off0 = _clamp_release(TwinBackend(imperfections=dataclasses.replace(imp, creep_fraction=0.0))
                               .execute(_bump(), seed=0))
    assert abs(off0 - on0) < 20e-6


def test_finger_asymmetry_spreads_the_proximal_onsets(backend) -> None:
    """Imperfection (b): on the 92 mm reference disk the left finger touches 0.78 mm of slider travel
    after the right one.  Both onsets are read on the 10 um grid: tolerance two grid steps."""
    f = backend.fingers
    load = tabulate_gripper_load(f.right, Disk(92 * MM, stiffness=3e4), left=f.left)
    on = [load.x[int(np.argmax(load.contact_force[:, k, 0] > 0))] for k in (0, 1)]
    assert on[1] - on[0] == pytest.approx(0.78 * MM, abs=20e-6)


def test_gripper_beyond_its_table_is_a_stroke_error(backend) -> None:
    small = tabulate_gripper_load(backend.fingers.right, None, left=backend.fingers.left, x_min=-1 * MM,
                                  x_max=1 * MM, step=50e-6)
    profile = CommandProfile("test", "current", RATE, _hold([(0.0, 0.1), (0.5, 1.0)]), gripper_coupled=True)
    with pytest.raises(StrokeError, match=r"outside the tabulated load"):
        simulate(profile, backend.config, seed=0, fingers=backend.fingers, load=small)


def test_progress_counts_every_sample(backend) -> None:
    seen = []
    profile = CommandProfile("test", "current", RATE, _hold([(0.2, 3.0)]))
    backend.execute(profile, seed=0, progress=seen.append)
    assert sum(seen) == profile.n_samples and len(seen) > 1


@settings(max_examples=6, deadline=None)
@given(t0=st.floats(min_value=-1e4, max_value=1e4, allow_nan=False))
def test_a_time_offset_changes_only_the_time_axis(t0) -> None:
    """Invariant: the plant is time-invariant and the seed streams do not depend on time, so a
    profile started at t0 gives the same channels (bit for bit) on a shifted time axis."""
    command = _hold([(0.1, 0.05), (0.6, 0.15)], rate=200.0)
    base = _SHARED.execute(CommandProfile("test", "current", 200.0, command), seed=11)
    moved = _SHARED.execute(CommandProfile("test", "current", 200.0, command, t0=t0), seed=11)
    for name in base.channels:
        np.testing.assert_array_equal(moved.channels[name], base.channels[name])
    np.testing.assert_allclose(moved.time - t0, base.time, atol=1e-9 * max(1.0, abs(t0)))


_SHARED = TwinBackend()


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"current_sensor": "hall"}, r"TwinConfig: current_sensor must be one of 'perfect', 'shunt', got 'hall'"),
        ({"current_sensor_params": 0.5}, r"make_current_sensor: params of the 'perfect' sensor must be None"),
        ({"ambient_temperature_c": 120.0}, r"TwinConfig: ambient_temperature_c must be a finite number >= -50 and "
                                           r"<= 100 \[degC\], got 120.0"),
        ({"max_omega_h": 0.0}, r"TwinConfig: max_omega_h must be a finite number > 0 and <= 2 \[-\], got 0.0"),
        ({"ambient_temperature_c": True}, r"ambient_temperature_c must be a finite number .* got True"),
    ],
)
def test_twin_config_validation(backend, changes, match) -> None:
    with pytest.raises(InputError, match=match):
        dataclasses.replace(backend.config, **changes)


def test_seed_is_any_non_negative_integer(backend) -> None:
    """np.int64 seeds are seeds (one validation behaviour); negative or float seeds are refused."""
    profile = CommandProfile("test", "current", RATE, _hold([(0.2, 0.1)]))
    assert backend.execute(profile, seed=np.int64(3)) == backend.execute(profile, seed=3)
    with pytest.raises(InputError, match=r"simulate: seed must be an integer >= 0, got -1"):
        backend.execute(profile, seed=-1)
    with pytest.raises(InputError, match=r"simulate: seed must be an integer >= 0, got 1.0"):
        backend.execute(profile, seed=1.0)


#: metadata keys that only the twin can know; none may appear outside the fenced truth entry
_TWIN_ONLY_KEYS = ("effective_diameter_m", "onset_proximal_m", "onset_distal_m", "imperfections",
                   "hinge_stiffness_scale", "left_finger_rotation_rad", "damping_ratio", "stiffness_n_per_m",
                   "mass_kg", "ambient_temperature_c", "load_table", "stage")


def _keys(value) -> set[str]:
    if isinstance(value, dict):
        return set(value) | set().union(*(_keys(v) for v in value.values()))
    if isinstance(value, list):
        return set().union(*(_keys(v) for v in value)) if value else set()
    return set()


def test_what_a_rig_cannot_know_is_only_in_the_fenced_truth(backend, tmp_path) -> None:
    """The rig-visible metadata holds none of the twin-only keys; the truth holds them all, fenced
    (ProtectedChannelError), and survives every log file format."""
    log = backend.execute(_grasp_profile(), seed=2)
    visible = _keys(dict(log.metadata))
    assert not visible & set(_TWIN_ONLY_KEYS), visible & set(_TWIN_ONLY_KEYS)
    truth = log.ground_truth_metadata()
    assert {"effective_diameter_m", "onset_proximal_m", "imperfections", "mass_kg", "damping_ratio"} <= _keys(truth)
    with pytest.raises(ProtectedChannelError, match=r"metadata\['truth'\] is ground truth"):
        log.metadata["truth"]
    for suffix in ("csv", "mat", "npz"):
        write_log(log, tmp_path / f"g.{suffix}")
        back = read_log(tmp_path / f"g.{suffix}")
        assert back.ground_truth_metadata() == truth, suffix
    assert not log.measured().metadata.has_truth
