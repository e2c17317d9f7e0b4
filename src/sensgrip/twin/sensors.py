"""The rig's sensors applied to the twin's true signals.

The rig is open loop (the sensors do not feed back into the drive), so the twin integrates the
true signals first and reads them afterwards, vectorised, through the device models:

* slider position: the LM13 encoder, :func:`sensgrip.devices.encoder.measure_position` with a
  per-run repeatability error (:func:`~sensgrip.devices.encoder.draw_encoder_run_state`);
* coil current: the sensor chosen through :data:`sensgrip.devices.current_sensor.CURRENT_SENSORS`
  (its ``measure(commanded, actual, rng)``).

Each sensor draws from its own seeded generator, so a change of one sensor leaves the other's
reading unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sensgrip.devices.current_sensor import CurrentSensor
from sensgrip.devices.encoder import EncoderParams, draw_encoder_run_state, measure_position

__all__ = ["SensorStreams", "read_sensors"]


@dataclass(frozen=True, slots=True)
class SensorStreams:
    """The random generators of the sensors of one run.

    Parameters
    ----------
    encoder_run : numpy.random.Generator
        Encoder repeatability error, drawn once per run.
    encoder_noise : numpy.random.Generator
        Encoder read noise.
    current_noise : numpy.random.Generator
        Current-sensor noise.
    """

    encoder_run: np.random.Generator
    encoder_noise: np.random.Generator
    current_noise: np.random.Generator


def read_sensors(x_true: np.ndarray, i_true: np.ndarray, i_commanded: np.ndarray, encoder: EncoderParams,
                 current_sensor: CurrentSensor, streams: SensorStreams) -> tuple[np.ndarray, np.ndarray]:
    """Encoder and current readings of a run from its true signals.

    Parameters
    ----------
    x_true : array
        True slider position per sample [m].
    i_true : array
        True coil current per sample [A] (drives the encoder's coil-field error).
    i_commanded : array
        Current the drive was asked for per sample [A] (what a 'perfect source' reads).
    encoder : EncoderParams
        Encoder model.
    current_sensor : CurrentSensor
        Current sensor (``measure(commanded, actual, rng)``).
    streams : SensorStreams
        The run's sensor generators.

    Returns
    -------
    x_read, i_read : array
        Encoder reading [m] and current reading [A], fresh float64 arrays.
    """
    run_state = draw_encoder_run_state(encoder, streams.encoder_run)
    x_read = np.array(measure_position(x_true, i_true, encoder, streams.encoder_noise, run_state), dtype=float)
    i_read = np.array(current_sensor.measure(i_commanded, i_true, streams.current_noise), dtype=float)
    return x_read, i_read
