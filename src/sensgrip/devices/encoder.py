"""LM13 linear magnetic encoder: reading of the slider displacement (paper II.D, thesis 5.5.4-5.5.6).

Reading model, applied in this order by :func:`measure_position`::

    x_r = (1 + run.scale_error) x + run.offset          # run-to-run repeatability (III.A)
        + |I| sum_k A_k sin(2 pi k x / p + phi_k)        # coil field on the encoder (5.5.4, 5.5.6)
        + n,  n ~ N(0, noise_rms^2)                      # white read noise (assumed)
    reading = resolution * round(x_r / resolution)       # 1 um quantisation (II.D)

Choices where the thesis is silent
----------------------------------
* Quantisation rounds to the nearest count (unbiased).  An edge-counting encoder floors
  instead; the two differ by a constant half count (0.5 um), which the zeroing of X absorbs.
  Noise is added before quantisation (it perturbs the analogue sin/cos signals the head
  interpolates).
* Periodic error: 5.5.4 traces the "repetitive fluctuation on the displacement" to the VCM's
  field (moving the encoder away cut the hysteresis loop width from 300 to ~40 um), and 5.5.6 /
  the Discussion still see "a little periodic fluctuation" afterwards.  It is modelled as a sum
  of sinusoids in the *true* position (the disturbance is fixed to the magnetic scale / head
  geometry, so it repeats with position, not time) with amplitudes proportional to ``|I|``
  because the disturbing field is the coil's, which scales with the current (the permanent
  magnet's field is static and only shifts the zero).  The default period 0.5 mm is chosen
  because Fig. 13 (paper III.C) shows the 0.5 mm interval nearly free of fluctuation (8 N/m,
  4 %): the finite difference over an interval of n whole periods cancels a periodic error, so
  every period in the sum should divide 0.5 mm.  The 0.05 mm interval fluctuates 2.5x more than
  the 0.1 mm one (242 vs 95 N/m), which a 0.5 mm sinusoid alone cannot give (its finite
  differences over 0.05 and 0.1 mm are nearly equal relative to the interval) but its 4th
  harmonic (0.125 mm) can.  Default amplitudes: 2.0 um/A on the 2nd and 7.0 um/A on the 4th
  harmonic, tuned by benchmarks/twin_figures.py to Fig. 13: Experiment 2 on the 90 mm disk,
  clamping branch from X = 0 to before the contact (|I| up to 0.55 A), eq 21 on the measured
  channels with the published eq 19 calibration, the twin gripper's own smooth stiffness trend
  removed; median of 12 seeds 242 / 97 / 15 N/m for 0.05 / 0.1 / 0.5 mm against 242 / 95 / 8 N/m
  (with the amplifier's gain scatter off: 242 / 88 / 7; the rest of the 0.5 mm band is that
  scatter, not the encoder).  The earlier first guess (1.0 and 2.2 um/A, fitted on a 0.15-1.3 A
  ramp, with 0.5 um noise and the amplifier's former low-gain default) gave 195 / 148 / 27 N/m
  on the same logs.  At the 1.45 A limit the error is at most 1.45 x 9 = 13 um, the order of
  the "accuracy of 10 um" of 5.6.
* Repeatability (III.A, Fig. 11b): 14 repetitions spread by +-0.018 mm at most, +-0.0079 N
  (= +-0.0128 mm at K = 616 N/m) at 0.4 A.  Modelled as a per-run offset drawn once per run
  (:func:`draw_encoder_run_state`), the same at every current, so it cannot show the thesis's
  rise of the spread at the proximal contact.  Standard deviation 10 um, tuned by
  benchmarks/twin_figures.py to III.A between the two numbers: over 12 seeds the median
  maximum is +-0.0155 mm (thesis +-0.018) and the median spread at 0.4 A +-0.0153 mm, +-0.0097 N
  (thesis +-0.0079 N).  (The former 10.6 um made the *expected* half-range of 14 draws 18 um,
  3.41 sigma / 2, and gave +-0.0170 mm and +-0.0104 N, 32 % above the thesis at 0.4 A.)  A
  per-run scale error is available but off by default (the thesis cannot separate the two).
* White noise 0.2 um RMS (a fifth of a count), tuned by benchmarks/twin_figures.py to Fig. 13
  together with the periodic amplitudes: on the logs above (trend removed, 12 seeds) noise of
  0 / 0.2 / 0.5 um gives 231 / 242 / 260 N/m at 0.05 mm and 93 / 97 / 105 N/m at 0.1 mm; the
  former 0.5 um (half a count) with quantisation alone adds ~45 N/m at 0.05 mm, so with it the
  periodic error could not be large enough for the thesis's 0.05 / 0.1 mm ratio (2.5) without
  overshooting 242 N/m.  At 0.2 um the periodic error sets that ratio (twin 2.5).

Every imperfection switches off by setting its size to zero (:meth:`EncoderParams.ideal`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from sensgrip.errors import InputError
from sensgrip.units import MM, UM
from sensgrip.validation import as_finite, require_finite, require_non_negative, require_positive, require_rng

__all__ = [
    "EncoderParams",
    "EncoderRunState",
    "draw_encoder_run_state",
    "periodic_error",
    "quantise",
    "measure_position",
]

FloatOrArray = float | np.ndarray


@dataclass(frozen=True, slots=True)
class EncoderParams:
    """Parameters of the encoder reading model.

    Parameters
    ----------
    resolution : float
        Count size [m]; 0 disables quantisation.
    noise_rms : float
        White read-noise standard deviation per sample [m].
    periodic_period : float
        Fundamental period p of the coil-field error in position [m].
    periodic_amplitudes : tuple of float
        Amplitude per ampere of coil current of harmonic k = 1, 2, ... of ``periodic_period``
        [m/A]; empty or zeros disables the periodic error.
    periodic_phases : tuple of float
        Phase of each harmonic [rad]; same length as ``periodic_amplitudes``.
    repeat_offset_std : float
        Standard deviation of the per-run offset [m].
    repeat_scale_std : float
        Standard deviation of the per-run relative scale error [-].
    """

    resolution: float = 1.0 * UM  # [m] LM13D0205 resolution, paper II.D
    # [m] tuned by benchmarks/twin_figures.py to Fig. 13 (was 0.5 um): a fifth of a count, module notes
    noise_rms: float = 0.2 * UM
    periodic_period: float = 0.5 * MM  # [m] assumed from Fig. 13 (see module notes)
    # [m/A] per harmonic k = 1..4 of periodic_period (0.5, 0.25, 0.167, 0.125 mm); tuned by
    # benchmarks/twin_figures.py to Fig. 13 (was 1.0 / 2.2 um/A): 242 / 97 / 15 N/m trend-removed
    # bands for 0.05 / 0.1 / 0.5 mm against 242 / 95 / 8 N/m, median of 12 seeds (module notes)
    periodic_amplitudes: tuple[float, ...] = (0.0, 2.0 * UM, 0.0, 7.0 * UM)
    periodic_phases: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)  # [rad] assumed
    # [m] tuned by benchmarks/twin_figures.py to III.A (was 10.6 um): median over 12 seeds +-0.0155 mm
    # at most and +-0.0153 mm (0.0097 N) at 0.4 A, against +-0.018 mm and +-0.0128 mm (0.0079 N)
    repeat_offset_std: float = 10.0 * UM
    repeat_scale_std: float = 0.0  # [-] assumed: off, the thesis cannot separate it from the offset
    _two_pi_k_over_p: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = "EncoderParams"
        require_non_negative(owner, "resolution", self.resolution, "m")
        require_non_negative(owner, "noise_rms", self.noise_rms, "m")
        require_positive(owner, "periodic_period", self.periodic_period, "m")
        require_non_negative(owner, "repeat_offset_std", self.repeat_offset_std, "m")
        require_non_negative(owner, "repeat_scale_std", self.repeat_scale_std, "-")
        if not isinstance(self.periodic_amplitudes, tuple) or not isinstance(self.periodic_phases, tuple):
            raise InputError(
                f"{owner}: periodic_amplitudes and periodic_phases must be tuples, got "
                f"{type(self.periodic_amplitudes).__name__} and {type(self.periodic_phases).__name__}"
            )
        if len(self.periodic_amplitudes) != len(self.periodic_phases):
            raise InputError(
                f"{owner}: periodic_phases must have one phase per amplitude "
                f"({len(self.periodic_amplitudes)}), got {len(self.periodic_phases)} phases"
            )
        for k, (amp, phase) in enumerate(zip(self.periodic_amplitudes, self.periodic_phases, strict=True), 1):
            require_non_negative(owner, f"periodic_amplitudes[harmonic {k}]", amp, "m/A")
            require_finite(owner, f"periodic_phases[harmonic {k}]", phase, "rad")
        object.__setattr__(self, "_two_pi_k_over_p", tuple(
            2.0 * math.pi * k / self.periodic_period for k in range(1, len(self.periodic_amplitudes) + 1)
        ))

    @classmethod
    def ideal(cls, resolution: float = 0.0) -> EncoderParams:
        """An encoder without imperfections (optionally still quantised to ``resolution`` [m])."""
        return cls(resolution=resolution, noise_rms=0.0, periodic_amplitudes=(), periodic_phases=(),
                   repeat_offset_std=0.0, repeat_scale_std=0.0)


@dataclass(frozen=True, slots=True)
class EncoderRunState:
    """Per-run repeatability error, drawn once per run.

    Parameters
    ----------
    offset : float
        Reading offset of the run [m].
    scale_error : float
        Relative scale error of the run [-].
    """

    offset: float = 0.0
    scale_error: float = 0.0

    def __post_init__(self) -> None:
        require_finite("EncoderRunState", "offset", self.offset, "m")
        require_finite("EncoderRunState", "scale_error", self.scale_error, "-")
        if not self.scale_error > -1.0:
            raise InputError(f"EncoderRunState: scale_error must be above -1 [-], got {self.scale_error!r}")


def draw_encoder_run_state(params: EncoderParams, rng: np.random.Generator) -> EncoderRunState:
    """Draw the repeatability error of one run: offset ~ N(0, s_o^2), scale ~ N(0, s_s^2).

    Parameters
    ----------
    params : EncoderParams
        Supplies ``repeat_offset_std`` and ``repeat_scale_std``.
    rng : numpy.random.Generator
        Seeded generator owned by the caller.

    Returns
    -------
    EncoderRunState
        The run's offset [m] and scale error [-].
    """
    require_rng("draw_encoder_run_state", rng)
    offset, scale = rng.standard_normal(2)
    return EncoderRunState(offset=float(offset) * params.repeat_offset_std,
                           scale_error=float(scale) * params.repeat_scale_std)


def periodic_error(x_true: ArrayLike, current: ArrayLike, params: EncoderParams) -> FloatOrArray:
    """Reading error caused by the coil's field: ``|I| sum_k A_k sin(2 pi k x / p + phi_k)`` [m].

    Parameters
    ----------
    x_true : float or array
        True slider position [m].
    current : float or array
        Coil current [A].
    params : EncoderParams
        Supplies period, amplitudes and phases.

    Returns
    -------
    float or array
        Error added to the reading [m].
    """
    amps = params.periodic_amplitudes
    if isinstance(x_true, float) and isinstance(current, float):
        total = 0.0
        for amp, phase, wk in zip(amps, params.periodic_phases, params._two_pi_k_over_p):
            total += amp * math.sin(wk * x_true + phase)
        return abs(current) * total
    x = np.asarray(x_true, dtype=float)
    total = np.zeros(np.broadcast_shapes(x.shape, np.shape(current)))
    for amp, phase, wk in zip(amps, params.periodic_phases, params._two_pi_k_over_p):
        total = total + amp * np.sin(wk * x + phase)
    return np.abs(np.asarray(current, dtype=float)) * total


def quantise(x: ArrayLike, resolution: float) -> FloatOrArray:
    """Round to the nearest multiple of ``resolution`` [m] (halves round up); 0 returns ``x``."""
    if resolution == 0.0:
        return x if isinstance(x, float) else np.asarray(x, dtype=float)
    if isinstance(x, float):
        return resolution * math.floor(x / resolution + 0.5)
    return resolution * np.floor(np.asarray(x, dtype=float) / resolution + 0.5)


def measure_position(x_true: ArrayLike, current: ArrayLike, params: EncoderParams,
                     rng: np.random.Generator | None = None,
                     run_state: EncoderRunState | None = None) -> FloatOrArray:
    """Encoder reading of the slider position (see the module docstring for the model).

    Parameters
    ----------
    x_true : float or array
        True slider position [m].
    current : float or array
        Actual coil current at the sample(s) [A] (drives the periodic error).
    params : EncoderParams
        Encoder parameters.
    rng : numpy.random.Generator or None
        Seeded generator for the white noise; required when ``noise_rms > 0``.
    run_state : EncoderRunState or None
        Repeatability error of this run (:func:`draw_encoder_run_state`); None for none.

    Returns
    -------
    float or array
        Reading [m], a multiple of ``resolution`` when quantisation is on.
    """
    x = as_finite("measure_position", "x_true", x_true, "m")
    current = as_finite("measure_position", "current", current, "A")
    scalar = isinstance(x, float) and isinstance(current, float)
    if not scalar:
        x = np.asarray(x, dtype=float)  # a scalar position with an array of currents broadcasts
    reading = x
    if run_state is not None:
        reading = (1.0 + run_state.scale_error) * reading + run_state.offset
    if params.periodic_amplitudes:
        reading = reading + periodic_error(x, current, params)
    if params.noise_rms > 0.0:
        require_rng("measure_position", rng)
        if scalar:
            reading = reading + params.noise_rms * float(rng.standard_normal())
        else:
            reading = reading + rng.normal(0.0, params.noise_rms, size=np.shape(reading))
    return quantise(reading, params.resolution)
