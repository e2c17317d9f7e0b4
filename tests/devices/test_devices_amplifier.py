"""TA105 linear drive model (thesis Appendix B, 5.5.5) against hand calculations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensgrip.devices.amplifier import (
    Amplifier,
    AmplifierParams,
    GainRipple,
    command_for_current,
    current_mode_gain,
    current_mode_setpoint,
    current_mode_step,
    current_mode_voltage,
    draw_gain_ripple,
    voltage_mode_output,
)
from sensgrip.devices.vcm import VcmParams, coil_current_derivative
from sensgrip.errors import InputError

A = AmplifierParams()
V = VcmParams()


def _euler_reference(i_set: float, current: float, velocity: float, resistance: float, dt: float,
                     params: AmplifierParams, n: int = 20000) -> float:
    """Reference generator: forward Euler of the loop voltage into eq 5 with 20000 sub-steps.

    Euler is O(h): with h = dt/20000 = 5e-8 s and w = 12566 1/s the global error is ~ w h / 2 = 3e-4
    relative, which sets the tolerance of the comparisons below.
    """
    h = dt / n
    i = current
    for _ in range(n):
        u = current_mode_voltage(i_set, i, velocity, resistance, params, V)
        i += h * coil_current_derivative(u, i, velocity, resistance, V)
    return i


def test_nominal_gain_150_ma_per_v() -> None:
    """Above 0.5 V without scatter: I = 0.150 A/V * 2 V = 0.300 A."""
    assert current_mode_setpoint(2.0, A) == pytest.approx(0.300, rel=1e-15)
    np.testing.assert_allclose(current_mode_setpoint(np.array([1.0, -4.0]), A), [0.15, -0.6], rtol=1e-15)


def test_low_gain_region_below_half_a_volt() -> None:
    """Smoothstep (depth tuned to Fig. 13 by benchmarks/twin_figures.py): 148 mA/V at 0 V,
    0.148 + 0.002 * s(0.5) = 0.149 A/V at 0.25 V, 150 mA/V at 0.5 V."""
    assert current_mode_gain(0.0, A) == pytest.approx(0.148, rel=1e-15)
    assert current_mode_gain(0.25, A) == pytest.approx(0.149, rel=1e-15)  # s(0.5) = 0.5
    assert current_mode_gain(0.5, A) == pytest.approx(0.150, rel=1e-15)
    assert current_mode_gain(-0.25, A) == current_mode_gain(0.25, A)  # even in V: I(V) is odd
    np.testing.assert_allclose(current_mode_gain(np.array([0.0, 0.25, 0.5, 3.0]), A),
                               [0.148, 0.149, 0.150, 0.150], rtol=1e-15)


def test_setpoint_saturates_at_1_45_a() -> None:
    """5.5.5: the drive cannot deliver more than 1450 mA; 10 V * 150 mA/V = 1.5 A is cut to 1.45 A."""
    assert current_mode_setpoint(10.0, A) == 1.45
    assert current_mode_setpoint(-10.0, A) == -1.45
    np.testing.assert_array_equal(current_mode_setpoint(np.array([9.9, -9.9]), A), [1.45, -1.45])
    assert current_mode_setpoint(1.45 / 0.15 - 1e-6, A) < 1.45  # just below the knee: not limited


def test_command_for_current_inverts_the_nominal_gain() -> None:
    """The real-time target sends I / 0.150 A/V: 1 A -> 6.667 V; round trip exact above 0.5 V."""
    assert command_for_current(1.0, A) == pytest.approx(1.0 / 0.15, rel=1e-15)
    assert current_mode_setpoint(command_for_current(0.9, A), A) == pytest.approx(0.9, rel=1e-15)
    # below 0.5 V the real gain is lower, so the perfect-source assumption overstates the current
    i_cmd = 0.05
    assert current_mode_setpoint(command_for_current(i_cmd, A), A) < i_cmd
    np.testing.assert_allclose(command_for_current(np.array([0.15, -0.3]), A), [1.0, -2.0], rtol=1e-15)


def test_command_range_errors() -> None:
    with pytest.raises(InputError, match=r"command_for_current: v_cmd must be finite and within "
                                         r"\+-command_limit = \+-10.0 V, got 13.33"):
        command_for_current(2.0, A)
    with pytest.raises(InputError, match=r"current_mode_setpoint: v_cmd must be finite .* got nan"):
        current_mode_setpoint(float("nan"), A)
    with pytest.raises(InputError, match=r"current_mode_setpoint: v_cmd .* got 11.0"):
        current_mode_setpoint(np.array([1.0, -11.0]), A)
    with pytest.raises(InputError, match=r"voltage_mode_output: v_cmd .* got 12.0"):
        voltage_mode_output(12.0, A)


def test_gain_ripple_is_seeded_and_static() -> None:
    """Same seed -> same amplifier; another seed -> another; RMS exactly 2 mA/V by construction.

    The sampled RMS over +-10 V (4001 points, the harmonics are orthogonal there) matches the
    analytic one to the trapezoid error, ~1e-4 relative.
    """
    r1 = draw_gain_ripple(A, np.random.default_rng(7))
    r2 = draw_gain_ripple(A, np.random.default_rng(7))
    r3 = draw_gain_ripple(A, np.random.default_rng(8))
    assert r1 == r2
    assert r1 != r3
    assert r1.periods == pytest.approx((20.0, 10.0, 20.0 / 3, 5.0), rel=1e-15)
    assert r1.rms == pytest.approx(0.002, rel=1e-12)
    v = np.linspace(-10.0, 10.0, 4001)[:-1]  # one whole period of the slowest harmonic
    assert math.sqrt(np.mean(r1.at(v) ** 2)) == pytest.approx(0.002, rel=1e-4)
    assert current_mode_setpoint(3.0, A, r1) == current_mode_setpoint(3.0, A, r2)  # deterministic
    zero = draw_gain_ripple(AmplifierParams(gain_ripple_rms=0.0), np.random.default_rng(7))
    assert zero.rms == 0.0


def test_gain_ripple_hand_calculation_and_fade_in() -> None:
    """Hand-made pattern 2 mA/V sin(2 pi V / 4 V): +2 mA/V at 1 V; no scatter at 0 V (smoothstep fade)."""
    ripple = GainRipple(amplitudes=(0.002,), periods=(4.0,), phases=(0.0,))
    assert ripple.at(1.0) == pytest.approx(0.002, rel=1e-12)
    np.testing.assert_allclose(ripple.at(np.array([1.0, 3.0])), [0.002, -0.002], rtol=1e-12)
    assert current_mode_gain(0.0, A, ripple) == pytest.approx(0.148, rel=1e-15)
    assert current_mode_gain(1.0, A, ripple) == pytest.approx(0.152, rel=1e-12)
    np.testing.assert_allclose(current_mode_gain(np.array([0.0, 1.0]), A, ripple), [0.148, 0.152], rtol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_current_is_monotonic_in_the_command(seed: int) -> None:
    """Invariant: with any drawn scatter the static transfer I(V) never decreases."""
    ripple = draw_gain_ripple(A, np.random.default_rng(seed))
    v = np.linspace(-10.0, 10.0, 2001)
    assert np.all(np.diff(current_mode_setpoint(v, A, ripple)) >= 0.0)


def test_current_loop_follows_first_order_when_unsaturated() -> None:
    """A 0.2 A step needs L w 0.2 = 6.6 V < rail: I(t) = 0.2 (1 - exp(-w t)) with w = 2 pi 2 kHz."""
    w = 2 * math.pi * 2000.0
    i, u_mean = current_mode_step(0.2, 0.0, 0.0, V.resistance, 1e-4, A, V)
    assert i == pytest.approx(0.2 * (1 - math.exp(-w * 1e-4)), rel=1e-12)
    assert current_mode_step(0.2, 0.0, 0.0, V.resistance, 1e-3, A, V)[0] == pytest.approx(0.2, rel=1e-5)


@pytest.mark.parametrize(
    ("params", "args"),
    [
        (AmplifierParams(supply_voltage=14.82), (1.45, 0.0, 0.0, 10.22, 1e-3)),   # rail, then closed loop
        (AmplifierParams(supply_voltage=14.82), (1.45, 0.0, 0.0, 12.0, 1e-3)),    # hot coil: rail all along
        (AmplifierParams(supply_voltage=20.0), (-1.2, 1.0, -0.3, 10.22, 1e-3)),   # negative rail, back-EMF
        (AmplifierParams(), (1.45, -1.45, 0.0, 10.22, 1e-3)),                     # full reversal at 40.88 V
    ],
)
def test_current_mode_step_matches_fine_integration(params: AmplifierParams, args: tuple) -> None:
    """The piecewise-exact step equals a fine Euler integration of the same equations (tol: see reference)."""
    expected = _euler_reference(*args, params=params)
    got, _ = current_mode_step(*args, params, V)
    assert got == pytest.approx(expected, rel=1e-3, abs=1e-6)


def test_voltage_compliance_limits_the_current() -> None:
    """A 14.82 V rail into a 12 ohm (hot) coil settles at 14.82/12 = 1.235 A < 1.45 A set-point."""
    params = AmplifierParams(supply_voltage=14.82)
    i, u = current_mode_step(1.45, 0.0, 0.0, 12.0, 0.1, params, V)
    assert i == pytest.approx(14.82 / 12.0, rel=1e-9)
    assert u == pytest.approx(14.82, rel=1e-15)  # on the rail the whole step


def test_current_mode_voltage_is_limited_to_the_rail() -> None:
    """Loop voltage u = R I + K_b v + L w (I_set - I); a 1.45 A step asks L w 1.45 = 47.9 V > 40.88 V."""
    assert current_mode_voltage(0.5, 0.0, 0.0, 10.22, A, V) == pytest.approx(2.63e-3 * 2 * math.pi * 2000 * 0.5,
                                                                              rel=1e-12)
    assert current_mode_voltage(1.45, 0.0, 0.0, 10.22, A, V) == 40.88  # L w 1.45 = 47.9 V > rail
    assert current_mode_voltage(0.1, 0.1, 0.0, 10.22, A, V) == pytest.approx(1.022, rel=1e-12)  # R I


def test_current_mode_step_errors() -> None:
    with pytest.raises(InputError, match=r"current_mode_step: dt must be a non-negative finite number \[s\], got -1.0"):
        current_mode_step(1.0, 0.0, 0.0, 10.22, -1.0, A, V)
    with pytest.raises(InputError, match=r"current_mode_step: resistance must be a positive finite number \[ohm\], "
                                         r"got -5.0"):
        current_mode_step(1.0, 0.0, 0.0, -5.0, 1e-3, A, V)


def test_voltage_mode() -> None:
    """Assumed 1 V/V: 5 V -> 5 V; with gain 10 V/V the 40.88 V rail limits 5 V -> 40.88 V."""
    assert voltage_mode_output(5.0, A) == 5.0
    assert voltage_mode_output(5.0, AmplifierParams(voltage_gain=10.0)) == 40.88
    np.testing.assert_array_equal(voltage_mode_output(np.array([5.0, -5.0]), AmplifierParams(voltage_gain=10.0)),
                                  [40.88, -40.88])


def test_amplifier_instance_wires_the_ripple() -> None:
    amp1 = Amplifier.from_rng(np.random.default_rng(3))
    amp2 = Amplifier.from_rng(np.random.default_rng(3))
    assert amp1.setpoint(4.0) == amp2.setpoint(4.0) == current_mode_setpoint(4.0, A, amp1.ripple)
    assert Amplifier().setpoint(4.0) == pytest.approx(0.6, rel=1e-15)
    i, _ = amp1.step(1.0, 0.0, 0.0, 10.22, 1e-2, V)
    assert i == pytest.approx(amp1.setpoint(1.0), rel=1e-9)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"current_gain": 0.0}, r"AmplifierParams: current_gain must be a positive finite number \[A/V\], got 0.0"),
        ({"current_limit": -1.45}, r"AmplifierParams: current_limit must be a positive .* \[A\], got -1.45"),
        ({"gain_ripple_rms": -0.002}, r"gain_ripple_rms must be a non-negative finite number \[A/V\], got -0.002"),
        ({"low_gain_voltage": 12.0}, r"low_gain_voltage must be below command_limit=10.0 \[V\], got 12.0"),
        ({"current_bandwidth": float("inf")}, r"current_bandwidth must be a positive finite number \[Hz\], got inf"),
        ({"gain_ripple_harmonics": 0}, r"gain_ripple_harmonics must be an integer >= 1 and <= 64, got 0"),
    ],
)
def test_amplifier_params_validation(changes, match) -> None:
    with pytest.raises(InputError, match=match):
        AmplifierParams(**changes)


def test_ripple_validation() -> None:
    with pytest.raises(InputError, match=r"draw_gain_ripple: rng must be a numpy.random.Generator"):
        draw_gain_ripple(A, 42)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"GainRipple: amplitudes, periods and phases must be non-empty and of "
                                         r"equal length, got 1, 2 and 1"):
        GainRipple(amplitudes=(0.001,), periods=(1.0, 2.0), phases=(0.0,))
    with pytest.raises(InputError, match=r"GainRipple: periods\[0\] must be a positive finite number \[V\], got 0.0"):
        GainRipple(amplitudes=(0.001,), periods=(0.0,), phases=(0.0,))
