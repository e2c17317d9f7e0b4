"""sensgrip.devices: models of the mechatronic stage's devices (thesis ch. 5, Appendix B).

One module per device, physics in pure functions, parameters in frozen dataclasses whose
defaults cite the thesis.  Each formula is written once, in a ``*_unchecked`` kernel (plain
arithmetic, no validation); the public functions validate and call it, and the twin's
integration loop (:mod:`sensgrip.twin`) calls the kernels directly, so both return the same
floats.  Variants are chosen through registries: :data:`CURRENT_SENSORS` and :data:`DRIVE_MODES`.

* :mod:`~sensgrip.devices.vcm` - AVM 30-15 voice coil motor (force, electrical, thermal);
* :mod:`~sensgrip.devices.amplifier` - TA105 linear drive (current and voltage mode);
* :mod:`~sensgrip.devices.current_sensor` - 'perfect source' and shunt current sensors;
* :mod:`~sensgrip.devices.encoder` - LM13 magnetic encoder reading model;
* :mod:`~sensgrip.devices.stage` - parallel-flexure stage and coupling wire.
"""

from __future__ import annotations

from sensgrip.devices.amplifier import (
    DRIVE_MODES,
    Amplifier,
    AmplifierParams,
    DriveStep,
    GainRipple,
    command_for_current,
    current_mode_gain,
    current_mode_setpoint,
    current_mode_step,
    current_mode_step_unchecked,
    current_mode_voltage,
    current_mode_voltage_unchecked,
    draw_gain_ripple,
    make_drive_step,
    voltage_mode_output,
    voltage_mode_step_unchecked,
)
from sensgrip.devices.current_sensor import (
    CURRENT_SENSORS,
    CurrentSensor,
    PerfectCurrentSource,
    ShuntCurrentSensor,
    ShuntSensorParams,
    make_current_sensor,
    shunt_measurement,
)
from sensgrip.devices.encoder import (
    EncoderParams,
    EncoderRunState,
    draw_encoder_run_state,
    measure_position,
    periodic_error,
    quantise,
)
from sensgrip.devices.stage import (
    BucklingWarning,
    StageParams,
    guide_shortening,
    stage_acceleration,
    stage_eigenfrequency,
    stage_net_force_unchecked,
    stage_rest_position,
    wire_force,
    wire_is_buckled,
)
from sensgrip.devices.vcm import (
    VcmParams,
    coil_current_derivative,
    coil_current_step,
    coil_current_step_unchecked,
    coil_resistance,
    coil_resistance_unchecked,
    coil_temperature_derivative,
    coil_temperature_step,
    coil_temperature_step_unchecked,
    force_constant,
    force_constant_slope,
    force_constant_slope_unchecked,
    force_constant_unchecked,
    joule_power,
    step_joule_power,
    step_joule_power_unchecked,
    steady_state_temperature_rise,
    steady_state_temperature_rise_at_current,
    steady_state_temperature_rise_at_voltage,
    thermal_decay,
    thermal_time_constant,
    vcm_force,
)

__all__ = [
    # vcm
    "VcmParams",
    "force_constant",
    "force_constant_slope",
    "vcm_force",
    "coil_resistance",
    "joule_power",
    "step_joule_power",
    "coil_current_derivative",
    "coil_current_step",
    "coil_temperature_derivative",
    "coil_temperature_step",
    "thermal_decay",
    "force_constant_unchecked",
    "force_constant_slope_unchecked",
    "coil_resistance_unchecked",
    "coil_current_step_unchecked",
    "step_joule_power_unchecked",
    "coil_temperature_step_unchecked",
    "thermal_time_constant",
    "steady_state_temperature_rise",
    "steady_state_temperature_rise_at_voltage",
    "steady_state_temperature_rise_at_current",
    # amplifier
    "AmplifierParams",
    "GainRipple",
    "Amplifier",
    "draw_gain_ripple",
    "current_mode_gain",
    "current_mode_setpoint",
    "command_for_current",
    "current_mode_voltage",
    "current_mode_step",
    "voltage_mode_output",
    "DRIVE_MODES",
    "DriveStep",
    "make_drive_step",
    "current_mode_voltage_unchecked",
    "current_mode_step_unchecked",
    "voltage_mode_step_unchecked",
    # current sensor
    "CurrentSensor",
    "ShuntSensorParams",
    "PerfectCurrentSource",
    "ShuntCurrentSensor",
    "shunt_measurement",
    "CURRENT_SENSORS",
    "make_current_sensor",
    # encoder
    "EncoderParams",
    "EncoderRunState",
    "draw_encoder_run_state",
    "periodic_error",
    "quantise",
    "measure_position",
    # stage
    "BucklingWarning",
    "StageParams",
    "stage_acceleration",
    "stage_net_force_unchecked",
    "stage_eigenfrequency",
    "stage_rest_position",
    "guide_shortening",
    "wire_force",
    "wire_is_buckled",
]
