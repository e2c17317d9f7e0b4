"""VCM AVM 30-15 model (thesis 5.5.2 eqs 4-7, Table 6; 5.5.5 eq 12) against hand calculations."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensgrip.devices.vcm import (
    VcmParams,
    coil_current_derivative,
    coil_current_step,
    coil_resistance,
    coil_temperature_derivative,
    coil_temperature_step,
    force_constant,
    joule_power,
    steady_state_temperature_rise,
    steady_state_temperature_rise_at_current,
    steady_state_temperature_rise_at_voltage,
    thermal_time_constant,
    vcm_force,
)
from sensgrip.errors import InputError

P = VcmParams()


def test_defaults_are_table_6_in_si() -> None:
    """Table 6 values in mH, g and mm, converted once: L = 2.63 mH, moving mass 36 g, Xmax 15 mm."""
    assert P.inductance == pytest.approx(2.63e-3, rel=1e-15)  # exact up to float rounding
    assert P.moving_mass == pytest.approx(0.036, rel=1e-15)
    assert P.stroke == pytest.approx(0.015, rel=1e-15)


def test_force_constant_fit_converted_to_si() -> None:
    """eq 12 fit: a = 0.0017 N/(A mm^2) = 1700 N/(A m^2), b = -0.0484 N/(A mm) = -48.4 N/(A m)."""
    assert P.kf_a == pytest.approx(1700.0, rel=1e-12)  # float rounding of 0.0017 / 1e-6
    assert P.kf_b == pytest.approx(-48.4, rel=1e-12)


def test_force_constant_at_zero_equals_c() -> None:
    assert force_constant(0.0, P.kf_a, P.kf_b, P.kf_c) == P.kf_c  # exact: only c survives


def test_force_constant_matches_the_mm_form_of_eq_12() -> None:
    """At X = 5 mm: 0.0017*25 - 0.0484*5 + 4.9598 = 4.7603 N/A (hand calculation in mm)."""
    kf_si = force_constant(5e-3, P.kf_a, P.kf_b, P.kf_c)
    assert kf_si == pytest.approx(4.7603, rel=1e-12)  # float rounding only


def test_force_constant_is_vectorised() -> None:
    x = np.array([0.0, 5e-3, -5e-3])
    expected = np.array([4.9598, 4.7603, 0.0017 * 25 + 0.0484 * 5 + 4.9598])
    np.testing.assert_allclose(force_constant(x, P.kf_a, P.kf_b, P.kf_c), expected, rtol=1e-12)


def test_vcm_force_eq_4() -> None:
    """F = K_f(X) I: 4.7603 N/A * 0.8 A = 3.80824 N at X = 5 mm."""
    assert vcm_force(5e-3, 0.8, P) == pytest.approx(4.7603 * 0.8, rel=1e-12)
    np.testing.assert_allclose(vcm_force(np.zeros(3), [0.0, 1.0, -1.0], P), [0.0, 4.9598, -4.9598], rtol=1e-15)


def test_coil_resistance_eq_6() -> None:
    """R = 10.22 (1 + 0.00393 * 50) = 12.22823 ohm."""
    assert coil_resistance(50.0, P.resistance, P.temperature_coefficient) == pytest.approx(12.22823, rel=1e-12)
    np.testing.assert_allclose(coil_resistance(np.array([0.0, 50.0]), 10.22, 0.00393), [10.22, 12.22823],
                               rtol=1e-12)


@pytest.mark.parametrize(
    ("delta_t", "r0", "alpha", "match"),
    [
        (0.0, -1.0, 0.00393, r"r0 must be a positive finite number \[ohm\], got -1.0"),
        (0.0, 10.22, -0.1, r"alpha must be a non-negative finite number \[1/K\], got -0.1"),
        (-300.0, 10.22, 0.00393, r"delta_t must be above -1/alpha = .* K, got -300.0"),
        (np.array([0.0, -300.0]), 10.22, 0.00393, r"delta_t must be above -1/alpha .* minimum -300.0"),
    ],
)
def test_coil_resistance_errors(delta_t, r0, alpha, match) -> None:
    with pytest.raises(InputError, match=match):
        coil_resistance(delta_t, r0, alpha)


def test_joule_power() -> None:
    assert joule_power(1.0, 10.22) == 10.22
    np.testing.assert_allclose(joule_power(np.array([0.5, -0.5]), 10.22), [2.555, 2.555], rtol=1e-15)


def test_coil_current_derivative_eq_5() -> None:
    """dI/dt = (10 - 10.22*0.5 - 7.35*0.1) / 2.63e-3 = 4.155 / 2.63e-3 = 1579.8479 A/s."""
    rate = coil_current_derivative(10.0, 0.5, 0.1, 10.22, P)
    assert rate == pytest.approx(4.155 / 2.63e-3, rel=1e-12)
    np.testing.assert_allclose(coil_current_derivative([10.0, 0.0], [0.5, 0.0], [0.1, 0.0], 10.22, P),
                               [4.155 / 2.63e-3, 0.0], rtol=1e-12)


def test_steady_state_current_of_a_10_7_v_step() -> None:
    """Thesis 5.5.2 simulation: a 10.7 V step settles to E/R = 10.7/10.22 = 1.04697 A (quoted 1.04 A).

    One long exact step (100 electrical time constants) with the coil at rest and cold.
    """
    i_end = coil_current_step(10.7, 0.0, 0.0, P.resistance, 100 * P.electrical_time_constant, P)
    assert i_end == pytest.approx(10.7 / 10.22, rel=1e-12)  # exp(-100) ~ 4e-44: exact to rounding
    assert 10.7 / 10.22 == pytest.approx(1.04, abs=0.01)  # the thesis truncates to 1.04 A
    assert coil_current_derivative(10.7, 10.7 / 10.22, 0.0, P.resistance, P) == pytest.approx(0.0, abs=1e-9)


def test_coil_current_step_after_one_time_constant() -> None:
    """After tau = L/R the step response reaches (1 - 1/e) of E/R; back-EMF lowers the target."""
    tau = P.inductance / P.resistance
    i_target = (10.7 - 7.35 * 0.2) / 10.22
    assert coil_current_step(10.7, 0.0, 0.2, 10.22, tau, P) == pytest.approx(i_target * (1 - math.exp(-1)), rel=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.floats(-40, 40), st.floats(-2, 2), st.floats(-0.5, 0.5), st.floats(8, 20))
def test_coil_current_step_composes(voltage: float, current: float, velocity: float, resistance: float) -> None:
    """Invariant of an exact solution: two half steps equal one full step."""
    dt = 1e-3
    one = coil_current_step(voltage, current, velocity, resistance, dt, P)
    half = coil_current_step(voltage, current, velocity, resistance, dt / 2, P)
    two = coil_current_step(voltage, half, velocity, resistance, dt / 2, P)
    assert two == pytest.approx(one, rel=1e-9, abs=1e-12)  # float rounding of two exp() calls


def test_coil_current_step_rejects_negative_dt() -> None:
    with pytest.raises(InputError, match=r"coil_current_step: dt must be a non-negative finite number \[s\], "
                                         r"got -0.001"):
        coil_current_step(1.0, 0.0, 0.0, 10.22, -1e-3, P)
    with pytest.raises(InputError, match=r"coil_current_step: resistance must be a positive finite number \[ohm\], "
                                         r"got 0.0"):
        coil_current_step(1.0, 0.0, 0.0, 0.0, 1e-3, P)


def test_thermal_time_constant() -> None:
    """R_T C_T = 18.52 K/W * 24 J/K = 444.48 s."""
    assert thermal_time_constant(P) == pytest.approx(444.48, rel=1e-15)


def test_coil_temperature_derivative_eq_7() -> None:
    """d(dT)/dt = (P - dT/R_T)/C_T = (10.22 - 20/18.52)/24 = 0.380832 K/s."""
    assert coil_temperature_derivative(20.0, 10.22, P) == pytest.approx((10.22 - 20 / 18.52) / 24, rel=1e-12)
    # at the steady state dT = P R_T the derivative vanishes
    assert coil_temperature_derivative(10.22 * 18.52, 10.22, P) == pytest.approx(0.0, abs=1e-12)


def test_coil_temperature_step_after_one_time_constant() -> None:
    """Constant 5 W from cold: after 444.48 s the rise is (1 - 1/e) * 5 * 18.52 = 58.535 K."""
    rise = coil_temperature_step(0.0, 5.0, 444.48, P)
    assert rise == pytest.approx(5.0 * 18.52 * (1 - math.exp(-1)), rel=1e-12)
    assert steady_state_temperature_rise(5.0, P) == pytest.approx(92.6, rel=1e-12)


def test_steady_state_at_10_7_v() -> None:
    """Voltage drive self-limits: dT solves dT = R_T E^2 / (R0 (1 + alpha dT)) -> 135.41 K, I = 0.683 A."""
    rise = steady_state_temperature_rise_at_voltage(10.7, P)
    r_hot = coil_resistance(rise, P.resistance, P.temperature_coefficient)
    assert rise == pytest.approx(P.thermal_resistance * 10.7**2 / r_hot, rel=1e-12)  # the defining balance
    assert rise == pytest.approx(135.41, abs=0.01)  # hand solution of the quadratic
    assert 10.7 / r_hot == pytest.approx(0.683, abs=1e-3)


def test_steady_state_at_current_and_runaway() -> None:
    """dT = R_T R0 I^2 / (1 - alpha R_T R0 I^2): 0.5 A gives 47.31/(1 - 0.18594) = 58.12 K."""
    g = 18.52 * 10.22 * 0.25
    assert steady_state_temperature_rise_at_current(0.5, P) == pytest.approx(g / (1 - 0.00393 * g), rel=1e-12)
    with pytest.raises(InputError, match=r"below the thermal-runaway current 1\.159 A .* got 1.2"):
        steady_state_temperature_rise_at_current(1.2, P)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"resistance": -1.0}, r"VcmParams: resistance must be a positive finite number \[ohm\], got -1.0"),
        ({"inductance": float("nan")}, r"VcmParams: inductance must be a positive finite number \[H\], got nan"),
        ({"temperature_coefficient": -1e-3}, r"temperature_coefficient must be a non-negative .* got -0.001"),
        ({"kf_a": float("inf")}, r"VcmParams: kf_a must be a finite number \[N/\(A m\^2\)\], got inf"),
        ({"moving_mass": 0.2}, r"moving_mass must not exceed actuator_mass \[kg\], got moving_mass=0.2"),
        ({"kf_c": 0.1}, r"force constant K_f\(X\) .* must stay positive over the stroke"),
        ({"thermal_capacitance": "24"}, r"thermal_capacitance must be a positive finite number \[J/K\], got '24'"),
    ],
)
def test_vcm_params_validation(changes, match) -> None:
    with pytest.raises(InputError, match=match):
        VcmParams(**changes)


def test_vcm_params_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        P.resistance = 1.0  # type: ignore[misc]
