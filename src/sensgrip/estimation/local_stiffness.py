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
   line through the bin means within ``|X - c| < a`` is the stiffness.  The weights are the bin
   counts times an Epanechnikov kernel ``K(u) = 1 - (u / a)^2``.  Why that kernel and that
   support: for any kernel the local-linear slope is the true stiffness averaged with the weight
   ``w(u) = int_u^a K(v) v dv / int K v^2 dv`` (integration by parts), so a step in the
   stiffness comes out as the cumulative of w, and white noise of the force adds a variance
   ``15 sigma^2 / (7 n a^3)`` (n samples per metre) against eq 21's ``2 sigma^2 / L^2``.  With
   the Epanechnikov K, w is the biweight (10-90 % width 1.013 a); at a given 10-90 % width its
   white-noise std is within 0.5 % of the best of the weights computed alike (triweight, cos^2,
   tricube, triangle, Gaussian), while the uniform K (an Epanechnikov w) is 10 % worse.  The support is set by the step
   response, not by the interval: ``a = 0.789 L`` (:data:`KERNEL_SUPPORT_PER_INTERVAL`) makes the
   10-90 % rise 0.8 L, exactly eq 21's (a ramp over L), so a transition is spread over the same
   travel as eq 21 spreads it while the window reads 1.58 L of travel (the former ``a = L / 2``
   gave a rise of 0.51 L: 0.06 mm narrower than eq 21 at 0.2 mm, and twice the white-noise std).  The
   issue allows 0.05 mm more; it is left unused, for transitions that are not ideal kinks (the
   benchmark's 94 mm contact: +0.005 mm at worst).  All sums are correlations along the grid,
   formed through one FFT of the branch's bin rows, on F^ less the branch's weighted straight line
   in X (which the local lines absorb exactly; it keeps the residual sum of squares' digits), so
   the cost is O(n + n_grid log n_grid).
3. **Periodic reading error** (``periodic="auto"``, default).  Before step 2, a disturbance of
   the (X, F^) pairs that is periodic in X is identified from the branch itself and subtracted
   from the bin means (:mod:`sensgrip.estimation.periodic_error`).  The magnetic encoder is
   disturbed by the coil's field (thesis 5.5.4, 5.5.6, Discussion), and a reading error that
   repeats with position cannot be averaged away by any non-negative window spanning the
   interval when its period is near the interval (a 0.3 mm ripple at 0.2 mm keeps most of its
   slope).  Assumed: a few sinusoids in position, their periods constant along the branch and
   between ``interval / 4`` and ``2.5 interval``, found as narrow lines of the periodogram that
   stand 20x above their local floor (5x for a harmonic or sub-harmonic of such a line) and
   fall off beside their top as a line does (a broad bump is not a line); amplitudes and phases
   drifting slowly (fitted in 1 mm sliding windows jointly with a cubic trend; a window the
   cubic cannot follow, at a contact kink or a sharp force error, takes its sinusoids from its
   fitted neighbours).  Not assumed: the periods, amplitudes, phases
   or their dependence on the current.  Legitimate on a rig because the gripper's contact
   mechanics is not periodic in X (its stiffness changes at a few contact events, which a
   line search rejects), while an encoder error tied to the magnetic scale is.  A branch
   without such lines is left unchanged.  ``periodic="none"`` gives the plain regression.
   Across one log (:func:`sensgrip.estimation.analyze`): every pass runs over the same scale, so a
   line that two branches found is fitted on the others too
   (:func:`~sensgrip.estimation.periodic_error.pool_periods`; the ``periods`` argument), where a
   short or kinked branch would not resolve it alone.
4. **Validity.**  A grid point is reported only when samples cover both halves of its window
   (at least a quarter of the bins on each side of c hold samples); elsewhere (the branch ends,
   a gap) it is dropped, never given a NaN.

``sigma`` is the slope's standard error from the local residual scatter under independent
samples of one variance (the kernel weights are not inverse variances, so it is the sandwich
form); after the periodic removal a residual periodic error is not independent, so it is a
lower bound on the real spread.

Figures (``python benchmarks/estimation_figures.py``, 20 seeds, median (worst); 90 mm disk,
no-contact clamping path X 0 .. onset - 0.3 mm, 0.2 mm, kriging calibration with the stage
dynamics).  Noise = each method on the log against itself on the noise-free reference log
(true X, a current without sensor noise; see the benchmark's docstring for why):

* default twin: eq 21 2.51 (2.78) N/m, this estimator 0.26 (0.38) N/m: 9.4x (worst 6.5x);
  the plain regression (``periodic="none"``) 1.58 (1.67) N/m, 1.6x (1.5x): most of what is
  left after the kernel is the encoder's periodic error, which the removal takes;
* stress twin (doubled encoder noise, other periodic phases, shunt current): 17.5 (18.4)
  against 2.0 (3.0) N/m, 8.8x (worst 5.8x; target there 1.5x); plain 6.8x (5.5x); what is left
  is mostly the shunt's current noise;
* transition widening against eq 21 (10-90 %, noise-free truth, 94 mm): -0.001 (worst +0.005) mm.

Before (kernel support L / 2, no line-shape test or misfit guard in the periodic removal) the
same metric gave 2.0x (worst 0.9x): spurious lines near 0.4 mm and sinusoids fitted to the force
error near 0 V and to the contact kink added more than the removal took away.  Against each
method on the *true* force the floor is F^'s own slope error, common to every estimator (see the
benchmark): that is a force-calibration figure, not this estimator's noise.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sensgrip.errors import InputError
from sensgrip.estimation.periodic_error import (bin_on_grid, confirmed_lines, find_periods, periodic_part,
                                                 pool_periods, remove_periodic_error)
from sensgrip.estimation.stiffness import BranchDirection
from sensgrip.validation import (as_signal, readonly, require_choice, require_point, require_positive,
                                 require_same_length)

__all__ = ["GRID_STEPS_PER_INTERVAL", "KERNELS", "KERNEL_SUPPORT_PER_INTERVAL", "PERIODIC_MODES",
           "LocalStiffnessResult", "branch_periods", "kernel_support", "local_drive_stiffness",
           "pooled_drive_stiffness", "without_periodic_error"]

#: default grid steps per interval [-]: 40 steps of 5 um at 0.2 mm, finer than the 1 um encoder
#: needs to resolve a transition yet coarse enough for a few samples per bin at 1 kHz
GRID_STEPS_PER_INTERVAL = 40
# fraction of a window half's bins that must hold samples
_MIN_HALF_COVERAGE = 0.25
#: window weights: Epanechnikov (smooth edges, default) or uniform
KERNELS = ("epanechnikov", "uniform")
#: kernel half-support a per interval [-], per kernel, chosen so that the 10-90 % response of the
#: slope to a step in the stiffness is eq 21's, 0.8 interval (module notes, step 2).  The local-linear
#: slope is the stiffness averaged with the weight w(u) = int_u^a K(v) v dv / int K v^2 dv; its
#: 10-90 % width is 2 z90 a, z90 the 90 % quantile of w on [-1, 1]:
#: Epanechnikov K -> biweight w, z90 = 0.50673 (from 1/2 + 15/16 (z - 2 z^3 / 3 + z^5 / 5) = 0.9),
#: a = 0.8 / (2 z90) = 0.78938; uniform K -> Epanechnikov w, z90 = 0.60840 (from
#: 1/2 + 3/4 (z - z^3 / 3) = 0.9), a = 0.65746
KERNEL_SUPPORT_PER_INTERVAL = {"epanechnikov": 0.78938, "uniform": 0.65746}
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


def kernel_support(interval: float, kernel: str = "epanechnikov") -> float:
    """Half-support a of the regression window for ``interval`` [m]: the estimate at c reads the samples
    within ``|X - c| < a`` (:data:`KERNEL_SUPPORT_PER_INTERVAL`; 0.158 mm at 0.2 mm, Epanechnikov)."""
    interval = require_positive("kernel_support", "interval", interval, "m")
    kernel = require_choice("kernel_support", "kernel", kernel, KERNELS)
    return KERNEL_SUPPORT_PER_INTERVAL[kernel] * interval


def without_periodic_error(force: ArrayLike, position: ArrayLike, interval: float, *,
                           span: tuple[float, float] | None = None) -> np.ndarray:
    """F^ of one monotonic branch with the periodic reading error removed as ``periodic="auto"`` does [N].

    For a consumer of F^(X) other than the stiffness (the pose's breakpoint fit); same
    assumptions (module notes, step 3), same grid.  A branch shorter than two intervals, or
    without a periodic line, is returned unchanged (as a copy).  ``span`` (lo, hi) [m]: the error
    is removed from the samples within it only, the periods still found on the whole branch
    (:func:`~sensgrip.estimation.periodic_error.remove_periodic_error`).
    """
    owner = "without_periodic_error"
    f = as_signal(owner, "force", force, "N", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, force=f, position=x)
    interval = require_positive(owner, "interval", interval, "m")
    if span is not None:
        lo, hi = require_point(owner, "span", span, "m")
        if not lo < hi:
            raise InputError(f"{owner}: span must be (lo, hi) in m with lo < hi, got {span!r}")
        span = (lo, hi)
    if float(np.ptp(x)) < 2.0 * interval:
        return np.array(f, dtype=float)
    return remove_periodic_error(f, x, interval, min_period=PERIODIC_MIN_PER_INTERVAL * interval,
                                 max_period=PERIODIC_MAX_PER_INTERVAL * interval,
                                 window=PERIODIC_WINDOW_PER_INTERVAL * interval,
                                 step=interval / GRID_STEPS_PER_INTERVAL, span=span)


@dataclass(frozen=True, slots=True, eq=False)
class _BranchGrid:
    """One branch binned on its displacement-uniform grid (step 1), as both the period search and
    the regression read it (a log's analysis used to bin each branch twice, once per step)."""

    w: np.ndarray  # samples per bin [-]
    sf: np.ndarray  # sum of F^ per bin [N]
    origin: float  # X of the grid's first edge [m]
    step: float  # [m]
    centres: np.ndarray  # bin centres relative to the origin [m]
    mean_x: np.ndarray  # mean X - origin per bin, 0 in an empty bin [m]
    mean_f: np.ndarray  # mean F^ per bin, 0 in an empty bin [N]


def _branch_grid(f: np.ndarray, x: np.ndarray, step: float) -> _BranchGrid:
    w, sx, sf, origin = bin_on_grid(x, f, step)
    centres = (np.arange(w.size) + 0.5) * step
    mean_x = np.divide(sx, w, out=np.zeros_like(sx), where=w > 0)
    mean_f = np.divide(sf, w, out=np.zeros_like(sf), where=w > 0)
    return _BranchGrid(w, sf, origin, step, centres, mean_x, mean_f)


def _find_branch_periods(grid: _BranchGrid, interval: float) -> np.ndarray:
    """Step 3's identification on a branch's grid, in the band and window set by ``interval``."""
    return find_periods(grid.centres, grid.mean_f, grid.w > 0, grid.step,
                        min_period=PERIODIC_MIN_PER_INTERVAL * interval,
                        max_period=PERIODIC_MAX_PER_INTERVAL * interval,
                        window=PERIODIC_WINDOW_PER_INTERVAL * interval, mean_x=grid.mean_x)


def _checked_branch(owner: str, force: ArrayLike, position: ArrayLike, interval: float,
                    grid_step: float | None) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(F^ [N], X [m], interval [m], grid step [m]) of one branch, validated."""
    f = as_signal(owner, "force", force, "N", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, force=f, position=x)
    interval = require_positive(owner, "interval", interval, "m")
    step = interval / GRID_STEPS_PER_INTERVAL if grid_step is None else require_positive(owner, "grid_step",
                                                                                          grid_step, "m")
    return f, x, interval, step


def _require_span(owner: str, x: np.ndarray, interval: float, kernel: str, what: str = "the branch") -> None:
    span = float(np.max(x) - np.min(x))
    support = 2.0 * kernel_support(interval, kernel)
    if span < support:
        raise InputError(f"{owner}: {what} spans only {span!r} m, less than the window's support "
                         f"{support!r} m ({support / interval:.3g} x interval = {interval!r} m); use a smaller "
                         "interval or a longer stroke")


def branch_periods(force: ArrayLike, position: ArrayLike, interval: float, *,
                   grid_step: float | None = None) -> np.ndarray:
    """Periods of the position-periodic reading error that one branch shows (module notes, step 3) [m].

    The identification ``local_drive_stiffness(..., periodic="auto")`` runs, on the same grid;
    for pooling the lines of a log's branches (:func:`~sensgrip.estimation.periodic_error.pool_periods`)
    before passing them back as ``periods``.  Empty when the branch shows none.
    """
    f, x, interval, step = _checked_branch("branch_periods", force, position, interval, grid_step)
    return _find_branch_periods(_branch_grid(f, x, step), interval)


def pooled_drive_stiffness(force: ArrayLike, position: ArrayLike, runs: list[tuple[int, int, int]],
                           interval: float) -> tuple[LocalStiffnessResult, ...]:
    """:func:`local_drive_stiffness` of every branch of one log, its periodic lines pooled (module notes, step 3).

    Every pass runs over the same scale, so a line that two branches show
    (:func:`~sensgrip.estimation.periodic_error.confirmed_lines`) is fitted on every branch
    (:func:`~sensgrip.estimation.periodic_error.pool_periods`).  The same results as
    ``local_drive_stiffness(force[a:b], position[a:b], interval, periods=pool_periods(own, lines))``
    with ``own = branch_periods(force[a:b], position[a:b], interval)`` per branch, but each branch
    is binned once for both steps.

    Parameters
    ----------
    force, position : array
        F^ [N] and X [m] per sample of the log.
    runs : list of (int, int, int)
        ``(start, stop, code)`` per branch: samples ``start .. stop - 1``, clamping for code > 0,
        releasing otherwise (:func:`sensgrip.estimation.pose.path_runs`).
    interval : float
        As :func:`local_drive_stiffness` [m].

    Returns
    -------
    tuple of LocalStiffnessResult
        One per run, in order.

    Raises
    ------
    InputError
        As :func:`local_drive_stiffness`, for the log's arrays and for each branch.
    """
    owner = "pooled_drive_stiffness"
    f, x, interval, step = _checked_branch(owner, force, position, interval, None)
    grids = []
    for a, b, _ in runs:
        if b - a < 2:
            raise InputError(f"{owner}: the branch of samples {a}..{b - 1} holds fewer than 2 samples")
        _require_span(owner, x[a:b], interval, "epanechnikov", f"the branch of samples {a}..{b - 1}")
        grids.append(_branch_grid(f[a:b], x[a:b], step))
    found = [_find_branch_periods(g, interval) for g in grids]
    lines = confirmed_lines(found)
    return tuple(_regression(g, interval, "epanechnikov", pool_periods(own, lines),
                             BranchDirection.CLAMPING if code > 0 else BranchDirection.RELEASING)
                 for g, own, (_, _, code) in zip(grids, found, runs, strict=True))


def local_drive_stiffness(force: ArrayLike, position: ArrayLike, interval: float, *,
                          direction: BranchDirection | None = None,
                          grid_step: float | None = None, kernel: str = "epanechnikov",
                          periodic: str = "auto", periods: ArrayLike | None = None) -> LocalStiffnessResult:
    """Drive stiffness of one monotonic branch by kernel-weighted local linear regression (module notes).

    Parameters
    ----------
    force : array
        Actuator force estimate F^ per sample of the branch [N].
    position : array
        Slider position X per sample [m].
    interval : float
        The eq 21 interval this estimate stands beside (thesis: 0.2 mm) [m]: the kernel's support is
        set from it so that a step in the stiffness is spread as eq 21 spreads it over this
        interval (:func:`kernel_support`: 1.58 intervals wide for the Epanechnikov kernel).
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
    periods : array, optional
        With ``periodic="auto"``: the periods to fit [m] instead of those the branch shows alone
        (e.g. pooled over a log's branches, :func:`branch_periods`); each positive and finite,
        empty for none.

    Returns
    -------
    LocalStiffnessResult

    Raises
    ------
    InputError
        On unequal lengths, non-finite samples, a non-positive interval or step, a step above
        interval / 4, or a branch shorter than the kernel's support (2 a).
    """
    owner = "local_drive_stiffness"
    f, x, interval, step = _checked_branch(owner, force, position, interval, grid_step)
    kernel = require_choice(owner, "kernel", kernel, KERNELS)
    periodic = require_choice(owner, "periodic", periodic, PERIODIC_MODES)
    if step > interval / 4.0:
        raise InputError(f"{owner}: grid_step = {step!r} m must be at most interval / 4 = {interval / 4.0!r} m "
                         "(the window needs several bins on each side)")
    if periods is not None:
        if periodic != "auto":
            raise InputError(f"{owner}: periods are fitted with periodic='auto' only, got periodic={periodic!r}")
        periods = np.asarray(periods, dtype=float).ravel()
        if not (np.all(np.isfinite(periods)) and np.all(periods > 0)):
            raise InputError(f"{owner}: periods must be positive finite lengths in metres, got {periods!r}")
    if direction is None:
        direction = BranchDirection.CLAMPING if x[-1] >= x[0] else BranchDirection.RELEASING
    elif not isinstance(direction, BranchDirection):
        raise InputError(f"{owner}: direction must be a BranchDirection, got {direction!r}")
    _require_span(owner, x, interval, kernel)
    grid = _branch_grid(f, x, step)
    if periodic == "auto" and periods is None:
        periods = _find_branch_periods(grid, interval)
    return _regression(grid, interval, kernel, periods if periodic == "auto" else None, direction)


def _regression(grid: _BranchGrid, interval: float, kernel: str, periods: np.ndarray | None,
                direction: BranchDirection) -> LocalStiffnessResult:
    """Steps 3 (the sinusoids of ``periods`` removed; nothing when None or empty), 2 and 4 on a branch's grid."""
    w, sf, step, centres, mean_x = grid.w, grid.sf, grid.step, grid.centres, grid.mean_x
    # bins -half..half; the kernel reaches zero half a bin beyond the outermost, at a = (half + 0.5) step
    half = max(1, int(round(kernel_support(interval, kernel) / step - 0.5)))
    if periods is not None and periods.size:
        sf = sf - w * periodic_part(centres, mean_x, w, grid.mean_f, periods, PERIODIC_WINDOW_PER_INTERVAL * interval)
    # local coordinate: x relative to the grid point, so the sums stay well conditioned.  The sums
    # over the window of m: sum K w (x - c_m)^p and sum K w (x - c_m) f, with
    # x - c_m = (x - c_j) + (c_j - c_m), so each is a correlation of a per-bin row with K(j - m)
    # (c_j - c_m)^r; and the same with K^2 for the sandwich variance below
    d = np.where(w > 0, mean_x - centres, 0.0)  # bin mean relative to its own centre
    # the sums below are formed on F^ less the branch's weighted straight line in X: the local line
    # fits absorb a line exactly (its slope is added back to k; the residuals do not move), while
    # the residual sum of squares, a difference of ~1e4 N^2 sums down to ~1e-4 N^2, keeps far more
    # of its digits (the FFT's round-off is relative to the largest terms of the branch)
    occupied = w > 0
    total = float(np.sum(w))
    x_mean = float(np.sum(w * mean_x)) / total
    f_mean = float(np.sum(sf)) / total
    dx = np.where(occupied, mean_x - x_mean, 0.0)
    sxx_all = float(np.sum(w * dx * dx))
    slope = float(np.sum(sf * dx)) / sxx_all if sxx_all > 0.0 else 0.0
    sf = sf - w * (f_mean + slope * (mean_x - x_mean))
    mean_f = np.divide(sf, w, out=np.zeros_like(sf), where=occupied)
    size = 1 << (w.size + 2 * half - 1).bit_length()  # a power of two >= bins + taps - 1: no wrap-around
    s0, s1, s2, t0, t1, syy_raw, q0, q1, q2, held = _window_sums(
        (w, w * d, w * d * d, sf, sf * d, w * mean_f * mean_f, (w > 0).astype(float)),
        _kernel_spectra(kernel, half, step, size), half, size,
        # (output, ((row, kernel, factor), ...)): the binomial expansion of (x - c_m)^p
        (((0, 0, 1.0),),
         ((1, 0, 1.0), (0, 1, 1.0)),
         ((2, 0, 1.0), (1, 1, 2.0), (0, 2, 1.0)),
         ((3, 0, 1.0),),
         # sum K w (x - c_m) f: per bin, sum over samples of (x_i - c_m) f_i ~ (mean_x - c_m) sum f (bin means)
         ((4, 0, 1.0), (3, 1, 1.0)),
         ((5, 0, 1.0),),
         ((0, 3, 1.0),),
         ((1, 3, 1.0), (0, 4, 1.0)),
         ((2, 3, 1.0), (1, 4, 2.0), (0, 5, 1.0)),
         ((6, 0, 1.0),)))
    s0_safe = np.where(s0 > 0, s0, 1.0)
    sxx = s2 - s1 * s1 / s0_safe
    sxf = t1 - s1 * t0 / s0_safe
    # occupied bins among m .. m + half and m - half .. m: counts, exact from a prefix sum
    count = np.concatenate(([0.0], np.cumsum(w > 0)))
    idx = np.arange(w.size)
    ahead = count[np.minimum(idx + half + 1, w.size)] - count[idx]
    behind = count[idx + 1] - count[np.maximum(idx - half, 0)]
    need = _MIN_HALF_COVERAGE * (half + 1)
    valid = (idx >= half) & (idx < w.size - half) & (ahead >= need) & (behind >= need) & (sxx > 0)
    k_rest = np.where(valid, sxf / np.where(valid, sxx, 1.0), 0.0)
    # slope standard error under independent samples of one variance s^2 (the bin mean of n
    # samples has s^2 / n).  The kernel weights K n are not the inverse variances, so the slope's
    # variance is the sandwich s^2 sum K^2 n (x - xbar)^2 / sxx^2; s^2 from the kernel-weighted
    # residuals of the bin means, sum K n r^2 = s^2 (sum K - 2 K-weighted leverages ~ sum K - 2)
    syy = syy_raw - t0 * t0 / s0_safe
    rss = np.maximum(syy - k_rest * sxf, 0.0)
    k = np.where(valid, slope + k_rest, 0.0)
    xbar = s1 / s0_safe  # kernel-weighted mean of x - c
    spread = np.maximum(q2 - 2.0 * xbar * q1 + xbar * xbar * q0, 0.0)
    s2 = rss / np.maximum(held - 2.0, 1.0)
    sigma = np.sqrt(np.where(valid, s2 * spread / np.where(valid, sxx * sxx, 1.0), 0.0))
    keep = np.flatnonzero(valid)
    return LocalStiffnessResult(x=grid.origin + centres[keep], k=k[keep], sigma=sigma[keep], interval=interval,
                                direction=direction)


@functools.lru_cache(maxsize=16)
def _kernel_spectra(kernel: str, half: int, step: float, size: int) -> np.ndarray:
    """Spectra (length-``size`` real FFT) of the window's weights K(o) (c_j - c_m)^r, r = 0, 1, 2,
    then K(o)^2 (c_j - c_m)^r, over offsets o = -half..half reversed (numpy.convolve's order): the
    same for every branch of a grid (a log's branches share ``size``), so formed once; read-only."""
    offsets = np.arange(-half, half + 1, dtype=float)
    # Epanechnikov on the bin offsets (> 0 across the support), or uniform
    kern = np.ones_like(offsets) if kernel == "uniform" else 1.0 - (offsets / (half + 0.5)) ** 2
    lag = offsets * step  # c_j - c_m
    kern2 = kern * kern
    rows = np.stack([k[::-1] for k in (kern, kern * lag, kern * lag**2, kern2, kern2 * lag, kern2 * lag**2)])
    spectra = np.fft.rfft(rows, size)
    spectra.setflags(write=False)  # shared by every call that hits the cache
    return spectra


def _window_sums(rows: tuple[np.ndarray, ...], kernel_spectra: np.ndarray, half: int, size: int,
                 outputs: tuple[tuple[tuple[int, int, float], ...], ...]) -> tuple[np.ndarray, ...]:
    """Sums over the window about every bin m: per output, ``sum factor sum_o kernel[o] row[m + o]``
    over its (row, kernel, factor) terms, offsets o = -half..half, rows zero beyond the ends; the
    kernels given by their spectra (:func:`_kernel_spectra`, FFT length ``size`` >= bins + 2 half).

    The correlations ``numpy.convolve(row, kernel[::-1], mode="same")`` through one FFT of all
    rows, each output's terms summed before one inverse FFT (17 direct correlations of a branch's
    ~1600 bins with 63 taps cost 2-3 times as much).  The numbers differ from the direct sums by
    round-off only: a few 1e-16 of the rows' and kernels' norms (the module's tests and the analysis
    reference, tests/estimation/test_analyze_reference.py).
    """
    n = rows[0].size
    row_spectra = np.fft.rfft(np.stack(rows), size)
    combined = np.zeros((len(outputs), row_spectra.shape[1]), dtype=complex)
    for out, terms in zip(combined, outputs, strict=True):
        for row, kernel, factor in terms:
            product = row_spectra[row] * kernel_spectra[kernel]
            out += product if factor == 1.0 else factor * product
    return tuple(np.fft.irfft(combined, size)[:, half:half + n])
