"""TA105 linear drive: command voltage to coil current or voltage (thesis Appendix B, 5.5.5).

Current mode (the mode the thesis uses)
---------------------------------------
1. Static transfer, :func:`current_mode_setpoint`: ``I_set = g(V) V`` limited to +-1.45 A, with

   * nominal gain ``g = 150 mA/V`` (App. B);
   * a lower gain below 0.5 V input (App. B: "the gain is lower if the input voltage is between 0
     and 0.5 Volt").  Fig. 37 with the actual values is lost, so the shape is assumed: a C1
     smoothstep from ``current_gain_at_zero = 148 mA/V`` at 0 V to 150 mA/V at 0.5 V
     (``g = g0 + (gn - g0) s(|V|/0.5)``, ``s(u) = 3u^2 - 2u^3``).  The depth is tuned by
     benchmarks/twin_figures.py to Fig. 13: the rig reads the *commanded* current ('perfect
     source'), so a gain deficit near 0 V is a force error that eq 21 sees as a drive-stiffness
     bump between X = 0 and ~0.45 mm of the Experiment-2 clamping path.  The former assumed
     135 mA/V (10 %) gave 253 / 142 / 26 N/m trend-removed bands for 0.05 / 0.1 / 0.5 mm on the
     90 mm disk against the thesis's 242 / 95 / 8 N/m; 145 mA/V gives 249 / 98 / 14, 148 mA/V
     245 / 95 / 11 (median of 6 seeds), the same as no deficit at all.  So Fig. 13 allows a
     deficit of at most ~2 mA/V (1.3 %, the size of the scatter above 0.5 V), provided its
     plotted path starts at X = 0; a larger "lower gain" would have to be an offset (which
     cancels in eq 21), not a gain;
   * above 0.5 V the gain scatters by about 2 mA/V (App. B).  This is modelled as a static,
     deterministic pattern drawn once per amplifier (:func:`draw_gain_ripple`): a sum of
     ``gain_ripple_harmonics`` sinusoids in the command voltage, periods ``2 V_lim / k``
     (k = 1..4: 20, 10, 6.7, 5 V), normal amplitudes and uniform phases from the caller's seeded
     generator, scaled so that the RMS over ``+-command_limit`` is exactly ``gain_ripple_rms``;
     it is faded in with the same smoothstep, so it vanishes at 0 V.  A smooth pattern (rather
     than independent values per volt) keeps ``I(V)`` monotonic, as a real linear drive is:
     by Cauchy-Schwarz the scatter is at most ``sqrt(2 n) rms = 5.7 mA/V`` and its slope at
     most ``sqrt(2) rms sqrt(sum_k (2 pi k / 20 V)^2) = 4.9 mA/V^2``, so at 10 V
     ``|dg| + V |dg/dV| <= 55 mA/V`` stays below the 150 mA/V gain and ``dI/dV > 0``;
   * output current limit 1.45 A (5.5.5: "the combination of VCM and amplifier cannot deliver a
     current above 1450 mA").  This is output saturation of the device, not input repair.

2. Dynamics, :func:`current_mode_voltage` / :func:`current_mode_step`: the drive behaves as a
   current loop of first-order bandwidth ``current_bandwidth`` (assumed 2 kHz; the thesis gives
   none).  It applies the voltage that makes the coil follow ``dI/dt = w (I_set - I)`` with
   ``w = 2 pi f_bw``, i.e. ``u = R I + K_b v + L w (I_set - I)`` from eq 5, limited to the rail
   ``+-supply_voltage`` (voltage compliance).  When the rail is hit the coil follows eq 5 at the
   rail voltage, so back-EMF, a hot coil or a fast step reduce the delivered current.

Voltage mode
------------
:func:`voltage_mode_output`: ``u = voltage_gain V`` limited to the rail (gain assumed 1 V/V: the
thesis never used or measured voltage mode).

Note on the 1.45 A limit: 1.45 A x 10.22 ohm = 14.8 V, so the limit the thesis saw may really be
the voltage compliance of a ~15 V supply.  The default keeps the explicit 1.45 A current limit
with the VCM's 40.88 V rating as the rail; set ``supply_voltage=14.82`` to model the alternative.

References
----------
Thesis Appendix B (TA105 linear drive, Fig. 37 lost), 5.5.5 (1450 mA limit), 5.5.2 eq 5, Table 6.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from sensgrip.devices.vcm import VcmParams, coil_current_step_unchecked
from sensgrip.errors import InputError
from sensgrip.validation import (
    require_choice,
    require_finite,
    require_integer,
    require_non_negative,
    require_positive,
    require_rng,
)

__all__ = [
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
    # unchecked kernels (integration loops)
    "current_mode_voltage_unchecked",
    "current_mode_step_unchecked",
    "voltage_mode_step_unchecked",
]

FloatOrArray = float | np.ndarray


@dataclass(frozen=True, slots=True)
class AmplifierParams:
    """Parameters of the TA105 linear drive.

    Parameters
    ----------
    current_gain : float
        Nominal current-mode transconductance above ``low_gain_voltage`` [A/V].
    current_gain_at_zero : float
        Transconductance at 0 V input (the low-gain region) [A/V].
    low_gain_voltage : float
        Input voltage at which the gain reaches ``current_gain`` [V].
    gain_ripple_rms : float
        Standard deviation of the static gain scatter above ``low_gain_voltage`` [A/V].
    gain_ripple_harmonics : int
        Number of sinusoids in the gain-scatter pattern [-].
    current_limit : float
        Largest output current magnitude [A].
    current_bandwidth : float
        First-order bandwidth of the current loop [Hz].
    supply_voltage : float
        Rail: largest output voltage magnitude [V].
    voltage_gain : float
        Voltage-mode gain [V/V].
    command_limit : float
        Largest admissible command-voltage magnitude [V].
    """

    current_gain: float = 0.150  # [A/V] 150 mA/V, App. B
    # [A/V] App. B says only "lower between 0 and 0.5 V"; depth tuned by benchmarks/twin_figures.py to
    # Fig. 13 (was 0.135): 0.1 / 0.5 mm bands 95 / 11 N/m instead of 142 / 26 (thesis 95 / 8), module notes
    current_gain_at_zero: float = 0.148
    low_gain_voltage: float = 0.5  # [V] App. B
    gain_ripple_rms: float = 0.002  # [A/V] 2 mA/V "variance on the gain" above 0.5 V, App. B
    gain_ripple_harmonics: int = 4  # [-] assumed: smooth scatter, shortest period 5 V
    current_limit: float = 1.45  # [A] 5.5.5
    current_bandwidth: float = 2000.0  # [Hz] assumed: typical linear-drive current loop, thesis silent
    supply_voltage: float = 40.88  # [V] assumed: VCM max voltage, Table 6 (thesis gives no supply)
    voltage_gain: float = 1.0  # [V/V] assumed: voltage mode unused in the thesis
    command_limit: float = 10.0  # [V] assumed: +-10 V analog input (NI output range)

    def __post_init__(self) -> None:
        owner = "AmplifierParams"
        for name, unit in (
            ("current_gain", "A/V"),
            ("current_gain_at_zero", "A/V"),
            ("low_gain_voltage", "V"),
            ("current_limit", "A"),
            ("current_bandwidth", "Hz"),
            ("supply_voltage", "V"),
            ("voltage_gain", "V/V"),
            ("command_limit", "V"),
        ):
            require_positive(owner, name, getattr(self, name), unit)
        require_non_negative(owner, "gain_ripple_rms", self.gain_ripple_rms, "A/V")
        require_integer(owner, "gain_ripple_harmonics", self.gain_ripple_harmonics, low=1, high=64)
        if self.low_gain_voltage >= self.command_limit:
            raise InputError(
                f"{owner}: low_gain_voltage must be below command_limit={self.command_limit!r} [V], "
                f"got {self.low_gain_voltage!r}"
            )

    @property
    def current_loop_rate(self) -> float:
        """Angular bandwidth ``w = 2 pi f_bw`` of the current loop [rad/s]."""
        return 2.0 * math.pi * self.current_bandwidth


@dataclass(frozen=True, slots=True)
class GainRipple:
    """A static gain-scatter pattern of one amplifier: ``dg(V) = sum_k a_k sin(2 pi V / P_k + phi_k)``.

    Parameters
    ----------
    amplitudes : tuple of float
        a_k [A/V].
    periods : tuple of float
        P_k [V], positive.
    phases : tuple of float
        phi_k [rad].
    """

    amplitudes: tuple[float, ...]
    periods: tuple[float, ...]
    phases: tuple[float, ...]
    _rates: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = "GainRipple"
        n = len(self.amplitudes)
        if n < 1 or len(self.periods) != n or len(self.phases) != n:
            raise InputError(
                f"{owner}: amplitudes, periods and phases must be non-empty and of equal length, got "
                f"{len(self.amplitudes)}, {len(self.periods)} and {len(self.phases)}"
            )
        for k in range(n):
            require_finite(owner, f"amplitudes[{k}]", self.amplitudes[k], "A/V")
            require_positive(owner, f"periods[{k}]", self.periods[k], "V")
            require_finite(owner, f"phases[{k}]", self.phases[k], "rad")
        object.__setattr__(self, "_rates", tuple(2.0 * math.pi / p for p in self.periods))

    @property
    def rms(self) -> float:
        """RMS of the pattern over any common multiple of its periods [A/V]."""
        return math.sqrt(0.5 * sum(a * a for a in self.amplitudes))

    def at(self, v_cmd: ArrayLike) -> FloatOrArray:
        """Gain deviation at ``v_cmd`` [A/V]."""
        if isinstance(v_cmd, float):
            total = 0.0
            for a, w, phi in zip(self.amplitudes, self._rates, self.phases):
                total += a * math.sin(w * v_cmd + phi)
            return total
        v = np.asarray(v_cmd, dtype=float)
        total_arr = np.zeros(v.shape)
        for a, w, phi in zip(self.amplitudes, self._rates, self.phases):
            total_arr = total_arr + a * np.sin(w * v + phi)
        return total_arr


def draw_gain_ripple(params: AmplifierParams, rng: np.random.Generator) -> GainRipple:
    """Draw the static gain scatter of one amplifier instance (see the module notes).

    Harmonics k = 1..n of the full command range ``2 command_limit``; amplitudes ``N(0, 1)`` and
    phases ``U(0, 2 pi)`` from ``rng``, then scaled to RMS ``gain_ripple_rms`` (the harmonics are
    orthogonal over the range, so the RMS is ``sqrt(sum a_k^2 / 2)``).  The same seed gives the
    same amplifier.

    Parameters
    ----------
    params : AmplifierParams
        Amplifier parameters.
    rng : numpy.random.Generator
        Seeded generator owned by the caller.

    Returns
    -------
    GainRipple
        The pattern (use it for every call of :func:`current_mode_setpoint` of that amplifier).
    """
    require_rng("draw_gain_ripple", rng)
    n = params.gain_ripple_harmonics
    raw = rng.standard_normal(n)
    phases = rng.uniform(0.0, 2.0 * math.pi, size=n)
    norm = math.sqrt(0.5 * float(np.sum(raw * raw)))
    scale = params.gain_ripple_rms / norm if norm > 0.0 else 0.0
    span = 2.0 * params.command_limit
    return GainRipple(amplitudes=tuple(float(a) * scale for a in raw),
                      periods=tuple(span / k for k in range(1, n + 1)),
                      phases=tuple(float(p) for p in phases))


def _check_command(name: str, v_cmd: FloatOrArray, params: AmplifierParams) -> None:
    if isinstance(v_cmd, float):
        ok = abs(v_cmd) <= params.command_limit  # False for NaN
        worst = v_cmd
    else:
        ok = bool(np.all(np.abs(v_cmd) <= params.command_limit))
        worst = float(np.max(np.abs(v_cmd))) if v_cmd.size else 0.0
    if not ok:
        raise InputError(
            f"{name}: v_cmd must be finite and within +-command_limit = +-{params.command_limit!r} V, got {worst!r}"
        )


def current_mode_gain(v_cmd: ArrayLike, params: AmplifierParams, ripple: GainRipple | None = None) -> FloatOrArray:
    """Current-mode transconductance ``g(V) = I / V`` at a command voltage [A/V].

    Parameters
    ----------
    v_cmd : float or array
        Command voltage [V].
    params : AmplifierParams
        Amplifier parameters.
    ripple : GainRipple or None
        Static gain scatter of this amplifier (:func:`draw_gain_ripple`); None for the smooth model.

    Returns
    -------
    float or array
        Gain [A/V].
    """
    g0 = params.current_gain_at_zero
    dg = params.current_gain - g0
    if isinstance(v_cmd, float):
        u = abs(v_cmd) / params.low_gain_voltage
        s = 1.0 if u >= 1.0 else u * u * (3.0 - 2.0 * u)
        g = g0 + dg * s
        if ripple is not None:
            g += s * ripple.at(v_cmd)
        return g
    v = np.asarray(v_cmd, dtype=float)
    u = np.minimum(np.abs(v) / params.low_gain_voltage, 1.0)
    s = u * u * (3.0 - 2.0 * u)
    g = g0 + dg * s
    if ripple is not None:
        g = g + s * ripple.at(v)
    return g


def current_mode_setpoint(v_cmd: ArrayLike, params: AmplifierParams,
                          ripple: GainRipple | None = None) -> FloatOrArray:
    """Current the drive regulates to for a command voltage: ``clip(g(V) V, +-current_limit)`` [A].

    Parameters
    ----------
    v_cmd : float or array
        Command voltage [V], within ``+-command_limit``.
    params : AmplifierParams
        Amplifier parameters.
    ripple : GainRipple or None
        Static gain scatter of this amplifier; None for the smooth model.

    Returns
    -------
    float or array
        Current set-point [A] (the current the coil settles to unless the rail limits it).

    Raises
    ------
    InputError
        If ``v_cmd`` is outside the command range or not finite.
    """
    if not isinstance(v_cmd, float):
        v_cmd = np.asarray(v_cmd, dtype=float)
    _check_command("current_mode_setpoint", v_cmd, params)
    i = current_mode_gain(v_cmd, params, ripple) * v_cmd
    lim = params.current_limit
    if isinstance(i, float):
        return lim if i > lim else (-lim if i < -lim else i)
    return np.clip(i, -lim, lim)


def command_for_current(i_desired: ArrayLike, params: AmplifierParams) -> FloatOrArray:
    """Command voltage the real-time target sends for a desired current: ``V = I / 150 mA/V``.

    The inverse of the *nominal* gain only, as on the rig (the thesis commands current through a
    voltage and assumes the amplifier perfect); the low-gain region and the scatter are not undone.

    Parameters
    ----------
    i_desired : float or array
        Desired coil current [A].
    params : AmplifierParams
        Amplifier parameters.

    Returns
    -------
    float or array
        Command voltage [V].

    Raises
    ------
    InputError
        If the command would leave ``+-command_limit``.
    """
    if not isinstance(i_desired, float):
        i_desired = np.asarray(i_desired, dtype=float)
    v = i_desired / params.current_gain
    _check_command("command_for_current", v, params)
    return v


def current_mode_voltage_unchecked(loop_rate: float, inductance: float, back_emf_constant: float, rail: float,
                                   i_set: float, current: float, velocity: float, resistance: float) -> float:
    """Current-loop output voltage (see :func:`current_mode_voltage`) without validation [V].

    Constants first (``w`` [rad/s], L [H], K_b [V/(m/s)], rail [V]), state last, so that an
    integrator binds the constants once with :func:`functools.partial`.
    """
    u = resistance * current + back_emf_constant * velocity + inductance * loop_rate * (i_set - current)
    return rail if u > rail else (-rail if u < -rail else u)


def current_mode_voltage(i_set: float, current: float, velocity: float, resistance: float,
                         params: AmplifierParams, vcm: VcmParams) -> float:
    """Output voltage of the current loop: ``clip(R I + K_b v + L w (I_set - I), +-supply)`` [V].

    Parameters
    ----------
    i_set : float
        Current set-point [A] (:func:`current_mode_setpoint`).
    current : float
        Coil current [A].
    velocity : float
        Coil velocity [m/s].
    resistance : float
        Coil resistance R(dT) [ohm].
    params : AmplifierParams
        Amplifier parameters.
    vcm : VcmParams
        Supplies L and K_b.

    Returns
    -------
    float
        Terminal voltage applied to the coil [V]; feed it to
        :func:`sensgrip.devices.vcm.coil_current_derivative`.
    """
    owner = "current_mode_voltage"
    return current_mode_voltage_unchecked(
        params.current_loop_rate, vcm.inductance, vcm.back_emf_constant, params.supply_voltage,
        require_finite(owner, "i_set", i_set, "A"), require_finite(owner, "current", current, "A"),
        require_finite(owner, "velocity", velocity, "m/s"), require_positive(owner, "resistance", resistance, "ohm"))


def current_mode_step_unchecked(i_set: float, current: float, velocity: float, resistance: float, dt: float,
                                w: float, ind: float, back_emf_constant: float, rail: float) -> tuple[float, float]:
    """Current-mode step (see :func:`current_mode_step`) without validation: (current [A], mean voltage [V]).

    The drive-kernel signature (:class:`DriveStep`): the command and the coil's state, the step
    ``dt`` [s], then the drive's constants - loop rate ``w`` [rad/s], inductance ``ind`` [H], K_b
    [V/(m/s)], rail [V].
    """
    emf = back_emf_constant * velocity
    slope = resistance - ind * w  # du/dI of the needed voltage u(I) = slope I + emf + L w I_set
    offset = emf + ind * w * i_set
    i = current
    remaining = dt
    flux = 0.0  # integral of the terminal voltage over the step [V s]
    u0 = slope * i + offset
    v_rail = 0.0 if -rail <= u0 <= rail else (rail if u0 > rail else -rail)  # 0.0: closed loop
    for _ in range(4):  # each segment ends at a regime switch; 4 is a generous bound
        if remaining <= 0.0:
            break
        if v_rail == 0.0:
            # closed loop: I -> I_set and u(I) moves monotonically towards u(I_set)
            u_end = slope * i_set + offset
            t_hit = math.inf
            bound = 0.0
            if abs(u_end) > rail and slope != 0.0:
                bound = rail if u_end > rail else -rail
                i_sw = (bound - offset) / slope
                ratio = (i_sw - i_set) / (i - i_set) if i != i_set else 0.0
                if 0.0 < ratio <= 1.0:
                    t_hit = -math.log(ratio) / w
            h = min(remaining, t_hit)
            decay = math.exp(-w * h)
            # u is affine in I and the integral of I over the segment is analytic
            flux += slope * (i_set * h + (i - i_set) * (1.0 - decay) / w) + offset * h
            i = i_set + (i - i_set) * decay
            if h == t_hit:
                v_rail = bound
        else:
            # saturated: eq 5 at the rail voltage, I -> I_inf, until u(I) is back on the rail
            i_inf = (v_rail - emf) / resistance
            rate = resistance / ind
            t_hit = math.inf
            if slope != 0.0:
                i_sw = (v_rail - offset) / slope
                ratio = (i_sw - i_inf) / (i - i_inf) if i != i_inf else 0.0
                if 0.0 < ratio <= 1.0:
                    t_hit = -math.log(ratio) / rate
            h = min(remaining, t_hit)
            flux += v_rail * h
            i = i_inf + (i - i_inf) * math.exp(-rate * h)
            if h == t_hit:
                v_rail = 0.0
        remaining -= h
    mean_voltage = flux / dt if dt > 0.0 else current_mode_voltage_unchecked(w, ind, back_emf_constant, rail, i_set,
                                                                             current, velocity, resistance)
    return i, mean_voltage


def current_mode_step(i_set: float, current: float, velocity: float, resistance: float, dt: float,
                      params: AmplifierParams, vcm: VcmParams) -> tuple[float, float]:
    """Advance the coil current of a current-mode drive by ``dt`` (exact, piecewise-analytic).

    With ``I_set``, v and R held over the step, the coil follows either the closed loop
    ``dI/dt = w (I_set - I)`` or, while the needed voltage exceeds the rail, eq 5 at the rail
    voltage.  Both are linear first-order ODEs; the step is split where the regime switches, so
    the result is exact and stable for any ``dt`` (the 2 kHz loop is far too stiff for explicit
    Euler at 1 kHz).

    Parameters
    ----------
    i_set : float
        Current set-point [A].
    current : float
        Coil current at the start of the step [A].
    velocity : float
        Coil velocity [m/s].
    resistance : float
        Coil resistance R(dT) [ohm].
    dt : float
        Step length [s], >= 0.
    params : AmplifierParams
        Amplifier parameters.
    vcm : VcmParams
        Supplies L and K_b.

    Returns
    -------
    current : float
        Coil current at the end of the step [A].
    voltage : float
        Mean terminal voltage over the step [V] (for logging and power bookkeeping).
    """
    owner = "current_mode_step"
    return current_mode_step_unchecked(
        require_finite(owner, "i_set", i_set, "A"), require_finite(owner, "current", current, "A"),
        require_finite(owner, "velocity", velocity, "m/s"), require_positive(owner, "resistance", resistance, "ohm"),
        require_non_negative(owner, "dt", dt, "s"), params.current_loop_rate, vcm.inductance, vcm.back_emf_constant,
        params.supply_voltage)


def voltage_mode_output(v_cmd: ArrayLike, params: AmplifierParams) -> FloatOrArray:
    """Voltage-mode output ``clip(voltage_gain V, +-supply_voltage)`` [V].

    Parameters
    ----------
    v_cmd : float or array
        Command voltage [V], within ``+-command_limit``.
    params : AmplifierParams
        Amplifier parameters.

    Returns
    -------
    float or array
        Terminal voltage applied to the coil [V].
    """
    if not isinstance(v_cmd, float):
        v_cmd = np.asarray(v_cmd, dtype=float)
    _check_command("voltage_mode_output", v_cmd, params)
    u = params.voltage_gain * v_cmd
    rail = params.supply_voltage
    if isinstance(u, float):
        return rail if u > rail else (-rail if u < -rail else u)
    return np.clip(u, -rail, rail)


def voltage_mode_step_unchecked(voltage: float, current: float, velocity: float, resistance: float, dt: float,
                                w: float, ind: float, back_emf_constant: float, rail: float) -> tuple[float, float]:
    """Voltage-mode step without validation: the coil follows eq 5 at the held output ``voltage``.

    Returns (current after ``dt`` [A], terminal voltage [V]).  Same signature as
    :func:`current_mode_step_unchecked`, so that a loop calls either mode the same way; a voltage
    drive has no current loop (``w`` unused) and its output is already within the rail
    (:func:`voltage_mode_output`; ``rail`` unused).
    """
    return coil_current_step_unchecked(voltage, current, velocity, resistance, dt, back_emf_constant, ind), voltage


@dataclass(frozen=True, slots=True)
class DriveStep:
    """One step of the drive and coil of one mode, its constants bound (see :func:`make_drive_step`).

    ``step(command, current, velocity, resistance) -> (current after the step [A], mean terminal
    voltage [V])``; the command is the current set-point [A] in current mode and the output
    voltage [V] in voltage mode.  An integration loop may instead call ``kernel`` with
    ``(command, current, velocity, resistance, dt, loop_rate, inductance, back_emf_constant,
    rail)`` from locals: the same floats without the cost of this object's call.

    Parameters
    ----------
    kernel : callable
        The mode's unchecked kernel (:func:`current_mode_step_unchecked`, :func:`voltage_mode_step_unchecked`).
    dt : float
        Step length [s].
    loop_rate : float
        Angular bandwidth of the current loop [rad/s].
    inductance : float
        Coil inductance [H].
    back_emf_constant : float
        K_b [V/(m/s)].
    rail : float
        Largest output voltage magnitude [V].
    """

    kernel: Callable[..., tuple[float, float]]
    dt: float
    loop_rate: float
    inductance: float
    back_emf_constant: float
    rail: float

    def __call__(self, command: float, current: float, velocity: float, resistance: float) -> tuple[float, float]:
        return self.kernel(command, current, velocity, resistance, self.dt, self.loop_rate, self.inductance,
                           self.back_emf_constant, self.rail)


#: registry of drive modes: mode -> its unchecked step kernel (current mode: the 2 kHz current
#: loop with the rail, :func:`current_mode_step`; voltage mode: eq 5 at the output voltage)
DRIVE_MODES: dict[str, Callable[..., tuple[float, float]]] = {
    "current": current_mode_step_unchecked,
    "voltage": voltage_mode_step_unchecked,
}


def make_drive_step(mode: str, params: AmplifierParams, vcm: VcmParams, dt: float) -> DriveStep:
    """The unchecked step of one drive mode with its constants bound (for integration loops).

    Parameters
    ----------
    mode : str
        A key of :data:`DRIVE_MODES` (``"current"`` or ``"voltage"``).
    params : AmplifierParams
        Amplifier parameters.
    vcm : VcmParams
        Supplies L and K_b.
    dt : float
        Step length [s], >= 0.

    Returns
    -------
    DriveStep
        ``step(command, current, velocity, resistance) -> (current, mean voltage)``; it does not
        validate its arguments (the resistance must be positive), so it returns the same floats
        as :func:`current_mode_step` / :func:`sensgrip.devices.vcm.coil_current_step` at the cost
        of plain arithmetic.
    """
    require_choice("make_drive_step", "mode", mode, DRIVE_MODES)
    return DriveStep(DRIVE_MODES[mode], require_non_negative("make_drive_step", "dt", dt, "s"),
                     params.current_loop_rate, vcm.inductance, vcm.back_emf_constant, params.supply_voltage)


@dataclass(frozen=True, slots=True)
class Amplifier:
    """One TA105 instance: parameters plus its static gain scatter (thin wiring, no physics).

    Parameters
    ----------
    params : AmplifierParams
        Amplifier parameters.
    ripple : GainRipple or None
        Static gain scatter; None for the smooth nominal amplifier.
    """

    params: AmplifierParams = field(default_factory=AmplifierParams)
    ripple: GainRipple | None = None

    @classmethod
    def from_rng(cls, rng: np.random.Generator, params: AmplifierParams | None = None) -> Amplifier:
        """An amplifier whose gain scatter is drawn once from ``rng``."""
        params = AmplifierParams() if params is None else params
        return cls(params=params, ripple=draw_gain_ripple(params, rng))

    def setpoint(self, v_cmd: ArrayLike) -> FloatOrArray:
        """Current set-point for a command voltage [A], see :func:`current_mode_setpoint`."""
        return current_mode_setpoint(v_cmd, self.params, self.ripple)

    def step(self, v_cmd: float, current: float, velocity: float, resistance: float, dt: float,
             vcm: VcmParams) -> tuple[float, float]:
        """Coil current and mean voltage after ``dt`` in current mode, see :func:`current_mode_step`."""
        return current_mode_step(self.setpoint(v_cmd), current, velocity, resistance, dt, self.params, vcm)

    def output_voltage(self, v_cmd: ArrayLike) -> FloatOrArray:
        """Voltage-mode output for a command voltage [V], see :func:`voltage_mode_output`."""
        return voltage_mode_output(v_cmd, self.params)

    def drive_step(self, mode: str, vcm: VcmParams, dt: float) -> DriveStep:
        """The unchecked step of ``mode`` for an integration loop, see :func:`make_drive_step`.

        The set-point (current mode) or output voltage (voltage mode) it takes is
        :meth:`setpoint` / :meth:`output_voltage` of the command, computed once per run.
        """
        return make_drive_step(mode, self.params, vcm, dt)
