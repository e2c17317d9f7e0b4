"""Current sensors: the thesis's 'perfect source' (II.F) and a shunt sensor (5.4.1 Table 2)."""

from __future__ import annotations

import numpy as np
import pytest

from sensgrip.devices.current_sensor import (
    CURRENT_SENSORS,
    CurrentSensor,
    PerfectCurrentSource,
    ShuntCurrentSensor,
    ShuntSensorParams,
    make_current_sensor,
    shunt_measurement,
)
from sensgrip.errors import InputError

QUIET = ShuntSensorParams(noise_rms=0.0)
LSB = 4.0 / 2**16  # +-2 A over 16 bit = 61.035 uA


def test_perfect_source_returns_the_commanded_current() -> None:
    """II.F: the rig logged the commanded current, whatever the coil carried."""
    sensor = PerfectCurrentSource()
    assert sensor.measure(0.8, 0.79) == 0.8
    np.testing.assert_array_equal(sensor.measure([0.1, 1.4], [0.0, 1.3]), [0.1, 1.4])


def test_shunt_without_noise_hand_calculation() -> None:
    """(1 + 0.002) * 1.0 A + 1 mA = 1.003 A, then rounded to the 61 uA ADC step (error <= LSB/2)."""
    reading = shunt_measurement(1.0, QUIET)
    assert abs(reading - 1.003) <= LSB / 2
    assert reading / LSB == pytest.approx(round(reading / LSB), abs=1e-9)  # a whole number of codes
    assert QUIET.lsb == pytest.approx(LSB, rel=1e-15)


def test_shunt_measures_the_actual_current() -> None:
    sensor = ShuntCurrentSensor(QUIET)
    assert sensor.measure(commanded=1.0, actual=0.5) == shunt_measurement(0.5, QUIET)


def test_shunt_adc_saturates_at_full_scale() -> None:
    """Codes span [-2 A, 2 A - LSB]; a 3 A current reads the top code."""
    np.testing.assert_allclose(shunt_measurement(np.array([3.0, -3.0]), QUIET), [2.0 - LSB, -2.0], rtol=1e-15)


def test_shunt_without_adc_is_the_affine_model() -> None:
    params = ShuntSensorParams(noise_rms=0.0, adc_bits=0)
    assert shunt_measurement(0.5, params) == pytest.approx(1.002 * 0.5 + 0.001, rel=1e-15)


def test_shunt_noise_is_seeded_and_has_the_set_rms() -> None:
    """Same seed -> identical readings.  RMS of 20000 samples: std error 1/sqrt(2n) = 0.5 %; the
    ADC adds LSB^2/12 (0.0003 mA^2, negligible) -> rtol 3 %."""
    params = ShuntSensorParams()
    a = shunt_measurement(np.full(20000, 0.7), params, np.random.default_rng(11))
    b = shunt_measurement(np.full(20000, 0.7), params, np.random.default_rng(11))
    c = shunt_measurement(np.full(20000, 0.7), params, np.random.default_rng(12))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.std(a) == pytest.approx(0.5e-3, rel=0.03)
    assert np.mean(a) == pytest.approx(1.002 * 0.7 + 0.001, abs=3 * 0.5e-3 / np.sqrt(20000) + LSB / 2)
    s1 = shunt_measurement(0.7, params, np.random.default_rng(5))
    s2 = shunt_measurement(0.7, params, np.random.default_rng(5))
    assert s1 == s2


def test_shunt_needs_a_generator_for_noise() -> None:
    with pytest.raises(InputError, match=r"shunt_measurement: rng must be a numpy.random.Generator .* got None"):
        shunt_measurement(1.0, ShuntSensorParams())


@pytest.mark.parametrize("name", sorted(CURRENT_SENSORS))
def test_every_registered_sensor_builds_and_measures(name: str) -> None:
    """Each registry entry builds with its defaults and reads a current of the right size:
    commanded 0.8 A, actual 0.79 A -> within 1 % of one of them (shunt: 0.2 % gain, 1 mA offset, 0.5 mA noise)."""
    sensor = make_current_sensor(name)
    assert isinstance(sensor, CurrentSensor)
    reading = sensor.measure(0.8, 0.79, np.random.default_rng(0))
    assert isinstance(reading, float)
    assert min(abs(reading - 0.8), abs(reading - 0.79)) < 0.01 * 0.8


def test_registry_passes_the_parameters() -> None:
    shunt = make_current_sensor("shunt", QUIET)
    assert isinstance(shunt, ShuntCurrentSensor) and shunt.params is QUIET
    assert shunt.measure(0.0, 0.5) == shunt_measurement(0.5, QUIET)  # the given parameters, not the defaults
    assert make_current_sensor("perfect").measure(0.3, 0.0) == 0.3


def test_registry_errors() -> None:
    with pytest.raises(InputError, match=r"make_current_sensor: name must be one of 'perfect', 'shunt', got 'hall'"):
        make_current_sensor("hall")
    with pytest.raises(InputError, match=r"params of the 'perfect' sensor must be None \(it has no parameters\), "
                                         r"got ShuntSensorParams"):
        make_current_sensor("perfect", QUIET)
    with pytest.raises(InputError, match=r"params of the 'shunt' sensor must be a ShuntSensorParams or None, got 3"):
        make_current_sensor("shunt", 3)


def test_numpy_integers_are_accepted_like_python_ints() -> None:
    """One validation module: np.int64(12) bits is 12 bits, np.float64 currents are currents."""
    assert ShuntSensorParams(adc_bits=np.int64(12)).lsb == ShuntSensorParams(adc_bits=12).lsb
    assert shunt_measurement(np.float64(0.5), QUIET) == shunt_measurement(0.5, QUIET)
    assert shunt_measurement(np.int64(1), QUIET) == shunt_measurement(1.0, QUIET)


def test_shunt_rejects_non_finite_currents() -> None:
    with pytest.raises(InputError, match=r"shunt_measurement: actual holds nan at sample 1 \(1 non-finite value\(s\) in all\); every value must be finite \[A\]"):
        shunt_measurement(np.array([0.1, np.nan]), QUIET)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"noise_rms": -1e-3}, r"ShuntSensorParams: noise_rms must be a non-negative finite number \[A\], got -0.001"),
        ({"adc_bits": 16.0}, r"ShuntSensorParams: adc_bits must be an integer >= 0 and <= 32, got 16.0"),
        ({"adc_bits": True}, r"adc_bits must be an integer >= 0 and <= 32, got True"),
        ({"adc_bits": 33}, r"adc_bits must be an integer >= 0 and <= 32, got 33"),
        ({"gain_error": -1.5}, r"gain_error must be above -1 \[-\], got -1.5"),
        ({"full_scale": 0.0}, r"full_scale must be a positive finite number \[A\], got 0.0"),
        ({"offset": float("nan")}, r"offset must be a finite number \[A\], got nan"),
    ],
)
def test_shunt_params_validation(changes, match) -> None:
    with pytest.raises(InputError, match=match):
        ShuntSensorParams(**changes)
