"""Drive stiffness by local linear regression of F^ on X over the interval (an estimator beyond eq 21).

Eq 21 (:func:`sensgrip.estimation.stiffness.drive_stiffness`) divides the force difference of two
samples by their displacement difference, so every estimate rests on two samples and inherits
their read noise, quantisation and periodic error in full.  This estimator uses *every* sample
whose position lies within the same interval, on one monotonic branch (clamping or releasing,
never mixed, since the two paths differ by hysteresis, III.H):

1. **Displacement-uniform grid.**  The branch's samples are binned on a grid of step
   ``grid_step`` (default ``interval / 40``) in X; each bin keeps its sample count, mean X and
   mean F^.  Binning in X (not time) gives a slow passage and a fast one the same weight per
   millimetre, so the estimate at a position does not depend on how long the slider dwelt there.
2. **Kernel-weighted least squares.**  At each grid point c the slope of the weighted straight
   line through the bin means within ``|X - c| <= interval / 2`` is the stiffness.  The weights
   are the bin counts times an Epanechnikov kernel ``1 - ((X - c) / h)^2``, ``h = interval / 2``:
   its support is the eq 21 interval (so a step in the slope is spread over no more travel than
   eq 21 spreads it), and its smooth edges damp a periodic error of the position reading far
   more than the two hard endpoints of eq 21 do.  All sums are convolutions along the grid, so
   the cost is O(n + n_grid * interval / grid_step).
3. **Periodic reading error** (``periodic="auto"``, default).  Before step 2, a disturbance of
   the (X, F^) pairs that is periodic in X is identified from the branch itself and subtracted
   from the bin means (:mod:`sensgrip.estimation.periodic_error`).  The magnetic encoder is
   disturbed by the coil's field (thesis 5.5.4, 5.5.6, Discussion), and a reading error that
   repeats with position cannot be averaged away by any non-negative window spanning the
   interval when its period is near the interval (a 0.25 mm ripple at 0.2 mm keeps most of its
   slope).  Assumed: a few sinusoids in position, their periods constant along the branch and
   between ``interval / 4`` and ``2.5 interval``, found as narrow lines of the periodogram that
   stand 20x above their local floor (5x for a harmonic or sub-harmonic of such a line); amplitudes and phases drifting slowly (fitted in 1 mm
   sliding windows jointly with a cubic trend).  Not assumed: the periods, amplitudes, phases
   or their dependence on the current.  Legitimate on a rig because the gripper's contact
   mechanics is not periodic in X (its stiffness changes at a few contact events, which a
   line search rejects), while an encoder error tied to the magnetic scale is.  A branch
   without such lines is left unchanged.  ``periodic="none"`` gives the plain regression.
4. **Validity.**  A grid point is reported only when samples cover both halves of its window
   (at least a quarter of the bins on each side of c hold samples); elsewhere (the branch ends,
   a gap) it is dropped, never given a NaN.

``sigma`` is the slope's standard error from the local residual scatter under independent bin
errors (after the periodic removal); a residual periodic error is not independent, so it is a
lower bound on the real spread.

Figures (``python benchmarks/estimation_figures.py``, 20 seeds, 90 mm disk, no-contact clamping
path, 0.2 mm, kriging calibration with the stage dynamics): noise about a quadratic trend, eq 21 /
this estimator, default twin 1.72x median (worst 1.49x; 3.4 against 1.9 N/m).  With the thesis's
eq 20 calibration eq 21's noise was 12.3 N/m, most of it the amplifier's gain pattern in F^, which
this estimator smoothed (3.24x then); the kriging calibration removes that pattern from F^ itself,
so both estimators got quieter and their ratio smaller.  Against each method applied to F^(I,
true X), i.e. the noise the position reading adds: 2.0x median (stress twin 6.2x, worst 4.9x).
Transition widening against eq 21: -0.05 mm (narrower).

Streaming: a grid point needs the samples up to ``c + interval / 2``, like eq 21.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sensgrip.errors import InputError
from sensgrip.estimation.periodic_error import bin_on_grid, find_periods, periodic_part, remove_periodic_error
from sensgrip.estimation.stiffness import BranchDirection
from sensgrip.validation import as_signal, readonly, require_choice, require_positive, require_same_length

__all__ = ["GRID_STEPS_PER_INTERVAL", "KERNELS", "PERIODIC_MODES", "LocalStiffnessResult", "local_drive_stiffness",
           "without_periodic_error"]

#: default grid steps per interval [-]: 40 steps of 5 um at 0.2 mm, finer than the 1 um encoder
#: needs to resolve a transition yet coarse enough for a few samples per bin at 1 kHz
GRID_STEPS_PER_INTERVAL = 40
# fraction of a window half's bins that must hold samples
_MIN_HALF_COVERAGE = 0.25
#: window weights: Epanechnikov (smooth edges, default) or uniform
KERNELS = ("epanechnikov", "uniform")
#: periodic-disturbance handling: identify and subtract (default) or leave
PERIODIC_MODES = ("auto", "none")
#: band of periods searched, in intervals [-]: shorter than interval / 4 the kernel itself
#: suppresses a ripple; longer than 2.5 intervals a ripple is stiffness variation at this resolution
PERIODIC_MIN_PER_INTERVAL = 0.25
PERIODIC_MAX_PER_INTERVAL = 2.5
#: sliding window of the periodic fit, in intervals [-]: 1 mm at 0.2 mm, two periods of the longest
PERIODIC_WINDOW_PER_INTERVAL = 5.0


@dataclass(frozen=True, slots=True, eq=False)
class LocalStiffnessResult:
    """Local-regression drive stiffness along one branch, on a displacement-uniform grid.

    Parameters
    ----------
    x : numpy.ndarray
        Grid positions at which the stiffness is reported, increasing [m].
    k : numpy.ndarray
        Drive stiffness dF/dX at ``x`` [N/m].
    sigma : numpy.ndarray
        Standard error of ``k`` under independent bin errors [N/m].
    interval : float
        Window width [m].
    direction : BranchDirection
        The branch the samples came from.
    """

    x: np.ndarray
    k: np.ndarray
    sigma: np.ndarray
    interval: float
    direction: BranchDirection

    def __post_init__(self) -> None:
        x, k, s = readonly(self.x), readonly(self.k), readonly(self.sigma)
        if not (x.ndim == 1 and x.shape == k.shape == s.shape):
            raise InputError(f"LocalStiffnessResult: x, k, sigma must be 1-D of one length, got {x.shape}, "
                             f"{k.shape}, {s.shape}")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "sigma", s)

    def at(self, position: ArrayLike) -> np.ndarray:
        """Stiffness interpolated linearly at ``position`` [N/m]; NaN outside the reported range."""
        pos = np.asarray(position, dtype=float)
        if self.x.size == 0:
            return np.full(pos.shape, np.nan)
        return np.interp(pos, self.x, self.k, left=np.nan, right=np.nan)


def without_periodic_error(force: ArrayLike, position: ArrayLike, interval: float) -> np.ndarray:
    """F^ of one monotonic branch with the periodic reading error removed as ``periodic="auto"`` does [N].

    For a consumer of F^(X) other than the stiffness (the pose's breakpoint fit); same
    assumptions (module notes, step 3), same grid.  A branch shorter than two intervals, or
    without a periodic line, is returned unchanged (as a copy).
    """
    owner = "without_periodic_error"
    f = as_signal(owner, "force", force, "N", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, force=f, position=x)
    interval = require_positive(owner, "interval", interval, "m")
    if float(np.ptp(x)) < 2.0 * interval:
        return np.array(f, dtype=float)
    return remove_periodic_error(f, x, interval, min_period=PERIODIC_MIN_PER_INTERVAL * interval,
                                 max_period=PERIODIC_MAX_PER_INTERVAL * interval,
                                 window=PERIODIC_WINDOW_PER_INTERVAL * interval,
                                 step=interval / GRID_STEPS_PER_INTERVAL)


def local_drive_stiffness(force: ArrayLike, position: ArrayLike, interval: float, *,
                          direction: BranchDirection | None = None,
                          grid_step: float | None = None, kernel: str = "epanechnikov",
                          periodic: str = "auto") -> LocalStiffnessResult:
    """Drive stiffness of one monotonic branch by kernel-weighted local linear regression (module notes).

    Parameters
    ----------
    force : array
        Actuator force estimate F^ per sample of the branch [N].
    position : array
        Slider position X per sample [m].
    interval : float
        Window width, the eq 21 interval (thesis: 0.2 mm) [m].
    direction : BranchDirection, optional
        Clamping or releasing; inferred from the sign of X_end - X_start when omitted.
    grid_step : float, optional
        Grid step [m]; default ``interval / GRID_STEPS_PER_INTERVAL``.
    kernel : str
        ``"epanechnikov"`` (default) or ``"uniform"`` window weights.
    periodic : str
        ``"auto"`` (default): identify a position-periodic disturbance of F^ in the branch and
        subtract it before the regression (:mod:`sensgrip.estimation.periodic_error`; nothing
        is subtracted when the data show none); ``"none"``: the plain local regression.

    Returns
    -------
    LocalStiffnessResult

    Raises
    ------
    InputError
        On unequal lengths, non-finite samples, a non-positive interval or step, a step above
        interval / 4, or a branch shorter than the interval.
    """
    owner = "local_drive_stiffness"
    f = as_signal(owner, "force", force, "N", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, force=f, position=x)
    interval = require_positive(owner, "interval", interval, "m")
    kernel = require_choice(owner, "kernel", kernel, KERNELS)
    periodic = require_choice(owner, "periodic", periodic, PERIODIC_MODES)
    step = interval / GRID_STEPS_PER_INTERVAL if grid_step is None else require_positive(owner, "grid_step",
                                                                                          grid_step, "m")
    if step > interval / 4.0:
        raise InputError(f"{owner}: grid_step = {step!r} m must be at most interval / 4 = {interval / 4.0!r} m "
                         "(the window needs several bins on each side)")
    if direction is None:
        direction = BranchDirection.CLAMPING if x[-1] >= x[0] else BranchDirection.RELEASING
    elif not isinstance(direction, BranchDirection):
        raise InputError(f"{owner}: direction must be a BranchDirection, got {direction!r}")
    span = float(np.max(x) - np.min(x))
    if span < interval:
        raise InputError(f"{owner}: the branch spans only {span!r} m, less than interval = {interval!r} m; "
                         "use a smaller interval or a longer stroke")
    w, sx, sf, origin = bin_on_grid(x, f, step)
    half = int(round(0.5 * interval / step))
    offsets = np.arange(-half, half + 1, dtype=float)
    # Epanechnikov on the bin offsets (> 0 across the support), or uniform
    kern = np.ones_like(offsets) if kernel == "uniform" else 1.0 - (offsets / (half + 0.5)) ** 2
    # local coordinate: x relative to the grid point, so the sums stay well conditioned
    centres = (np.arange(w.size) + 0.5) * step
    mean_x = np.divide(sx, w, out=np.zeros_like(sx), where=w > 0)
    if periodic == "auto":
        mean_f0 = np.divide(sf, w, out=np.zeros_like(sf), where=w > 0)
        window = PERIODIC_WINDOW_PER_INTERVAL * interval
        periods = find_periods(centres, mean_f0, w > 0, step, min_period=PERIODIC_MIN_PER_INTERVAL * interval,
                               max_period=PERIODIC_MAX_PER_INTERVAL * interval, window=window, mean_x=mean_x)
        if periods.size:
            sf = sf - w * periodic_part(centres, mean_x, w, mean_f0, periods, window)

    def conv(v: np.ndarray) -> np.ndarray:
        return np.convolve(v, kern[::-1], mode="same")

    # sums over the window of m: sum K w (x - c_m)^p and sum K w (x - c_m) f, with x - c_m = (x - c_j) + (c_j - c_m)
    d = np.where(w > 0, mean_x - centres, 0.0)  # bin mean relative to its own centre
    koff = kern * offsets * step  # K(j - m) (c_j - c_m)
    koff2 = kern * (offsets * step) ** 2

    def conv_k(v: np.ndarray, k: np.ndarray) -> np.ndarray:
        return np.convolve(v, k[::-1], mode="same")

    s0 = conv(w)
    s1 = conv(w * d) + conv_k(w, koff)
    s2 = conv(w * d * d) + 2.0 * conv_k(w * d, koff) + conv_k(w, koff2)
    t0 = conv(sf)
    # sum K w (x - c_m) f: per bin, sum over samples of (x_i - c_m) f_i ~ (mean_x - c_m) sum f (bin means)
    t1 = conv(sf * d) + conv_k(sf, koff)
    sxx = s2 - s1 * s1 / np.where(s0 > 0, s0, 1.0)
    sxf = t1 - s1 * t0 / np.where(s0 > 0, s0, 1.0)
    occupied = (w > 0).astype(float)
    left = np.convolve(occupied, np.r_[np.zeros(half), np.ones(half + 1)][::-1], mode="same")
    right = np.convolve(occupied, np.r_[np.ones(half + 1), np.zeros(half)][::-1], mode="same")
    need = _MIN_HALF_COVERAGE * (half + 1)
    idx = np.arange(w.size)
    valid = (idx >= half) & (idx < w.size - half) & (left >= need) & (right >= need) & (sxx > 0)
    k = np.where(valid, sxf / np.where(valid, sxx, 1.0), 0.0)
    # weighted residual sum of squares of the bin means about the local line -> slope standard error,
    # counting each occupied bin as one observation (a bin mean of several samples)
    mean_f = np.divide(sf, w, out=np.zeros_like(sf), where=w > 0)
    syy = conv(w * mean_f * mean_f) - t0 * t0 / np.where(s0 > 0, s0, 1.0)
    rss = np.maximum(syy - k * sxf, 0.0)
    dof = np.maximum(conv(occupied) - 2.0, 1.0)
    sigma = np.sqrt(np.where(valid, rss / dof / np.where(valid, sxx, 1.0), 0.0))
    keep = np.flatnonzero(valid)
    return LocalStiffnessResult(x=origin + centres[keep], k=k[keep], sigma=sigma[keep], interval=interval,
                                direction=direction)
