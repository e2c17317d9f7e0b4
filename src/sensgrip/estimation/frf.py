"""Frequency response of the stage from a chirp log, and a second-order fit (thesis 5.5.5, Fig. 22).

Pure functions on measured channels only (read through :meth:`sensgrip.io.Log.channel`, which
refuses ``true_*`` ground truth):

* :func:`estimate_frf` - the H1 estimator ``H(f) = S_ux(f) / S_uu(f)``: Welch-averaged cross
  spectral density of the input (measured coil current) and the output (encoder reading) over
  the input's auto spectral density (:func:`scipy.signal.csd`, :func:`scipy.signal.welch`,
  Hann window, 50 % overlap).  H1 is unbiased by noise on the output (the encoder's
  quantisation and noise), which is where this rig's noise is.
* :func:`fit_second_order` - least squares of the complex mass-spring-damper response
  ``H(w) = G wn^2 exp(-j w tau) / (wn^2 - w^2 + 2 j zeta wn w)`` (Fig. 21) to the FRF near the
  peak, with a relative-error residual so that the resonance and its flanks weigh alike.  The
  pure delay ``tau`` absorbs the sample-and-hold of the real-time loop (half a sample).  Start
  values: the peak of ``|H|`` and its half-power bandwidth ``zeta = (f2 - f1) / (2 fn)``.

What the data cannot know is refused rather than fitted (:class:`~sensgrip.errors.InputError`):

* a fit band reaching above the Nyquist frequency ``fs / 2``: an FRF holds no frequency there,
  so the "peak" is an alias (a chirp log decimated to 20 Hz used to give 9.69 Hz, exit 0);
* a sampling rate that contradicts the rate the log declares (``metadata["protocol"]["rate_hz"]``,
  what the rig was told to sample at) by more than :data:`RATE_RTOL`: a time axis in the wrong
  unit (kiloseconds gave 9542 Hz), and a chirp whose declared top frequency ``f_stop_hz`` lies
  above the Nyquist frequency of the log;
* a fit whose RMS relative residual exceeds :data:`MAX_CREDIBLE_RESIDUAL`: the data are not a
  second-order response, and the numbers would only look like one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sensgrip.errors import ConvergenceError, InputError
from sensgrip.estimation.clock import fit_log_clock
from sensgrip.io.log import Log
from sensgrip.validation import require_integer

__all__ = ["FrequencyResponse", "SecondOrderFit", "estimate_frf", "fit_second_order", "identify_stage"]

#: largest RMS relative residual of a fit that is reported as a result [-].  The twin's 40 s
#: chirp fits to 0.012 (``sensgrip twin chirp --out c.npz && sensgrip frf c.npz``); the
#: 20 Hz-decimated chirp of issue 8 fitted to 0.82.  0.25 leaves room for a noisy rig while
#: refusing a fit that misses the response by a quarter on average.
MAX_CREDIBLE_RESIDUAL = 0.25
#: the measured sampling rate must match the declared one this closely (relative): a uniform
#: time axis written with 6 significant digits is exact to 1e-6; 1 % catches a wrong unit
RATE_RTOL = 0.01


@dataclass(frozen=True, slots=True, eq=False)
class FrequencyResponse:
    """An estimated frequency response function.

    Parameters
    ----------
    frequency : numpy.ndarray
        Frequencies, shape (F,) [Hz].
    response : numpy.ndarray
        Complex H1 estimate, shape (F,) [output unit / input unit, e.g. m/A].
    coherence : numpy.ndarray
        Magnitude-squared coherence, shape (F,) [-].
    input_power : numpy.ndarray
        Input auto spectral density S_uu, shape (F,) [input unit^2 / Hz].
    input_channel, output_channel : str
        Channels used.
    sample_rate : float
        Sampling rate of the log [Hz].
    """

    frequency: np.ndarray
    response: np.ndarray
    coherence: np.ndarray
    input_power: np.ndarray
    input_channel: str
    output_channel: str
    sample_rate: float

    def __post_init__(self) -> None:
        f = self.frequency
        if not isinstance(f, np.ndarray) or f.ndim != 1 or f.size < 3:
            raise InputError(f"FrequencyResponse: frequency must be a 1-D array of >= 3 values [Hz], got {f!r}")
        for name in ("response", "coherence", "input_power"):
            arr = getattr(self, name)
            if not isinstance(arr, np.ndarray) or arr.shape != f.shape:
                raise InputError(f"FrequencyResponse: {name} must have the shape of frequency {f.shape}")
        if not np.all(np.diff(f) > 0):
            raise InputError("FrequencyResponse: frequency must increase strictly")


@dataclass(frozen=True, slots=True)
class SecondOrderFit:
    """A mass-spring-damper fitted to an FRF.

    Parameters
    ----------
    eigenfrequency_hz : float
        Undamped eigenfrequency f_n [Hz].
    damping_ratio : float
        zeta [-].
    static_gain : float
        G = H(0), the compliance per unit input [m/A] (1/K times the force constant).
    delay : float
        Pure delay tau [s].
    band : tuple of float
        Frequency band used by the fit [Hz].
    rms_relative_residual : float
        RMS of ``|H_model - H| / |H|`` over the band [-].
    delay_std : float
        1-sigma of ``delay`` [s] from the fit's Jacobian, the residual taken as white noise of its
        own RMS (``s^2 (J^T J)^-1``; Welch bins 50 % overlapped are not independent, so this is a
        lower reading; 0 when not computed).
    """

    eigenfrequency_hz: float
    damping_ratio: float
    static_gain: float
    delay: float
    band: tuple[float, float]
    rms_relative_residual: float
    delay_std: float = 0.0

    def response(self, frequency: np.ndarray) -> np.ndarray:
        """Model response at ``frequency`` [Hz]."""
        return _model(np.asarray(frequency, dtype=float), self.static_gain, self.eigenfrequency_hz,
                      self.damping_ratio, self.delay)

    def to_dict(self) -> dict[str, float | list[float]]:
        """Plain JSON with unit-suffixed keys."""
        return {"eigenfrequency_hz": self.eigenfrequency_hz, "damping_ratio": self.damping_ratio,
                "static_gain_m_per_a": self.static_gain, "delay_s": self.delay, "band_hz": list(self.band),
                "rms_relative_residual": self.rms_relative_residual, "delay_std_s": self.delay_std}


def _model(f: np.ndarray, gain: float, fn: float, zeta: float, delay: float) -> np.ndarray:
    w, wn = 2.0 * np.pi * f, 2.0 * np.pi * fn
    return gain * wn * wn * np.exp(-1j * w * delay) / (wn * wn - w * w + 2j * zeta * wn * w)


def _sample_rate(log: Log) -> float:
    """The log's sampling rate [Hz] on its fitted clock (:mod:`sensgrip.estimation.clock`).

    Jittered or single-precision stamps are read on the uniform clock they stray from, as the rest
    of the analysis reads them (the samples themselves were taken on the rig's clock); missing
    samples are refused, since Welch's segments would join samples that are not one step apart.
    """
    clock = fit_log_clock(np.asarray(log.time, dtype=float))
    if clock.problem:  # (not LogClock.require_uniform: its "missing samples are fine" is not true here)
        raise InputError(f"estimate_frf: the log's time t_s {clock.problem}: an FRF needs one unbroken record of "
                         "uniformly spaced samples; fix the log's time channel")
    if clock.gaps:
        g = clock.gaps[0]
        raise InputError(f"estimate_frf: the log misses samples from t = {g.t_before:.6g} s to {g.t_after:.6g} s "
                         f"({g.missing} missing, {len(clock.gaps)} gap(s) in all): an FRF needs one unbroken "
                         "record; cut the log at the gap or record the chirp again")
    return 1.0 / clock.step


def _declared(log: Log, key: str) -> float | None:
    protocol = log.metadata.get("protocol")
    value = protocol.get(key) if isinstance(protocol, dict) else None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        return None
    return float(value)


def _check_declared_rate(log: Log, fs: float) -> None:
    """Refuse a time axis that contradicts what the log says it sampled (module notes)."""
    declared = _declared(log, "rate_hz")
    if declared is not None and abs(fs - declared) > RATE_RTOL * declared:
        raise InputError(f"estimate_frf: the time axis gives a sampling rate of {fs:.6g} Hz but the log declares "
                         f"rate_hz = {declared:.6g} Hz (ratio {fs / declared:.4g}); is t_s in seconds?")
    f_stop = _declared(log, "f_stop_hz")
    if f_stop is not None and f_stop > 0.5 * fs:
        raise InputError(f"estimate_frf: the chirp sweeps up to {f_stop:.6g} Hz but the log is sampled at {fs:.6g} Hz "
                         f"(Nyquist {0.5 * fs:.6g} Hz): the response above Nyquist is aliased; sample at "
                         f">= {2 * f_stop:.6g} Hz")


def estimate_frf(log: Log, input_channel: str = "i_vcm_a", output_channel: str = "x_act_m",
                 nperseg: int | None = None) -> FrequencyResponse:
    """H1 estimate of the FRF from ``input_channel`` to ``output_channel``.

    Parameters
    ----------
    log : Log
        A uniformly sampled log (e.g. ``sensgrip twin chirp``).
    input_channel, output_channel : str
        Measured channels (ground truth is refused).
    nperseg : int or None
        Welch segment length; None takes the largest power of two up to half the log (three
        averages or more with 50 % overlap).  Long segments matter for a lightly damped stage:
        segments much shorter than a few ring-down times 1 / (zeta w) bias the damping up (with
        a 40 s chirp, quarter-length segments overestimate zeta by 10 %, half-length ones by 3 %).

    Returns
    -------
    FrequencyResponse

    Raises
    ------
    ProtectedChannelError
        If a ``true_*`` channel is named.
    InputError
        For a non-uniform or too short log, or a constant input.
    """
    from scipy.signal import (  # imported here: slow to import, unused by the twin
        csd,
        welch,
    )

    u = np.asarray(log.channel(input_channel), dtype=float)
    y = np.asarray(log.channel(output_channel), dtype=float)
    fs = _sample_rate(log)
    _check_declared_rate(log, fs)
    n = u.size
    if nperseg is None:
        nperseg = 2 ** math.floor(math.log2(max(n // 2, 8)))
    nperseg = require_integer("estimate_frf", "nperseg", nperseg, low=8, high=n)
    if float(np.ptp(u)) == 0.0:
        raise InputError(f"estimate_frf: input channel {input_channel!r} is constant; it excites nothing")
    kw = {"fs": fs, "window": "hann", "nperseg": nperseg, "noverlap": nperseg // 2, "detrend": "constant"}
    f, s_uu = welch(u, **kw)
    _, s_yy = welch(y, **kw)
    _, s_uy = csd(u, y, **kw)
    keep = (f > 0) & (s_uu > 0)
    f, s_uu, s_yy, s_uy = f[keep], s_uu[keep], s_yy[keep], s_uy[keep]
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = np.where(s_yy > 0, np.abs(s_uy) ** 2 / (s_uu * s_yy), 0.0)
    return FrequencyResponse(frequency=f, response=s_uy / s_uu, coherence=coh, input_power=s_uu,
                             input_channel=input_channel, output_channel=output_channel, sample_rate=fs)


#: input power, as a fraction of its maximum, below which a frequency is not excited by the chirp [-]:
#: there the estimate is noise, and its coherence, estimated from a few segments, passes 0.5 by chance
#: (the demo's chirp: a point at 23.7 Hz, 1e5 um/A, coherence 0.69 with 1e-4 of the peak's input power)
EXCITATION_FLOOR = 1e-2


def fit_second_order(frf: FrequencyResponse, band: tuple[float, float] | None = None,
                     excitation_floor: float = EXCITATION_FLOOR,
                     max_residual: float = MAX_CREDIBLE_RESIDUAL) -> SecondOrderFit:
    """Fit a mass-spring-damper to ``frf`` (module notes).

    Parameters
    ----------
    frf : FrequencyResponse
        The estimate.
    band : tuple of float or None
        Frequencies to fit [Hz]; None takes 0.6-1.6 times the peak frequency.
    excitation_floor : float
        Frequencies whose input power is below this fraction of the maximum are ignored when
        searching the peak (they are not excited by the chirp) [-].
    max_residual : float
        Largest RMS relative residual reported as a fit [-] (:data:`MAX_CREDIBLE_RESIDUAL`).

    Returns
    -------
    SecondOrderFit

    Raises
    ------
    InputError
        If the band holds fewer than 5 frequencies, reaches above the Nyquist frequency, or the
        fit's residual exceeds ``max_residual``.
    ConvergenceError
        If the least-squares fit fails.
    """
    from scipy.optimize import least_squares

    f, h = frf.frequency, frf.response
    excited = frf.input_power >= excitation_floor * float(np.max(frf.input_power))
    mag = np.where(excited, np.abs(h), 0.0)
    k = int(np.argmax(mag))
    f_pk, h_pk = float(f[k]), float(mag[k])
    # half-power bandwidth for the start value of zeta
    half = h_pk / math.sqrt(2.0)
    lo = k
    while lo > 0 and mag[lo] > half:
        lo -= 1
    hi = k
    while hi < f.size - 1 and mag[hi] > half:
        hi += 1
    # inside the fit's bounds (1e-5, 2): a response with no resonance (a flat ratio of two
    # channels) has a "half-power band" as wide as the FRF, and least squares refuses a start
    # outside its bounds; the fit then fails on its residual instead
    zeta0 = min(max((float(f[hi]) - float(f[lo])) / (2.0 * f_pk), 1e-3), 1.0)
    if band is None:
        band = (0.6 * f_pk, 1.6 * f_pk)
    nyquist = 0.5 * frf.sample_rate
    if band[1] > nyquist:
        raise InputError(
            f"fit_second_order: the fit band {band[0]:.4g}-{band[1]:.4g} Hz reaches above the Nyquist frequency "
            f"{nyquist:.4g} Hz of a log sampled at {frf.sample_rate:.4g} Hz; the resonance cannot be resolved "
            f"(sample at >= {2 * band[1]:.4g} Hz)"
        )
    sel = (f >= band[0]) & (f <= band[1]) & excited
    if np.count_nonzero(sel) < 5:
        raise InputError(
            f"fit_second_order: the band {band[0]:.4g}-{band[1]:.4g} Hz holds {int(np.count_nonzero(sel))} excited "
            "frequencies; at least 5 are needed (longer log or finer resolution)"
        )
    fs_, hs = f[sel], h[sel]
    scale = np.abs(hs)

    def residual(p: np.ndarray) -> np.ndarray:
        r = (_model(fs_, math.exp(p[0]), p[1], p[2], p[3]) - hs) / scale
        return np.concatenate([r.real, r.imag])

    gain0 = h_pk * 2.0 * zeta0
    p0 = np.array([math.log(gain0), f_pk, zeta0, 0.0])
    lower = [-np.inf, band[0], 1e-5, -1.0 / frf.sample_rate * 10]
    upper = [np.inf, band[1], 2.0, 1.0 / frf.sample_rate * 10]
    sol = least_squares(residual, p0, bounds=(lower, upper), x_scale=[1.0, f_pk * 0.01, zeta0, 1e-3])
    if not sol.success:
        raise ConvergenceError(f"fit_second_order: least squares failed: {sol.message}")
    rms = float(np.sqrt(np.mean(sol.fun ** 2) * 2.0))
    fn, zeta = float(sol.x[1]), float(sol.x[2])
    pinned = [name for name, value, lo, hi in (("f_n", fn, lower[1], upper[1]), ("zeta", zeta, lower[2], upper[2]))
              if value <= lo * (1 + 1e-6) or value >= hi * (1 - 1e-6)]
    if pinned:
        # an optimum on a bound is no resonance found in the band (a flat ratio of two channels
        # fits "well" with f_n on the band's edge)
        raise InputError(
            f"fit_second_order: no resonance in the band {band[0]:.4g}-{band[1]:.4g} Hz: the fit ends on the bound "
            f"of {' and '.join(pinned)} (f_n = {fn:.4g} Hz, zeta = {zeta:.3g}); is this the stage's chirp response "
            f"({frf.input_channel} -> {frf.output_channel})?"
        )
    if not rms <= max_residual:
        raise InputError(
            f"fit_second_order: no credible second-order fit: RMS relative residual {rms:.3g} over "
            f"{band[0]:.4g}-{band[1]:.4g} Hz exceeds {max_residual:g} (best fit f_n = {float(sol.x[1]):.4g} Hz, "
            f"zeta = {float(sol.x[2]):.3g}); check the log (a chirp through the resonance, enough samples per period)"
        )
    return SecondOrderFit(eigenfrequency_hz=float(sol.x[1]), damping_ratio=float(sol.x[2]),
                          static_gain=math.exp(float(sol.x[0])), delay=float(sol.x[3]),
                          band=(float(band[0]), float(band[1])), rms_relative_residual=rms,
                          delay_std=_parameter_std(sol.jac, sol.fun, 3))


def _parameter_std(jac: np.ndarray, fun: np.ndarray, index: int) -> float:
    """1-sigma of parameter ``index`` of a least-squares fit: ``s^2 (J^T J)^-1`` with ``s^2`` the
    residual's variance per degree of freedom (pseudo-inverse: a parameter on its bound has a zero
    Jacobian column, and its spread is then not resolved - reported as 0)."""
    dof = max(fun.size - jac.shape[1], 1)
    cov = np.linalg.pinv(jac.T @ jac) * float(fun @ fun) / dof
    return math.sqrt(max(float(cov[index, index]), 0.0))


def identify_stage(log: Log, input_channel: str = "i_vcm_a", output_channel: str = "x_act_m") -> SecondOrderFit:
    """:func:`estimate_frf` then :func:`fit_second_order` with their defaults."""
    return fit_second_order(estimate_frf(log, input_channel, output_channel))
