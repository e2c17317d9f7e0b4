"""Unchecked kernels against the checked device functions, and one validation behaviour.

The twin's loop calls the ``*_unchecked`` kernels; users call the checked functions.  Both must
return the same float for the same input (the checked function only adds validation), the
kernels must hold the physics (hand values, finite differences), and the checked functions must
accept numpy scalars and refuse NaN, bools and bad types the same way everywhere.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensgrip.devices.amplifier import (
    Amplifier,
    AmplifierParams,
    command_for_current,
    current_mode_setpoint,
    current_mode_step,
    current_mode_voltage,
    make_drive_step,
    voltage_mode_output,
)
from sensgrip.devices.current_sensor import ShuntSensorParams, shunt_measurement
from sensgrip.devices.encoder import EncoderParams, measure_position, quantise
from sensgrip.devices.stage import (
    StageParams,
    guide_shortening,
    stage_acceleration,
    stage_net_force_unchecked,
    wire_force,
)
from sensgrip.devices.vcm import (
    VcmParams,
    coil_current_step,
    coil_resistance,
    coil_temperature_step,
    coil_temperature_step_unchecked,
    force_constant,
    force_constant_slope,
    force_constant_slope_unchecked,
    force_constant_unchecked,
    joule_power,
    step_joule_power,
    thermal_decay,
    vcm_force,
)
from sensgrip.errors import InputError

P = VcmParams()
A = AmplifierParams()
S = StageParams(tilt=0.3, hung_mass=0.05)

currents = st.floats(-1.5, 1.5)
positions = st.floats(-7.5e-3, 7.5e-3)


@settings(max_examples=50, deadline=None)
@given(positions)
def test_force_constant_slope_is_the_derivative(x: float) -> None:
    """K_f is quadratic, so the central difference is exact up to rounding: error ~ eps K_f / dx
    = 1e-16 * 5 / 1e-5 = 5e-11 N/(A m) against a slope of ~50 -> rtol 1e-8 (margin 100)."""
    dx = 1e-5
    fd = (force_constant(x + dx, P.kf_a, P.kf_b, P.kf_c) - force_constant(x - dx, P.kf_a, P.kf_b, P.kf_c)) / (2 * dx)
    assert force_constant_slope(x, P.kf_a, P.kf_b) == pytest.approx(fd, rel=1e-8, abs=1e-9)


@settings(max_examples=50, deadline=None)
@given(positions, currents)
def test_checked_functions_return_the_kernels_floats(x: float, i: float) -> None:
    """Same float, exactly: the checked functions add validation, no arithmetic."""
    assert force_constant(x, P.kf_a, P.kf_b, P.kf_c) == force_constant_unchecked(x, P.kf_a, P.kf_b, P.kf_c)
    assert force_constant_slope(x, P.kf_a, P.kf_b) == force_constant_slope_unchecked(x, P.kf_a, P.kf_b)
    assert vcm_force(x, i, P) == force_constant_unchecked(x, P.kf_a, P.kf_b, P.kf_c) * i
    dt = 1e-3
    assert coil_temperature_step(3.0, 2.5, dt, P) == coil_temperature_step_unchecked(
        3.0, 2.5, P.thermal_resistance, thermal_decay(dt, P))


def test_stage_acceleration_is_the_net_force_over_the_mass() -> None:
    """Tilted stage with a hung mass: a = (F_vcm - K (x - x0) - c v - F_load - m_t g sin) / m_t by hand."""
    x, v, f_vcm, f_load = 2e-3, 0.01, 1.5, 0.2
    by_hand = (f_vcm - S.stiffness * x - S.damping * v - f_load
               - (S.mass + 0.05) * S.gravity * math.sin(0.3)) / (S.mass + 0.05)
    assert stage_acceleration(x, v, f_vcm, f_load, S) == pytest.approx(by_hand, rel=1e-14)  # summation order
    net = stage_net_force_unchecked(x, v, f_vcm, f_load, S.stiffness, S.rest_position, S.damping, S.gravity_force)
    assert stage_acceleration(x, v, f_vcm, f_load, S) == net / S.total_mass


def test_step_joule_power_is_the_trapezoidal_mean() -> None:
    """Constant current: the mean is R I^2; a ramp 0 -> 1 A in 10.22 ohm: (0 + 10.22) / 2 = 5.11 W."""
    assert step_joule_power(0.7, 0.7, 10.22) == joule_power(0.7, 10.22)
    assert step_joule_power(0.0, 1.0, 10.22) == pytest.approx(5.11, rel=1e-15)


@settings(max_examples=40, deadline=None)
@given(st.floats(-1.45, 1.45), currents, st.floats(-0.2, 0.2), st.floats(9.0, 15.0))
def test_drive_steps_of_the_registry_equal_the_device_functions(i_set: float, i: float, v: float, r: float) -> None:
    """The bound steps the loop calls return exactly what the checked functions return."""
    dt = 1e-3
    assert make_drive_step("current", A, P, dt)(i_set, i, v, r) == current_mode_step(i_set, i, v, r, dt, A, P)
    u = 8.0 * i_set  # a voltage inside the rail
    assert make_drive_step("voltage", A, P, dt)(u, i, v, r) == (coil_current_step(u, i, v, r, dt, P), u)
    assert Amplifier(A).drive_step("current", P, dt)(i_set, i, v, r) == current_mode_step(i_set, i, v, r, dt, A, P)


def test_drive_step_at_zero_dt_reports_the_loop_voltage() -> None:
    """dt = 0: no current change, the mean voltage is the instantaneous loop voltage."""
    i, u = make_drive_step("current", A, P, 0.0)(0.5, 0.1, 0.02, 10.22)
    assert i == 0.1
    assert u == current_mode_voltage(0.5, 0.1, 0.02, 10.22, A, P)


def test_drive_mode_registry_errors() -> None:
    with pytest.raises(InputError, match=r"make_drive_step: mode must be one of 'current', 'voltage', got 'torque'"):
        make_drive_step("torque", A, P, 1e-3)
    with pytest.raises(InputError, match=r"make_drive_step: dt must be a non-negative finite number \[s\], got -0.001"):
        make_drive_step("current", A, P, -1e-3)


def test_numpy_scalars_are_numbers_everywhere() -> None:
    """np.int64 / np.float64 are accepted like int / float and give the same float."""
    assert force_constant(np.int64(0), P.kf_a, P.kf_b, np.float64(P.kf_c)) == P.kf_c
    assert coil_current_step(np.int64(5), 0.0, np.float64(0.0), 10.22, 1e-3, P) == coil_current_step(
        5.0, 0.0, 0.0, 10.22, 1e-3, P)
    assert coil_resistance(np.int64(50), 10.22, 0.00393) == coil_resistance(50.0, 10.22, 0.00393)
    assert AmplifierParams(gain_ripple_harmonics=np.int64(3)).gain_ripple_harmonics == 3
    assert VcmParams(resistance=np.int64(10)).resistance == 10


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: force_constant(np.array([0.0, np.nan]), P.kf_a, P.kf_b, P.kf_c),
         r"force_constant: x holds nan at sample 1 \(1 non-finite value\(s\) in all\); every value must be finite \[m\]"),
        (lambda: force_constant(0.0, P.kf_a, True, P.kf_c),
         r"force_constant: b must be a finite number \[N/\(A m\)\], got True"),
        (lambda: vcm_force(0.0, "1", P), r"vcm_force: current must hold numbers \[A\], got dtype <U1"),
        (lambda: coil_current_step(float("nan"), 0.0, 0.0, 10.22, 1e-3, P),
         r"coil_current_step: voltage must be a finite number \[V\], got nan"),
        (lambda: coil_temperature_step(0.0, float("inf"), 1e-3, P),
         r"coil_temperature_step: power must be a finite number \[W\], got inf"),
        (lambda: step_joule_power(0.1, 0.2, 0.0), r"step_joule_power: resistance must be a positive finite number"),
        (lambda: current_mode_step(1.0, np.nan, 0.0, 10.22, 1e-3, A, P),
         r"current_mode_step: current must be a finite number \[A\], got nan"),
        (lambda: stage_acceleration(0.0, [0.0, np.inf], 0.0, 0.0, S),
         r"stage_acceleration: v holds inf at sample 1 \(1 non-finite value\(s\) in all\); every value must be finite \[m/s\]"),
    ],
)
def test_checked_functions_refuse_bad_numbers(call, match) -> None:
    with pytest.raises(InputError, match=match):
        call()


@pytest.mark.parametrize(
    "call",
    [
        lambda x: current_mode_setpoint(x, A),
        lambda x: command_for_current(0.1 * x, A),
        lambda x: voltage_mode_output(x, A),
        lambda x: coil_resistance(x, 10.22, 0.00393),
        lambda x: joule_power(x, 10.22),
        lambda x: vcm_force(1e-3 * x, x, P),
        lambda x: stage_acceleration(1e-3 * x, 0.0, x, 0.0, S),
        lambda x: wire_force(1e-6 * x, 0.0, S),
        lambda x: guide_shortening(1e-3 * x, S),
        lambda x: quantise(1e-6 * x + 0.3e-6, 1e-6),
        lambda x: measure_position(1e-3 * x, x, EncoderParams.ideal()),
        lambda x: shunt_measurement(x, ShuntSensorParams(noise_rms=0.0)),
    ],
)
def test_numpy_and_python_scalars_give_the_same_value(call) -> None:
    """np.int64(2), np.float64(2.0), 2 and 2.0 are the same number to every device function."""
    values = [call(v) for v in (2.0, 2, np.int64(2), np.float64(2.0), np.int32(2))]
    assert all(float(v) == float(values[0]) for v in values)
