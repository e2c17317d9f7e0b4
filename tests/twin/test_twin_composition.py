"""The twin is a composition of the device models: its loop, pinned sample by sample to the public device functions.

Each test runs :func:`sensgrip.twin.simulate.simulate` with a spy on the loop
(:func:`sensgrip.twin.integrate.integrate`) that keeps its arguments and its full state (the
log has no velocity and no table position), checks that the log's true channels are that
state, and then recomputes every step k -> k+1 from the state at k with the *public, checked*
device functions: the coil current and voltage (``current_mode_step`` / ``coil_current_step``),
the temperature (``coil_temperature_step`` of ``step_joule_power``), the stage
(``stage_acceleration`` of ``vcm_force``, ``force_constant_slope``), the creep and the sensor
readings (``measure_position``, the registry's current sensor).  The runs have one substep
per sample (asserted from the metadata), so a sample step is a loop step.

Tolerances.  The loop calls the same kernels as the device functions, so the coil, temperature,
creep and sensor pins hold to the last bit today; they are compared at 8 ulp (``rtol=2e-15``
with an absolute floor of 8 ulp of the channel's scale) so that a harmless reordering of the
loop's arithmetic passes, while any different formula (a wrong resistance, a missing back-EMF,
Euler instead of the exact step) is off by 1e-6 or more.  The stage is pinned through
``stage_acceleration``, which divides the net force by the mass the loop multiplies back, and
through ``WireLoad.work``, which sums the load's work over the step in another order than the
loop's segment walk: a few ulp of the largest force term each, so the step's momentum balance
is compared to 1e-12 of ``h F_max`` (a 4500-ulp margin; a wrong stiffness or force term, or the
start segment's tangent carried across a kink, moves it by >1e-6).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from typing import Any

import numpy as np
import pytest

from sensgrip.commands import MODES, CommandProfile
from sensgrip.backends.twin import TwinBackend
from sensgrip.devices.amplifier import DRIVE_MODES, Amplifier, current_mode_step
from sensgrip.devices.current_sensor import ShuntSensorParams, make_current_sensor
from sensgrip.devices.encoder import draw_encoder_run_state, measure_position
from sensgrip.devices.stage import stage_acceleration
from sensgrip.devices.vcm import (
    coil_current_step,
    coil_resistance,
    coil_temperature_step,
    force_constant,
    force_constant_slope,
    step_joule_power,
    vcm_force,
)
from sensgrip.twin.imperfections import creep_step, creep_weight
from sensgrip.twin.gripper_load import WireLoad
from sensgrip.twin.integrate import STATE_NAMES
from sensgrip.twin.simulate import run_key, stream
from sensgrip.units import MM

simulate_module = importlib.import_module("sensgrip.twin.simulate")

EPS = np.finfo(float).eps
RTOL = 2e-15  # 8 ulp (module notes)


def _close(loop: np.ndarray, devices: np.ndarray, scale: float) -> None:
    np.testing.assert_allclose(loop, devices, rtol=RTOL, atol=8 * EPS * scale)


def _run_with_spy(backend: TwinBackend, profile: CommandProfile, seed: int) -> tuple[Any, tuple, dict]:
    """The log, the loop's arguments and the loop's full state of one run."""
    seen: dict[str, Any] = {}
    original = simulate_module.integrate

    def spy(*args: Any, **kwargs: Any) -> dict[str, np.ndarray]:
        seen["args"], seen["kwargs"] = args, kwargs  # kwargs: the inherited temperature and creep (0 in run 0)
        seen["state"] = original(*args, **kwargs)
        return seen["state"]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(simulate_module, "integrate", spy)
        log = backend.execute(profile, seed=seed)
    assert log.metadata["twin"]["substeps_per_sample"] == 1  # a sample step is a loop step
    return log, seen["args"], seen["state"]


def _ramp_profile(rate: float = 1000.0) -> CommandProfile:
    """0 -> 1.3 A in 3 s, held 1 s: free closing, then the proximal contacts on 92 mm."""
    t = np.arange(int(4.0 * rate) + 1) / rate
    return CommandProfile("ramp", "current", rate, np.minimum(t / 3.0, 1.0) * 1.3, gripper_coupled=True,
                          disk_diameter=92 * MM)


@pytest.fixture(scope="module", params=["perfect", "shunt"])
def grasp_run(request):
    backend = TwinBackend(current_sensor=request.param,
                          current_sensor_params=ShuntSensorParams() if request.param == "shunt" else None)
    log, args, state = _run_with_spy(backend, _ramp_profile(), seed=4)
    return backend, log, args, state


def test_every_profile_mode_has_a_drive() -> None:
    """The twin takes the drive step of profile.mode from the amplifier's registry."""
    assert set(DRIVE_MODES) == set(MODES)


def test_the_log_holds_the_loop_state(grasp_run) -> None:
    backend, log, _, st = grasp_run
    assert set(st) == set(STATE_NAMES)
    gt = log.ground_truth
    np.testing.assert_array_equal(gt("true_x_act_m"), st["x"])
    np.testing.assert_array_equal(gt("true_i_vcm_a"), st["i"])
    np.testing.assert_array_equal(gt("true_x_slider_m"), st["xg"])
    np.testing.assert_array_equal(gt("true_v_coil_v"), st["u_coil"])
    np.testing.assert_array_equal(gt("true_creep_m"), st["s"])
    np.testing.assert_array_equal(gt("true_temp_coil_c"), backend.config.ambient_temperature_c + st["temp"])
    assert gt("true_pose").max() >= 1.0 and gt("true_f_act_n").max() > 1.0  # in contact: the load table is exercised
    assert st["s"].max() > 0.0  # and the creep


def test_coil_current_and_voltage_are_the_amplifier_step(grasp_run) -> None:
    """i[k+1], u[k+1] = current_mode_step(I_set[k], i[k], v[k], R(T[k]), h) with the run's amplifier."""
    backend, log, args, st = grasp_run
    cfg, seed = backend.config, log.metadata["seed"]
    h = log.metadata["twin"]["substep_s"]
    amplifier = Amplifier.from_rng(stream(seed, "amplifier"), cfg.amplifier)
    i_set = np.asarray(amplifier.setpoint(log.channel("v_cmd_v")))
    np.testing.assert_array_equal(i_set, args[0])  # the loop's drive input is the amplifier's set-point
    vcm = cfg.vcm
    i, v, temp = st["i"], st["v"], st["temp"]
    steps = [current_mode_step(float(i_set[k]), float(i[k]), float(v[k]),
                               coil_resistance(float(temp[k]), vcm.resistance, vcm.temperature_coefficient),
                               h, cfg.amplifier, vcm) for k in range(len(i) - 1)]
    _close(i[1:], np.array([s[0] for s in steps]), scale=1.45)
    _close(st["u_coil"][1:], np.array([s[1] for s in steps]), scale=40.88)


def test_coil_temperature_is_the_thermal_step(grasp_run) -> None:
    """T[k+1] = coil_temperature_step(T[k], step_joule_power(i[k], i[k+1], R(T[k])), h)."""
    backend, log, _, st = grasp_run
    vcm = backend.config.vcm
    h = log.metadata["twin"]["substep_s"]
    i, temp = st["i"], st["temp"]
    expected = []
    for k in range(len(i) - 1):
        r = coil_resistance(float(temp[k]), vcm.resistance, vcm.temperature_coefficient)
        power = step_joule_power(float(i[k]), float(i[k + 1]), r)
        expected.append(coil_temperature_step(float(temp[k]), power, h, vcm))
    assert temp[-1] > 0.01  # the coil warms measurably over the ramp
    _close(temp[1:], np.array(expected), scale=max(float(temp.max()), 1.0))


def _creep_shifts(st: dict, load: Any, imp: Any) -> np.ndarray:
    """The creep shift ``s w`` each step k -> k+1 starts with: ``s[k] w(u[k])`` (w = 1 before the first step)."""
    w = np.array([creep_weight(float(u), load.onset_proximal, load.onset_distal, imp.creep_blocked_fraction)
                  for u in st["u"]])
    w[0] = 1.0  # the run starts with rested hinges (s = 0): the loop's weight is 1 until the first creep step
    return st["s"] * w


def test_stage_step_is_the_trapezoid_of_the_device_forces(grasp_run) -> None:
    """(m + c h/2 + K_o h^2/4) dv = h (F0 + K_f dI/2) - K_o h^2 v/2 - h W / d (module notes of twin.simulate):
    F0 = m stage_acceleration(x, v, vcm_force(x, i), 0), K_o = K - dK_f/dx i[k+1], d = x[k+1] - x[k] =
    h (v + dv/2), and W the exact work of the load through the wire (WireLoad.work) from x[k] to x[k+1]
    less the step's creep shift: the trapezoid of the load's end forces within a segment, its mean
    force over the step (the discrete gradient) across a kink."""
    backend, log, args, st = grasp_run
    stage, load, imp = args[3], args[4], args[5]  # the stage in the experiment's set-up and the run's load table
    vcm = backend.config.vcm
    h = log.metadata["twin"]["substep_s"]
    m = stage.total_mass
    wire = WireLoad(load, stage.wire_stiffness)
    x, v, i = st["x"], st["v"], st["i"]
    shift = _creep_shifts(st, load, imp)
    worst = 0.0
    crossings = 0
    for k in range(len(x) - 1):
        f_vcm = vcm_force(float(x[k]), float(i[k]), vcm)
        f0 = m * stage_acceleration(float(x[k]), float(v[k]), f_vcm, 0.0, stage)
        kf = force_constant(float(x[k]), vcm.kf_a, vcm.kf_b, vcm.kf_c)
        dkf = force_constant_slope(float(x[k]), vcm.kf_a, vcm.kf_b)
        k_o = stage.stiffness - dkf * i[k + 1]
        y0, y1 = float(x[k] - shift[k]), float(x[k + 1] - shift[k])
        mean_load = wire.work(y0, y1) / (y1 - y0) if y1 != y0 else wire.force(y0)
        crossings += wire.segment(y0) != wire.segment(y1)
        dv = v[k + 1] - v[k]
        lhs = (m + 0.5 * stage.damping * h + 0.25 * k_o * h * h) * dv
        rhs = h * (f0 + 0.5 * kf * (i[k + 1] - i[k])) - 0.5 * k_o * h * h * v[k] - h * mean_load
        # the size of the terms (the ramp starts at rest at 0 A, where every force is near 0)
        f_max = (abs(f_vcm) + stage.stiffness * abs(x[k] - stage.rest_position) + abs(mean_load)
                 + abs(stage.gravity_force) + (stage.damping + abs(k_o) * h) * abs(v[k]) + m * abs(dv) / h)
        worst = max(worst, abs(lhs - rhs) / (h * max(f_max, 1e-3)))  # 1 mN floor: at rest at 0 A all are ~1e-16 N
        assert x[k + 1] - x[k] == pytest.approx(h * (v[k] + 0.5 * dv), rel=1e-12, abs=1e-18)
    assert crossings > 100  # the ramp crosses the table's segments (10 um) many times: the kink steps are pinned too
    assert worst < 1e-12


def test_slider_and_creep_follow_the_wire_and_the_creep_law(grasp_run) -> None:
    """x_g = x - F_grip(u) / k_w and u = x_g - s w exactly (no predictor); s[k+1] = creep_step(s[k], x_g[k+1])."""
    backend, log, args, st = grasp_run
    stage, load, imp = args[3], args[4], args[5]
    h = log.metadata["twin"]["substep_s"]
    kw = stage.wire_stiffness
    x, xg, u, s = st["x"], st["xg"], st["u"], st["s"]
    shift = _creep_shifts(st, load, imp)
    decay = math.exp(-h / imp.creep_time_constant)
    for k in range(len(x) - 1):
        f_next = load.locate(float(u[k + 1]))[0]
        assert xg[k + 1] == pytest.approx(x[k + 1] - f_next / kw, rel=RTOL, abs=8 * EPS * 0.01)
        assert s[k + 1] == pytest.approx(creep_step(float(s[k]), float(xg[k + 1]), imp.creep_fraction, decay),
                                         rel=RTOL, abs=8 * EPS * 1e-3)
        assert u[k + 1] == pytest.approx(xg[k + 1] - shift[k], rel=RTOL, abs=8 * EPS * 0.01)


def test_sensor_readings_are_the_device_models_of_the_truth(grasp_run) -> None:
    """x_act_m = measure_position(true x, true i) with the run's streams; i_vcm_a = the registry's sensor."""
    backend, log, _, _ = grasp_run
    cfg, seed, rep, run = backend.config, log.metadata["seed"], 0, run_key(_ramp_profile())
    x_true, i_true = log.ground_truth("true_x_act_m"), log.ground_truth("true_i_vcm_a")
    run_state = draw_encoder_run_state(cfg.encoder, stream(seed, "encoder_run", rep, run))
    x_read = measure_position(x_true, i_true, cfg.encoder, stream(seed, "encoder_noise", rep, run), run_state)
    np.testing.assert_array_equal(log.channel("x_act_m"), x_read)  # quantised to 1 um: equal or a count apart
    sensor = make_current_sensor(cfg.current_sensor, cfg.current_sensor_params)
    i_read = sensor.measure(log.channel("i_cmd_a"), i_true, stream(seed, "current_noise", rep, run))
    _close(log.channel("i_vcm_a"), i_read, scale=1.45)


def test_voltage_mode_is_eq_5_at_the_amplifier_output() -> None:
    """Unloaded voltage step: i[k+1] = coil_current_step(u[k], i[k], v[k], R(T[k]), h) and the
    'perfect' reading is the true current (voltage mode commands no current)."""
    backend = TwinBackend()
    rate = 1000.0
    command = np.r_[np.zeros(50), np.full(1500, 10.7)]
    log, args, st = _run_with_spy(backend, CommandProfile("step", "voltage", rate, command), seed=2)
    vcm = backend.config.vcm
    h = log.metadata["twin"]["substep_s"]
    u_out = np.asarray(Amplifier(backend.config.amplifier).output_voltage(log.channel("v_cmd_v")))
    np.testing.assert_array_equal(u_out, args[0])
    i, v, temp = st["i"], st["v"], st["temp"]
    expected = [coil_current_step(float(u_out[k]), float(i[k]), float(v[k]),
                                  coil_resistance(float(temp[k]), vcm.resistance, vcm.temperature_coefficient), h, vcm)
                for k in range(len(i) - 1)]
    _close(i[1:], np.array(expected), scale=1.45)
    np.testing.assert_array_equal(st["u_coil"][1:], u_out[:-1])
    np.testing.assert_array_equal(log.channel("i_vcm_a"), log.ground_truth("true_i_vcm_a"))
    assert float(np.max(np.abs(v))) > 1e-3  # the stage moves: the back-EMF term is exercised


def test_twin_config_builds_its_sensor_through_the_registry() -> None:
    config = TwinBackend(current_sensor="shunt", current_sensor_params=ShuntSensorParams(noise_rms=0.0)).config
    assert config.sensor == make_current_sensor("shunt", ShuntSensorParams(noise_rms=0.0))
    assert dataclasses.replace(config, current_sensor="perfect", current_sensor_params=None).sensor \
        == make_current_sensor("perfect")
