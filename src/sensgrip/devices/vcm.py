"""Voice coil motor AVM 30-15: force, electrical and thermal model (thesis 5.5.2, Table 6).

Physics lives in pure functions (SI in and out); :class:`VcmParams` only holds the numbers.

Model
-----
* force, eqs 4 / 19: ``F = K_f(X) I`` with the position-dependent force constant
  ``K_f(X) = a X^2 + b X + c`` fitted in 5.5.5 (eq 12).  :func:`force_constant_unchecked` is the
  only place this polynomial is written (its slope in :func:`force_constant_slope_unchecked`);
  :func:`force_constant`, the calibration estimator and the twin all evaluate it through it.
* electrical, eq 5: ``E = R I + K_b dx/dt + L dI/dt``.
* resistance, eq 6: ``R(dT) = R0 (1 + alpha dT)``.
* thermal, eq 7: ``P = dT / R_T + C_T d(dT)/dt`` with the Joule losses ``P = R(dT) I^2``.

The electrical time constant ``L / R0 = 0.257 ms`` is shorter than the 1 ms step of the
real-time loop, so explicit Euler on eq 5 is unstable at 1 kHz; :func:`coil_current_step` and
:func:`coil_temperature_step` advance eqs 5 and 7 exactly for inputs held constant over a step.

Checked functions and unchecked kernels
---------------------------------------
Each formula is written once, in a ``*_unchecked`` kernel: plain float (or numpy) arithmetic
without validation, fast enough for the twin's integration loop, which calls the kernels
directly with numbers it has validated once per run.  The public functions validate their
arguments (:mod:`sensgrip.validation`) and call the same kernel, so a public function and the
loop return the same float for the same inputs.

References
----------
Thesis "Minimal sensing gripper", ch. 5 (Mechatronic design): 5.5.2 eqs 4-7 and Table 6 (AVM 30-15
data sheet values), 5.5.5 eq 12 (force-constant fit, X in mm), paper eq 19.
IEC 60028 (international standard of resistance for copper): temperature coefficient of annealed
copper 0.00393 1/K at 20 degC (the thesis gives no alpha).

Corrections log
---------------
* The eq 12 fit (X in mm) is converted to SI once, at the definition of the defaults below.
* The fit's ``c = 4.9598 N/A`` differs from the data-sheet ``K_f = 7.35 N/A`` (Table 6) by 33 %.
  The thesis does not explain the gap; candidate causes are that the fit regressed on the
  *commanded* current (5.5.5, Table 8 "Input current") and on an encoder disturbed by the coil's
  field, and that the data-sheet constant is a nominal mid-stroke value.  sensgrip follows the
  rig: :func:`vcm_force` uses the fit, and the data-sheet value is kept in ``kf_datasheet`` for
  reference only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sensgrip.errors import InputError
from sensgrip.units import GRAM, MH, MM
from sensgrip.validation import as_finite, require_finite, require_non_negative, require_positive

__all__ = [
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
    # unchecked kernels (integration loops)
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
]

FloatOrArray = float | np.ndarray

# --- eq 12 fit (5.5.5), converted to SI once ---------------------------------------------------
#: a = 0.0017 N/(A mm^2) -> N/(A m^2)   (thesis 5.5.5 eq 12 / paper eq 19)
KF_A = 0.0017 / MM**2
#: b = -0.0484 N/(A mm) -> N/(A m)      (thesis 5.5.5 eq 12 / paper eq 19)
KF_B = -0.0484 / MM
#: c = 4.9598 N/A                       (thesis 5.5.5 eq 12 / paper eq 19)
KF_C = 4.9598


@dataclass(frozen=True, slots=True)
class VcmParams:
    """Parameters of the AVM 30-15 voice coil motor (moving coil).

    Parameters
    ----------
    resistance : float
        Coil resistance R0 at ambient temperature (dT = 0) [ohm].
    inductance : float
        Coil inductance L [H].
    back_emf_constant : float
        K_b [V/(m/s)].
    temperature_coefficient : float
        Temperature coefficient of resistance alpha of the copper coil [1/K].
    thermal_resistance : float
        Coil-to-ambient thermal resistance R_T [K/W].
    thermal_capacitance : float
        Coil thermal capacitance C_T [J/K].
    max_current : float
        Data-sheet peak current [A].
    max_voltage : float
        Data-sheet maximum voltage [V] (= max_current * resistance).
    kf_a, kf_b, kf_c : float
        Force-constant polynomial ``K_f(X) = kf_a X^2 + kf_b X + kf_c`` with X the coil position
        [m]: kf_a [N/(A m^2)], kf_b [N/(A m)], kf_c [N/A].
    kf_datasheet : float
        Data-sheet force constant [N/A]; documentation only (see the module notes).
    moving_mass : float
        Mass of the moving coil [kg].
    actuator_mass : float
        Total actuator mass, coil + magnet housing [kg].
    stroke : float
        Data-sheet total stroke Xmax [m] (+-7.5 mm about mid-stroke, 5.5.1).
    """

    resistance: float = 10.22  # [ohm] R, Table 6
    inductance: float = 2.63 * MH  # [H] L = 2.63 mH, Table 6
    back_emf_constant: float = 7.35  # [V/(m/s)] K_b, Table 6
    temperature_coefficient: float = 0.00393  # [1/K] copper, IEC 60028 (assumed: thesis gives none)
    thermal_resistance: float = 18.52  # [K/W] R_T, Table 6 (C/W)
    thermal_capacitance: float = 24.0  # [J/K] C_T, Table 6 (J/C)
    max_current: float = 4.0  # [A] Table 6
    max_voltage: float = 40.88  # [V] Table 6
    kf_a: float = KF_A  # [N/(A m^2)] 0.0017 N/(A mm^2), 5.5.5 eq 12
    kf_b: float = KF_B  # [N/(A m)] -0.0484 N/(A mm), 5.5.5 eq 12
    kf_c: float = KF_C  # [N/A] 5.5.5 eq 12 (datasheet says 7.35, see kf_datasheet)
    kf_datasheet: float = 7.35  # [N/A] Table 6 "Force sense (Kf)"; not used by vcm_force
    moving_mass: float = 36.0 * GRAM  # [kg] Table 6 "Mass movable part"
    actuator_mass: float = 95.6 * GRAM  # [kg] Table 6
    stroke: float = 15.0 * MM  # [m] Table 6 Xmax

    def __post_init__(self) -> None:
        owner = "VcmParams"
        for name, unit in (
            ("resistance", "ohm"),
            ("inductance", "H"),
            ("back_emf_constant", "V/(m/s)"),
            ("thermal_resistance", "K/W"),
            ("thermal_capacitance", "J/K"),
            ("max_current", "A"),
            ("max_voltage", "V"),
            ("kf_c", "N/A"),
            ("kf_datasheet", "N/A"),
            ("moving_mass", "kg"),
            ("actuator_mass", "kg"),
            ("stroke", "m"),
        ):
            require_positive(owner, name, getattr(self, name), unit)
        require_non_negative(owner, "temperature_coefficient", self.temperature_coefficient, "1/K")
        require_finite(owner, "kf_a", self.kf_a, "N/(A m^2)")
        require_finite(owner, "kf_b", self.kf_b, "N/(A m)")
        if self.moving_mass > self.actuator_mass:
            raise InputError(
                f"{owner}: moving_mass must not exceed actuator_mass [kg], got moving_mass="
                f"{self.moving_mass!r} > actuator_mass={self.actuator_mass!r}"
            )
        # K_f must stay positive over the stroke, or the force would reverse inside the motor.
        half = 0.5 * self.stroke
        kf_min = min(force_constant_unchecked(x, self.kf_a, self.kf_b, self.kf_c) for x in (-half, 0.0, half))
        vertex = -self.kf_b / (2.0 * self.kf_a) if self.kf_a != 0.0 else None
        if vertex is not None and -half < vertex < half:
            kf_min = min(kf_min, force_constant_unchecked(vertex, self.kf_a, self.kf_b, self.kf_c))
        if kf_min <= 0.0:
            raise InputError(
                f"{owner}: force constant K_f(X) = kf_a X^2 + kf_b X + kf_c must stay positive over the "
                f"stroke +-{half!r} m, got minimum {kf_min!r} N/A (kf_a={self.kf_a!r}, kf_b={self.kf_b!r}, "
                f"kf_c={self.kf_c!r})"
            )

    @property
    def electrical_time_constant(self) -> float:
        """``L / R0`` [s] (0.257 ms for the defaults)."""
        return self.inductance / self.resistance


# --- force --------------------------------------------------------------------------------------


def force_constant_unchecked(x: FloatOrArray, a: float, b: float, c: float) -> FloatOrArray:
    """``K_f(X) = a X^2 + b X + c`` [N/A] without validation (eq 12): the one place it is written.

    ``x`` is a float or a float array [m]; ``a, b, c`` as in :func:`force_constant`.
    """
    return (a * x + b) * x + c


def force_constant_slope_unchecked(x: FloatOrArray, a: float, b: float) -> FloatOrArray:
    """``dK_f/dX = 2 a X + b`` [N/(A m)] without validation (derivative of eq 12)."""
    return 2.0 * a * x + b


def force_constant(x: ArrayLike, a: float, b: float, c: float) -> FloatOrArray:
    """Position-dependent force constant ``K_f(X) = a X^2 + b X + c``, thesis 5.5.5 eq 12 / eq 19.

    The one definition of this polynomial in sensgrip.

    Parameters
    ----------
    x : float or array
        Coil position X relative to the encoder zero of the fit (X0 = 0 in 5.5.5) [m].
    a : float
        Quadratic coefficient [N/(A m^2)].
    b : float
        Linear coefficient [N/(A m)].
    c : float
        Force constant at X = 0 [N/A].

    Returns
    -------
    float or array
        K_f [N/A].
    """
    owner = "force_constant"
    x = as_finite(owner, "x", x, "m")
    return force_constant_unchecked(x, require_finite(owner, "a", a, "N/(A m^2)"),
                                    require_finite(owner, "b", b, "N/(A m)"), require_finite(owner, "c", c, "N/A"))


def force_constant_slope(x: ArrayLike, a: float, b: float) -> FloatOrArray:
    """Gradient of the force constant ``dK_f/dX = 2 a X + b`` (eq 12) [N/(A m)].

    The position stiffness of the motor is ``-dK_f/dX I``; the twin's integrator uses it in the
    tangent stiffness of the stage.

    Parameters
    ----------
    x : float or array
        Coil position [m].
    a, b : float
        Quadratic [N/(A m^2)] and linear [N/(A m)] coefficients of :func:`force_constant`.

    Returns
    -------
    float or array
        dK_f/dX [N/(A m)].
    """
    owner = "force_constant_slope"
    return force_constant_slope_unchecked(as_finite(owner, "x", x, "m"), require_finite(owner, "a", a, "N/(A m^2)"),
                                          require_finite(owner, "b", b, "N/(A m)"))


def vcm_force(x: ArrayLike, current: ArrayLike, params: VcmParams) -> FloatOrArray:
    """Lorentz force of the VCM, eq 4 / eq 19: ``F = K_f(X) I``.

    Parameters
    ----------
    x : float or array
        Coil position [m].
    current : float or array
        Coil current I [A].
    params : VcmParams
        Motor parameters.

    Returns
    -------
    float or array
        Force on the coil along +x [N].
    """
    current = as_finite("vcm_force", "current", current, "A")
    return force_constant(x, params.kf_a, params.kf_b, params.kf_c) * current


# --- electrical ---------------------------------------------------------------------------------


def coil_resistance_unchecked(delta_t: FloatOrArray, r0: float, alpha: float) -> FloatOrArray:
    """``R = R0 (1 + alpha dT)`` [ohm] without validation (eq 6)."""
    return r0 * (1.0 + alpha * delta_t)


def coil_resistance(delta_t: ArrayLike, r0: float, alpha: float) -> FloatOrArray:
    """Coil resistance at a temperature rise, eq 6: ``R = R0 (1 + alpha dT)``.

    Parameters
    ----------
    delta_t : float or array
        Temperature rise of the coil above ambient [K].
    r0 : float
        Resistance at dT = 0 [ohm].
    alpha : float
        Temperature coefficient of resistance [1/K].

    Returns
    -------
    float or array
        Resistance [ohm].

    Raises
    ------
    InputError
        If ``r0`` is not positive, ``alpha`` is negative, or the result is not positive (a
        temperature drop below ``-1/alpha``).
    """
    owner = "coil_resistance"
    r0 = require_positive(owner, "r0", r0, "ohm")
    alpha = require_non_negative(owner, "alpha", alpha, "1/K")
    delta_t = as_finite(owner, "delta_t", delta_t, "K")
    r = coil_resistance_unchecked(delta_t, r0, alpha)
    if isinstance(r, float):
        if not r > 0.0:
            raise InputError(
                f"coil_resistance: delta_t must be above -1/alpha = {-1.0 / alpha!r} K, got {delta_t!r}"
            )
        return r
    if not np.all(r > 0.0):
        raise InputError(
            f"coil_resistance: delta_t must be above -1/alpha = {-1.0 / alpha!r} K everywhere, "
            f"got minimum {float(np.min(delta_t))!r}"
        )
    return r if r.ndim else float(r)


def joule_power(current: ArrayLike, resistance: ArrayLike) -> FloatOrArray:
    """Joule losses in the coil ``P = R I^2`` [W] (the heat input of eq 7).

    Parameters
    ----------
    current : float or array
        Coil current [A].
    resistance : float or array
        Coil resistance R(dT) [ohm].

    Returns
    -------
    float or array
        Dissipated power [W].
    """
    i = as_finite("joule_power", "current", current, "A")
    return as_finite("joule_power", "resistance", resistance, "ohm") * i * i


def step_joule_power_unchecked(current_start: float, current_end: float, resistance: float) -> float:
    """Mean Joule power over a step, ``R (I_0^2 + I_1^2) / 2`` [W], without validation."""
    return resistance * 0.5 * (current_start * current_start + current_end * current_end)


def step_joule_power(current_start: float, current_end: float, resistance: float) -> float:
    """Joule power ``R I^2`` averaged over a step in which I goes from ``I_0`` to ``I_1`` (trapezoidal rule) [W].

    The heat input the twin holds over one step of :func:`coil_temperature_step`; exact for a
    current linear in time up to ``R (I_1 - I_0)^2 / 6``, which the sub-ms steps of the twin keep
    far below the coil's watts.

    Parameters
    ----------
    current_start, current_end : float
        Coil current at the start and the end of the step [A].
    resistance : float
        Coil resistance over the step [ohm].

    Returns
    -------
    float
        Mean dissipated power [W].
    """
    owner = "step_joule_power"
    return step_joule_power_unchecked(require_finite(owner, "current_start", current_start, "A"),
                                      require_finite(owner, "current_end", current_end, "A"),
                                      require_positive(owner, "resistance", resistance, "ohm"))


def coil_current_derivative(voltage: ArrayLike, current: ArrayLike, velocity: ArrayLike,
                            resistance: ArrayLike, params: VcmParams) -> FloatOrArray:
    """Rate of change of the coil current from eq 5: ``dI/dt = (E - R I - K_b v) / L``.

    Parameters
    ----------
    voltage : float or array
        Terminal voltage E [V].
    current : float or array
        Coil current I [A].
    velocity : float or array
        Coil velocity dx/dt [m/s].
    resistance : float or array
        Coil resistance R(dT) [ohm] (see :func:`coil_resistance`).
    params : VcmParams
        Supplies L and K_b.

    Returns
    -------
    float or array
        dI/dt [A/s].
    """
    owner = "coil_current_derivative"
    voltage = as_finite(owner, "voltage", voltage, "V")
    current = as_finite(owner, "current", current, "A")
    velocity = as_finite(owner, "velocity", velocity, "m/s")
    resistance = as_finite(owner, "resistance", resistance, "ohm")
    return (voltage - resistance * current - params.back_emf_constant * velocity) / params.inductance


def coil_current_step_unchecked(voltage: float, current: float, velocity: float, resistance: float, dt: float,
                                back_emf_constant: float, inductance: float) -> float:
    """Exact step of eq 5 with E, v and R held (see :func:`coil_current_step`), without validation [A]."""
    i_inf = (voltage - back_emf_constant * velocity) / resistance
    return i_inf + (current - i_inf) * math.exp(-resistance * dt / inductance)


def coil_current_step(voltage: float, current: float, velocity: float, resistance: float,
                      dt: float, params: VcmParams) -> float:
    """Coil current after ``dt`` of eq 5 with E, v and R held constant (exact solution).

    ``I(dt) = I_inf + (I - I_inf) exp(-R dt / L)`` with ``I_inf = (E - K_b v) / R``.  Stable for
    any ``dt``, unlike explicit Euler, whose limit ``dt < 2 L / R = 0.51 ms`` a 1 kHz loop breaks.

    Parameters
    ----------
    voltage : float
        Terminal voltage E [V].
    current : float
        Coil current at the start of the step [A].
    velocity : float
        Coil velocity [m/s].
    resistance : float
        Coil resistance [ohm].
    dt : float
        Step length [s], >= 0.
    params : VcmParams
        Supplies L and K_b.

    Returns
    -------
    float
        Coil current at the end of the step [A].
    """
    owner = "coil_current_step"
    return coil_current_step_unchecked(
        require_finite(owner, "voltage", voltage, "V"), require_finite(owner, "current", current, "A"),
        require_finite(owner, "velocity", velocity, "m/s"), require_positive(owner, "resistance", resistance, "ohm"),
        require_non_negative(owner, "dt", dt, "s"), params.back_emf_constant, params.inductance)


# --- thermal ------------------------------------------------------------------------------------


def coil_temperature_derivative(delta_t: ArrayLike, power: ArrayLike, params: VcmParams) -> FloatOrArray:
    """Rate of change of the coil temperature rise from eq 7: ``d(dT)/dt = (P - dT/R_T) / C_T``.

    Parameters
    ----------
    delta_t : float or array
        Coil temperature rise above ambient [K].
    power : float or array
        Dissipated power P, normally the Joule losses ``R(dT) I^2`` (:func:`joule_power`) [W].
    params : VcmParams
        Supplies R_T and C_T.

    Returns
    -------
    float or array
        d(dT)/dt [K/s].
    """
    delta_t = as_finite("coil_temperature_derivative", "delta_t", delta_t, "K")
    power = as_finite("coil_temperature_derivative", "power", power, "W")
    return (power - delta_t / params.thermal_resistance) / params.thermal_capacitance


def thermal_decay(dt: float, params: VcmParams) -> float:
    """Decay factor ``exp(-dt / (R_T C_T))`` of eq 7 over a step of ``dt`` [s] (dimensionless)."""
    return math.exp(-dt / (params.thermal_resistance * params.thermal_capacitance))


def coil_temperature_step_unchecked(delta_t: float, power: float, thermal_resistance: float, decay: float) -> float:
    """Exact step of eq 7 with P held, ``decay`` from :func:`thermal_decay`, without validation [K]."""
    target = power * thermal_resistance
    return target + (delta_t - target) * decay


def coil_temperature_step(delta_t: float, power: float, dt: float, params: VcmParams) -> float:
    """Coil temperature rise after ``dt`` of eq 7 with P held constant (exact solution).

    ``dT(dt) = P R_T + (dT - P R_T) exp(-dt / (R_T C_T))``.

    Parameters
    ----------
    delta_t : float
        Temperature rise at the start of the step [K].
    power : float
        Dissipated power over the step [W].
    dt : float
        Step length [s], >= 0.
    params : VcmParams
        Supplies R_T and C_T.

    Returns
    -------
    float
        Temperature rise at the end of the step [K].
    """
    owner = "coil_temperature_step"
    dt = require_non_negative(owner, "dt", dt, "s")
    return coil_temperature_step_unchecked(require_finite(owner, "delta_t", delta_t, "K"),
                                           require_finite(owner, "power", power, "W"),
                                           params.thermal_resistance, thermal_decay(dt, params))


def thermal_time_constant(params: VcmParams) -> float:
    """Thermal time constant of eq 7, ``tau = R_T C_T`` [s] (444.5 s for the defaults)."""
    return params.thermal_resistance * params.thermal_capacitance


def steady_state_temperature_rise(power: ArrayLike, params: VcmParams) -> FloatOrArray:
    """Steady temperature rise for a constant dissipated power, eq 7 with d/dt = 0: ``dT = P R_T`` [K].

    Parameters
    ----------
    power : float or array
        Dissipated power [W].
    params : VcmParams
        Supplies R_T.

    Returns
    -------
    float or array
        Temperature rise [K].
    """
    return as_finite("steady_state_temperature_rise", "power", power, "W") * params.thermal_resistance


def steady_state_temperature_rise_at_voltage(voltage: float, params: VcmParams) -> float:
    """Steady temperature rise of the stalled coil driven at a constant voltage (eqs 5-7).

    ``dT = R_T E^2 / (R0 (1 + alpha dT))`` is the positive root of
    ``alpha dT^2 + dT - R_T E^2 / R0 = 0``; voltage drive is self-limiting because the current
    falls as the coil warms (the thesis's 10.7 V simulation, 5.5.2: 135 K, 0.68 A).

    Parameters
    ----------
    voltage : float
        Constant terminal voltage E, coil at rest [V].
    params : VcmParams
        Motor parameters.

    Returns
    -------
    float
        Temperature rise [K].
    """
    require_finite("steady_state_temperature_rise_at_voltage", "voltage", voltage, "V")
    q = params.thermal_resistance * voltage * voltage / params.resistance
    alpha = params.temperature_coefficient
    if alpha == 0.0:
        return q
    # numerically stable positive root of alpha dT^2 + dT - q = 0
    return 2.0 * q / (1.0 + math.sqrt(1.0 + 4.0 * alpha * q))


def steady_state_temperature_rise_at_current(current: float, params: VcmParams) -> float:
    """Steady temperature rise of the coil driven at a constant current (eqs 6-7).

    ``dT = R_T R0 I^2 / (1 - alpha R_T R0 I^2)``.  Current drive is NOT self-limiting: above
    ``I = 1 / sqrt(alpha R_T R0) = 1.159 A`` (defaults) the linear model has no steady state
    (thermal runaway) and this function raises.

    Parameters
    ----------
    current : float
        Constant coil current [A].
    params : VcmParams
        Motor parameters.

    Returns
    -------
    float
        Temperature rise [K].

    Raises
    ------
    InputError
        If the current is at or above the runaway current.
    """
    require_finite("steady_state_temperature_rise_at_current", "current", current, "A")
    g = params.thermal_resistance * params.resistance * current * current
    denominator = 1.0 - params.temperature_coefficient * g
    if denominator <= 0.0:
        runaway = 1.0 / math.sqrt(params.temperature_coefficient * params.thermal_resistance * params.resistance)
        raise InputError(
            f"steady_state_temperature_rise_at_current: current must be below the thermal-runaway current "
            f"{runaway:.4g} A (no steady state of eqs 6-7 under current drive), got {current!r}"
        )
    return g / denominator
