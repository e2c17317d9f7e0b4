"""The encoder's periodic reading error at a first touch, measured on the branch's own free path.

Why
---
The coil's field disturbs the magnetic encoder (thesis 5.5.4, 5.5.6 and the Discussion: "a
repetitive fluctuation on the displacement"), so the reading is ``X = X_true + e`` with ``e`` periodic
in position, on the scale's lines (the periods the calibration found,
:func:`sensgrip.estimation.calibration_file.encoder_periods_from_log`).  The pair (X, F^) that the
breakpoint detector fits then lies off the smooth force curve ``F(X_true)`` twice:

* the **mapping**: the force at X_true is read at X, ``F(X - e) = F(X) - k e`` with ``k`` the drive
  stiffness, which jumps at a touch (nylon, 85 mm disk: 170 -> 540 N/m);
* **F^'s own response** ``B[e]``: F^ (eq 19 and the stage-dynamics term) is computed from X, so ``e``
  enters eq 19's ``K_f'(X) I - K`` and the ``m x'' + c x'`` the dynamics term reads from X.  At the
  thesis's speed the two nearly cancel (the 0.125 mm line passes at ~10 Hz, near the stage's 9.5 Hz
  resonance, where ``m w^2 ~ K``): on the default twin at 0.3 rad/s F^'s response to e is 0.5 mN rms
  near an 85 mm touch, at 0.1 rad/s 2.2 mN, at 1 rad/s 3.1 mN (scratch probe of stop 34).

So the kink is bent by ``B[e] - k e``, whose amplitude jumps with ``k`` at the touch.  On the default
twin (the same phases on every rig) that bend read the 85 mm clamping touch 22 um late (median of
20 rigs, worst 55 um); with the phases drawn per rig the 88-94 mm touches scatter to 37 um
(``python benchmarks/onset_encoder_phase.py``).

What this module does
---------------------
On the branch's free path below a touch (from :data:`FREE_REACH` below it to ``FREE_MARGIN`` windows
below it) F^ is fitted as

    F^ = T(X) + sum_j c_j (B[phi_j] - T'(X) phi_j),   phi_j = |I| cos or sin(2 pi X / lambda_j)

with ``T`` a polynomial of :data:`TREND_DEGREE` (the free curve; its derivative is ``k``), so
``e = sum_j c_j phi_j`` with ``c_j`` [m/A] the error per ampere of coil current: the disturbing field
is the coil's (linear magnetics: proportional to the current; a coil at rest disturbs nothing).
``B[phi_j]`` is F^'s exact linear response, ``(F^(X + P phi_j) - F^(X)) / P`` with the calibration's
own estimator (:data:`PROBE`; linear to 1e-9 relative on the twin: F^'s dynamics filters are linear
and eq 19 is quadratic in X at a 1 um probe).  The trend is fitted alone first (for ``k``), then
jointly with the columns, once more with the joint trend's derivative.  The fit reads the log's t, I,
X and F^ and the calibration only, on a displacement-uniform grid (:data:`BIN_STEP`: bin means
weighted by their samples), so it does not depend on the sampling rate; its covariance is the
least-squares one, the residual variance scaled by ``(1 + r) / (1 - r)`` for the residuals' lag-1
autocorrelation r, as the breakpoint profile's.

Then, over the stretch from the free path to one window past the touch, the corrected pair is
``X - e`` and ``F^ - B[e]`` (F^ from the corrected reading, to first order), on which
:mod:`sensgrip.estimation.pose` locates the touch again.  The error extrapolates past the free path
as what it is, a periodic function of the scale with the current the log holds there.

Known limits: a free path shorter than :data:`MIN_CYCLES` periods of the longest line is not fitted
(the touch stays as located on the reading); an error that does not follow the current (a scale or
head error) is held only where the current is near the free path's.  At 1 rad/s the clamping touches
read ~45 um late on the default twin with or without this correction (6 rigs, 85-90 mm, stop 34's
scratch probe): the stage-dynamics term's 51 ms window smears the touch's change of speed, not an error of
the reading.  The detector now locates such a touch over 0.1 s of travel (sensgrip.estimation.pose, "Fast
closings"), and this correction reads the same widened window; above
:data:`sensgrip.estimation.analyze.SPEED_SMEARED` the analysis notes what is left.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sensgrip.errors import InputError
from sensgrip.estimation.force import DYNAMICS_WINDOW, ForceCalibration, estimate_force_with_uncertainty
from sensgrip.estimation.periodic_error import lag1_autocorrelation
from sensgrip.validation import as_signal, require_finite, require_positive, require_same_length

__all__ = ["BIN_STEP", "FREE_MARGIN", "FREE_REACH", "MIN_CYCLES", "PROBE", "TREND_DEGREE", "CorrectedStretch",
           "ReadingError", "columns", "corrected_stretch", "fit_reading_error"]

#: grid step of the fit [m]: 2 um, so that a bin averages a sinusoid of the finest line the
#: calibration finds (62.5 um) to 0.998 of its amplitude
BIN_STEP = 2.0e-6
#: degree of the free path's trend T(X) [-]: the nylon gripper's free curve over 2 mm departs from a
#: quartic by < 0.1 mN (model sweep), below F^'s noise; a quartic has no period in the scale's band
TREND_DEGREE = 4
#: fewest periods of the longest line the free path must span [-]: fewer cannot be told from the trend
#: (as sensgrip.estimation.periodic_error's _MIN_CYCLES)
MIN_CYCLES = 4.0
#: the free path starts this far below the touch [m]: 2 mm, 8 periods of the scale's longest line
#: (0.25 mm), and the whole free travel of a 94 mm grasp from the open end (3 mm) but its slow turn
FREE_REACH = 2.0e-3
#: ... and ends this share of the detector's window below it [-]: a quarter (50 um at 0.2 mm), beyond
#: the touches' stated 1-sigma on the twin (6-40 um), so contact samples stay out of the free curve's fit
FREE_MARGIN = 0.25
#: the probe of F^'s linear response [m/A]: 1 um of reading per ampere, well inside F^'s linear range
#: (the response at 1e-6, 1e-7 and 1e-8 agrees to 1e-7 relative, stop 34's probe) and far above rounding
PROBE = 1.0e-6
#: time either side of the stretch whose F^ is probed, in F^'s longest dynamics window [-]: the filters
#: reach half of DYNAMICS_WINDOW (51 ms) either side, so the probed stretch's own ends are never read
_EDGE_WINDOWS = 1.0
#: joint fits [-]: the first with the trend-only k, the second with the joint trend's
_FIT_PASSES = 2
#: fewest occupied bins per fitted coefficient [-]: a fit with fewer says nothing
_BINS_PER_COEFFICIENT = 8


@dataclass(frozen=True, slots=True)
class ReadingError:
    """The encoder's periodic reading error fitted on a free path (module notes).

    Attributes
    ----------
    periods : tuple of float
        The scale's lines ``lambda_j`` [m].
    coefficients : numpy.ndarray
        ``(cos, sin)`` per line of the error per ampere of coil current [m/A].
    covariance : numpy.ndarray
        Their covariance [m^2/A^2].
    residual_rms : float
        The weighted rms of the fit's residuals on the grid [N].
    """

    periods: tuple[float, ...]
    coefficients: np.ndarray
    covariance: np.ndarray
    residual_rms: float

    def __post_init__(self) -> None:
        n = 2 * len(self.periods)
        coef = np.array(self.coefficients, dtype=float)
        cov = np.array(self.covariance, dtype=float)
        if coef.shape != (n,) or cov.shape != (n, n) or not (np.all(np.isfinite(coef)) and np.all(np.isfinite(cov))):
            raise InputError(f"ReadingError: coefficients must be {n} finite values and covariance {n} x {n} "
                             f"finite values (2 per period), got shapes {coef.shape} and {cov.shape}")
        coef.setflags(write=False)
        cov.setflags(write=False)
        object.__setattr__(self, "coefficients", coef)
        object.__setattr__(self, "covariance", cov)

    def error(self, position: np.ndarray, current: np.ndarray) -> np.ndarray:
        """The reading error ``e`` at each sample [m] (X [m] and I [A] per sample)."""
        return columns(position, current, self.periods) @ self.coefficients

    def error_sigma(self, position: np.ndarray, current: np.ndarray) -> np.ndarray:
        """The 1-sigma of :meth:`error` from the fit's covariance, at each sample [m]."""
        b = columns(position, current, self.periods)
        return np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", b, self.covariance, b), 0.0))


def columns(position: np.ndarray, current: np.ndarray, periods: Sequence[float]) -> np.ndarray:
    """The error's columns ``phi_j``: ``|I| cos`` and ``|I| sin`` of ``2 pi X / lambda_j`` per line [A]."""
    out = []
    a = np.abs(current)
    for lam in periods:
        phase = (2.0 * math.pi / lam) * position
        out += [a * np.cos(phase), a * np.sin(phase)]
    return np.column_stack(out)


def _binned(w_idx: np.ndarray, keep: np.ndarray, counts: np.ndarray, values: np.ndarray) -> np.ndarray:
    return np.bincount(w_idx, weights=values, minlength=keep.size)[keep] / counts


def fit_reading_error(force: np.ndarray, position: np.ndarray, current: np.ndarray, response: np.ndarray,
                      periods: Sequence[float]) -> ReadingError:
    """Fit the reading error on a free path (module notes).

    Parameters
    ----------
    force, position, current : numpy.ndarray
        F^ [N], the reading X [m] and the coil current [A] on the free path of one monotonic branch.
    response : numpy.ndarray
        F^'s linear response to each column, ``B[phi_j]``, one column per :func:`columns` column
        [N/(m/A)], at the same samples.
    periods : sequence of float
        The scale's lines [m].

    Raises
    ------
    InputError
        A path shorter than :data:`MIN_CYCLES` of the longest line, too few bins for the
        coefficients, a current that is zero throughout, shapes that do not match, or values that
        are not finite.
    """
    owner = "fit_reading_error"
    lam = np.asarray(periods, dtype=float)
    if lam.ndim != 1 or lam.size == 0 or np.any(~np.isfinite(lam)) or np.any(lam <= 0.0):
        raise InputError(f"{owner}: periods must be one or more positive lengths [m], got {lam.tolist()!r}")
    n = force.size
    if position.shape != (n,) or current.shape != (n,) or response.shape != (n, 2 * lam.size):
        raise InputError(f"{owner}: force, position and current must be 1-D of one length and response "
                         f"(samples, {2 * lam.size}); got {force.shape}, {position.shape}, {current.shape}, "
                         f"{response.shape}")
    for name, values in (("force", force), ("position", position), ("current", current), ("response", response)):
        if not np.all(np.isfinite(values)):
            raise InputError(f"{owner}: {name} must be finite, got {int(np.count_nonzero(~np.isfinite(values)))} "
                             "NaN or infinite value(s)")
    span = float(np.ptp(position)) if n else 0.0
    if span < MIN_CYCLES * float(lam.max()):
        raise InputError(f"{owner}: the free path spans {span:.3e} m, less than {MIN_CYCLES:g} periods of the "
                         f"longest line ({lam.max():.3e} m): the error cannot be told from the free curve")
    if float(np.max(np.abs(current))) == 0.0:
        raise InputError(f"{owner}: the coil current is zero throughout: an error that follows it is not observable")
    origin = float(position.min())
    idx = np.floor((position - origin) / BIN_STEP).astype(np.int64)
    counts_all = np.bincount(idx).astype(float)
    keep = counts_all > 0
    w = counts_all[keep]
    n_coef = 2 * lam.size + TREND_DEGREE + 1
    if w.size < _BINS_PER_COEFFICIENT * n_coef:
        raise InputError(f"{owner}: the free path fills {w.size} bins of {BIN_STEP:.0e} m, fewer than "
                         f"{_BINS_PER_COEFFICIENT} per fitted coefficient ({n_coef})")
    xb = _binned(idx, keep, w, position)
    fb = _binned(idx, keep, w, force)
    phi = np.column_stack([_binned(idx, keep, w, c) for c in columns(position, current, lam).T])
    resp = np.column_stack([_binned(idx, keep, w, c) for c in response.T])
    centre, half = 0.5 * (float(xb.min()) + float(xb.max())), 0.5 * span
    u = (xb - centre) / half  # the trend on [-1, 1]: a well-conditioned Vandermonde
    trend = np.vander(u, TREND_DEGREE + 1)
    sw = np.sqrt(w)
    t_coef, *_ = np.linalg.lstsq(trend * sw[:, None], fb * sw, rcond=None)
    for _ in range(_FIT_PASSES):
        k = np.polyval(np.polyder(t_coef), u) / half
        design = np.column_stack([trend, resp - k[:, None] * phi])
        sol, *_ = np.linalg.lstsq(design * sw[:, None], fb * sw, rcond=None)
        t_coef = sol[:TREND_DEGREE + 1]
    r = fb - design @ sol
    dof = max(w.size - design.shape[1], 1)
    rho = lag1_autocorrelation(r)
    var = float(np.sum(w * r * r) / dof) * (1.0 + rho) / (1.0 - rho)
    a = design * sw[:, None]
    cov = np.linalg.pinv(a.T @ a) * var
    n_t = TREND_DEGREE + 1
    return ReadingError(periods=tuple(float(v) for v in lam), coefficients=sol[n_t:], covariance=cov[n_t:, n_t:],
                        residual_rms=math.sqrt(float(np.sum(w * r * r) / np.sum(w))))


@dataclass(frozen=True, slots=True)
class CorrectedStretch:
    """A branch's stretch about its first touch with the reading error removed (module notes).

    Attributes
    ----------
    start : int
        The stretch's first sample, counted in the branch [-].
    force, position : numpy.ndarray
        ``F^ - B[e]`` [N] and ``X - e`` [m] over the stretch.
    error_sigma : float
        The 1-sigma of ``e`` at the touch [m].
    error : ReadingError
        The fit.
    """

    start: int
    force: np.ndarray
    position: np.ndarray
    error_sigma: float
    error: ReadingError


def corrected_stretch(calibration: ForceCalibration, t: np.ndarray, current: np.ndarray, position: np.ndarray,
                      force: np.ndarray, x_onset: float, window: float) -> CorrectedStretch | None:
    """The branch's stretch from its free path to one window past the touch at ``x_onset``, its reading error
    fitted on the free path and removed; None when the calibration holds no scale lines or the free path is
    too short to fit (module notes).

    Parameters
    ----------
    calibration : ForceCalibration
        F^'s calibration (its estimator gives ``B``; its ``encoder_periods`` the lines).
    t, current, position, force : array_like
        Time [s], coil current [A], reading X [m] and F^ [N] of one monotonic branch.
    x_onset : float
        The touch as located on the reading [m].
    window : float
        The breakpoint detector's window either side of the touch [m].

    Raises
    ------
    InputError
        A calibration that is not a ForceCalibration, arrays of unequal length or with non-finite
        values, a non-finite onset or a window that is not positive.
    """
    owner = "corrected_stretch"
    if not isinstance(calibration, ForceCalibration):
        raise InputError(f"{owner}: calibration must be a ForceCalibration, got {type(calibration).__name__}")
    t = as_signal(owner, "t", t, "s", min_samples=2)
    current = as_signal(owner, "current", current, "A", min_samples=2)
    position = as_signal(owner, "position", position, "m", min_samples=2)
    force = as_signal(owner, "force", force, "N", min_samples=2)
    require_same_length(owner, t=t, current=current, position=position, force=force)
    x_onset = require_finite(owner, "x_onset", x_onset, "m")
    window = require_positive(owner, "window", window, "m")
    periods = calibration.encoder_periods
    if not periods:
        return None
    inside = np.flatnonzero((position >= x_onset - FREE_REACH) & (position <= x_onset + window + BIN_STEP))
    if inside.size < 2:
        return None
    lo, hi = int(inside[0]), int(inside[-1]) + 1
    dt = float(t[-1] - t[0]) / (t.size - 1)
    edge = int(math.ceil(_EDGE_WINDOWS * DYNAMICS_WINDOW / dt)) if dt > 0.0 else 0
    a, b = max(lo - edge, 0), min(hi + edge, position.size)
    tt, ii, xx = t[a:b], current[a:b], position[a:b]
    phi = columns(xx, ii, periods)
    base = estimate_force_with_uncertainty(calibration, ii, xx, tt).force
    response = np.column_stack([(estimate_force_with_uncertainty(calibration, ii, xx + PROBE * c, tt).force - base)
                                / PROBE for c in phi.T])
    s = slice(lo - a, hi - a)
    xs, fs, is_, phi_s, resp_s = xx[s], force[lo:hi], ii[s], phi[s], response[s]
    free = xs < x_onset - FREE_MARGIN * window
    try:
        fit = fit_reading_error(fs[free], xs[free], is_[free], resp_s[free], periods)
    except InputError:
        return None
    k = int(np.argmin(np.abs(xs - x_onset)))
    sigma = float(fit.error_sigma(xs[k:k + 1], is_[k:k + 1])[0])
    return CorrectedStretch(start=lo, force=fs - resp_s @ fit.coefficients, position=xs - phi_s @ fit.coefficients,
                            error_sigma=sigma, error=fit)
