"""Coil-current measurement: the thesis's 'perfect source' and a shunt sensor (5.4.1, II.F).

Two sensors share one call signature, ``measure(commanded, actual, rng)``:

* :class:`PerfectCurrentSource` (paper II.F): the rig never measured the current; it logged the
  commanded current and assumed the amplifier delivers it exactly ("perfect source").  The
  reading is the commanded set-point, whatever the coil really carries.
* :class:`ShuntCurrentSensor` (5.4.1, Table 2, recommended in 5.7): measures the actual coil
  current with a gain error, an offset, white noise and an ADC.  Table 2 only ranks the shunt
  qualitatively ("offset very low, accuracy < 0.5 %, noise very low"), so the numbers are
  assumed, chosen inside those bounds: offset 1 mA, gain error 0.2 %, noise 0.5 mA RMS,
  16-bit ADC over +-2 A (LSB 61 uA).

Select a sensor by name through :data:`CURRENT_SENSORS` / :func:`make_current_sensor`.
Noise comes only from the ``numpy.random.Generator`` passed in, so seeded runs are reproducible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from sensgrip.errors import InputError
from sensgrip.units import MA
from sensgrip.validation import (
    as_finite,
    require_choice,
    require_finite,
    require_integer,
    require_non_negative,
    require_positive,
    require_rng,
)

__all__ = [
    "CurrentSensor",
    "ShuntSensorParams",
    "PerfectCurrentSource",
    "ShuntCurrentSensor",
    "shunt_measurement",
    "CURRENT_SENSORS",
    "make_current_sensor",
]

FloatOrArray = float | np.ndarray


@runtime_checkable
class CurrentSensor(Protocol):
    """What every current sensor offers."""

    def measure(self, commanded: ArrayLike, actual: ArrayLike,
                rng: np.random.Generator | None = None) -> FloatOrArray:
        """Reading [A] given the commanded set-point [A] and the actual coil current [A]."""
        ...


@dataclass(frozen=True, slots=True)
class ShuntSensorParams:
    """Parameters of a shunt-based current sensor.

    Parameters
    ----------
    offset : float
        Constant zero offset [A].
    gain_error : float
        Relative gain error [-] (reading = (1 + gain_error) I + ...).
    noise_rms : float
        White-noise standard deviation per sample [A].
    adc_bits : int
        ADC resolution [bit]; 0 disables quantisation.
    full_scale : float
        ADC input range +-full_scale [A]; readings saturate at the range ends.
    """

    offset: float = 1.0 * MA  # [A] assumed: Table 2 "offset very low"
    gain_error: float = 0.002  # [-] assumed: 0.2 %, inside Table 2 "accuracy < 0.5 %"
    noise_rms: float = 0.5 * MA  # [A] assumed: Table 2 "noise very low"
    adc_bits: int = 16  # [bit] assumed: typical DAQ ADC
    full_scale: float = 2.0  # [A] assumed: covers the 1.45 A amplifier limit (5.5.5)

    def __post_init__(self) -> None:
        owner = "ShuntSensorParams"
        require_finite(owner, "offset", self.offset, "A")
        require_finite(owner, "gain_error", self.gain_error, "-")
        if not self.gain_error > -1.0:
            raise InputError(f"{owner}: gain_error must be above -1 [-], got {self.gain_error!r}")
        require_non_negative(owner, "noise_rms", self.noise_rms, "A")
        require_integer(owner, "adc_bits", self.adc_bits, low=0, high=32)
        require_positive(owner, "full_scale", self.full_scale, "A")

    @property
    def lsb(self) -> float:
        """ADC step ``2 full_scale / 2^bits`` [A] (0 when quantisation is off)."""
        return 2.0 * self.full_scale / 2**self.adc_bits if self.adc_bits else 0.0


def shunt_measurement(actual: ArrayLike, params: ShuntSensorParams,
                      rng: np.random.Generator | None = None) -> FloatOrArray:
    """Reading of a shunt sensor: ``Q((1 + gain_error) I + offset + noise)`` [A].

    ``Q`` rounds to the ADC step and saturates to ``[-full_scale, full_scale - lsb]`` (a
    two's-complement ADC's codes); the noise is ``N(0, noise_rms^2)`` from ``rng``.

    Parameters
    ----------
    actual : float or array
        Actual coil current [A].
    params : ShuntSensorParams
        Sensor parameters.
    rng : numpy.random.Generator or None
        Seeded generator; required when ``noise_rms > 0``.

    Returns
    -------
    float or array
        Measured current [A].
    """
    reading = as_finite("shunt_measurement", "actual", actual, "A")
    scalar = isinstance(reading, float)
    reading = (1.0 + params.gain_error) * reading + params.offset
    if params.noise_rms > 0.0:
        require_rng("shunt_measurement", rng)
        if scalar:
            reading += params.noise_rms * float(rng.standard_normal())
        else:
            reading = reading + rng.normal(0.0, params.noise_rms, size=np.shape(reading))
    lsb = params.lsb
    if lsb > 0.0:
        lo, hi = -params.full_scale, params.full_scale - lsb
        if scalar:
            q = lsb * math.floor(reading / lsb + 0.5)
            return lo if q < lo else (hi if q > hi else q)
        return np.clip(lsb * np.floor(reading / lsb + 0.5), lo, hi)
    return reading


@dataclass(frozen=True, slots=True)
class PerfectCurrentSource:
    """The thesis's assumption (II.F): the reading is the commanded current, without error."""

    #: parameter-set type :func:`make_current_sensor` accepts (None: the sensor has no parameters)
    params_type: ClassVar[type | None] = None

    def measure(self, commanded: ArrayLike, actual: ArrayLike,
                rng: np.random.Generator | None = None) -> FloatOrArray:
        """Return ``commanded`` [A]; ``actual`` and ``rng`` are ignored.

        Parameters
        ----------
        commanded : float or array
            Current the real-time target asked for [A].
        actual : float or array
            Actual coil current [A] (unused: the perfect source cannot see it).
        rng : numpy.random.Generator or None
            Unused.

        Returns
        -------
        float or array
            The commanded current [A].
        """
        return as_finite("PerfectCurrentSource.measure", "commanded", commanded, "A")


@dataclass(frozen=True, slots=True)
class ShuntCurrentSensor:
    """A shunt sensor in series with the coil (measures the actual current).

    Parameters
    ----------
    params : ShuntSensorParams
        Sensor parameters.
    """

    params: ShuntSensorParams = field(default_factory=ShuntSensorParams)
    #: parameter-set type :func:`make_current_sensor` accepts
    params_type: ClassVar[type | None] = ShuntSensorParams

    def __post_init__(self) -> None:
        if not isinstance(self.params, ShuntSensorParams):
            raise InputError(f"ShuntCurrentSensor: params must be a ShuntSensorParams, got {self.params!r}")

    def measure(self, commanded: ArrayLike, actual: ArrayLike,
                rng: np.random.Generator | None = None) -> FloatOrArray:
        """Reading for the actual coil current [A], see :func:`shunt_measurement` (``commanded`` unused)."""
        return shunt_measurement(actual, self.params, rng)


#: registry of current sensors by name; values are the sensor classes (the twin's ``current_sensor``)
CURRENT_SENSORS: dict[str, type] = {
    "perfect": PerfectCurrentSource,
    "shunt": ShuntCurrentSensor,
}


def make_current_sensor(name: str, params: Any = None) -> CurrentSensor:
    """Build the current sensor registered under ``name`` (see :data:`CURRENT_SENSORS`).

    Parameters
    ----------
    name : str
        Registry key, ``"perfect"`` or ``"shunt"``.
    params : parameter set or None
        The sensor's parameters (its class's ``params_type``, e.g. :class:`ShuntSensorParams`
        for ``"shunt"``); None for its defaults.  A sensor without parameters accepts only None.

    Returns
    -------
    CurrentSensor
        The sensor.

    Raises
    ------
    InputError
        If ``name`` is not registered or ``params`` is not the sensor's parameter type.
    """
    require_choice("make_current_sensor", "name", name, CURRENT_SENSORS)
    cls = CURRENT_SENSORS[name]
    if params is None:
        return cls()
    if cls.params_type is None or not isinstance(params, cls.params_type):
        expected = "None (it has no parameters)" if cls.params_type is None else f"a {cls.params_type.__name__} or None"
        raise InputError(f"make_current_sensor: params of the {name!r} sensor must be {expected}, got {params!r}")
    return cls(params)
