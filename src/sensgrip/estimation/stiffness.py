"""Drive stiffness over a finite displacement interval: paper eqs 1 and 21, Figs. 10 and 24.

``K_drive,i = (F_b - F_a) / (X_b - X_a)`` for every sample i, where the samples a and b bracket
sample i so that ``X_b - X_a`` spans the displacement ``interval`` and sample i sits
approximately at its centre (thesis 5.5.6: "The sample at which the drive stiffness is
calculated is approximately the center of the interval").  The force is the actuator force
estimate of eq 19 (:func:`sensgrip.estimation.calibration.estimate_actuator_force`), which is
the force delivered to the gripper, so the guide's own stiffness is not in ``K_drive``.

Endpoints (the exact definition)
--------------------------------
On one monotonic branch (see below), write ``y = s X`` with ``s = +1`` for a clamping branch
(X increasing) and ``s = -1`` for a releasing one, so that y increases, and ``h = interval / 2``.
For sample i:

* ``a`` is the **first** sample of the branch at which y reaches the level ``y_i - h``;
* ``b`` is the **first** sample of the branch at which y reaches the level ``y_i + h``.

"Reaches" means ``y_j >= level - tol`` with ``tol = LEVEL_RTOL * interval`` (1e-9 interval: it
absorbs the rounding of ``y_i +- h`` so that quantised encoder data land on their own level; it
is far below any encoder resolution).  Both endpoints are *first passages*, which keeps the
estimate unbiased on quantised data: each endpoint is the first sample of its quantisation
level, so the quantisation errors at a and b are alike and cancel in ``X_b - X_a``.  (Taking
"the last sample below ``y_i - h``" for a would bias the estimate low by ``q / interval``,
e.g. 2 % for a 1 um encoder and a 0.05 mm interval.)  First passages are found with
``np.searchsorted`` on the running maximum of y, which is non-decreasing even when noise makes
y itself wiggle, so the computation is vectorised and O(n log n).

A sample is **dropped**, never given a NaN, and reported in the result when

* ``edge``: the interval cannot be formed inside the branch: the branch starts above
  ``y_i - h`` (a would be the first sample, which has no crossing before it) or never reaches
  ``y_i + h``;
* ``backtrack``: earlier samples of the branch already reached ``y_i + h``, i.e. the branch has
  moved backwards by more than half the interval at sample i (noise or vibration larger than
  ``h``, or a reversal inside the "branch"): no sample after i can serve as b.

For every kept sample ``a <= i < b`` and ``X_b - X_a`` has the sign of s, so the quotient is
always finite.  Its span ``|X_b - X_a|`` is ``interval`` up to one sampling step (exactly
``interval`` on quantised data when the interval is a multiple of the quantum).  For a force
quadratic in X the quotient is exactly the tangent slope at the interval midpoint
``(X_a + X_b) / 2`` (reported as ``x_centre``); ``x`` reports X at sample i itself.

Outliers: a single sample far *ahead* of the branch (an encoder glitch in the direction of
motion) is the first passage of every level it jumps over, so it becomes an endpoint of those
intervals, and the samples it overtook by more than ``h`` are dropped as backtracks.  A glitch
*behind* the branch only drops itself.  Remove glitches (e.g. a median filter) before calling
if the encoder produces them; nothing here repairs data silently.

Streaming: the centred interval needs the samples up to ``X_i + h``, so an estimate for sample i
is available once the slider has moved another ``h`` (0.1 mm at the thesis's 0.2 mm interval).

Branches
--------
The thesis drives a sine (Experiment 2) and computes the stiffness separately for clamping and
releasing (Fig. 18).  :func:`split_branches` cuts a log at the turning points of a signal with a
hysteresis (a "zig-zag" detector): a turning point is the first sample where the signal attains
its extreme since the previous turning point, confirmed once the signal has moved back by more
than ``hysteresis``.  Pass either

* the **commanded current** (clean, leads the motion; positive current moves +x) with
  ``hysteresis = 0`` (any strict reversal counts) or a small value for a measured current, or
* the **measured position** with a hysteresis above its noise (peak-to-peak; e.g. a few times
  the 1 um resolution of the LM13 encoder, more with magnetic interference, 5.5.6).

No smoothing filter is applied: the hysteresis alone decides, so nothing shifts the turning
points in time.  Adjacent branches share their turning sample, and a wiggle smaller than the
hysteresis at the start or end of the log stays in the first or last branch.

Bandwidth
---------
:func:`stiffness_bandwidth` is ``max(k) - min(k)``, the thesis's "bandwidth" of Fig. 13
(paper III.C: "The drive stiffness bandwidth of interval 0.05, 0.1 and 0.5 mm vary from 242,
95 and 8 N/m sequentially.  This is approximately 120 %, 45 % and 4 % of the mean value").
The reading as a peak-to-peak range (not a +- half-width) is supported by 5.5.6, where a
"bandwidth of 400 N/m" around a mean of about 200 N/m makes the stiffness negative only "for a
short period"; the three percentages agree with each other on a mean of 200-211 N/m
(242 / 1.20 = 202, 95 / 0.45 = 211, 8 / 0.04 = 200).  Note that III.B uses "bandwidth +-0.08 N"
for a half-width, so the thesis is not uniform.  Because max - min is set by the two worst
samples, ``percentiles=ROBUST_PERCENTILES`` gives the 2.5-97.5 percentile range instead.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sensgrip.errors import InputError
from sensgrip.validation import (
    as_signal,
    readonly,
    readonly_index,
    require_integer,
    require_non_negative,
    require_positive,
    require_same_length,
)

__all__ = [
    "LEVEL_RTOL",
    "ROBUST_PERCENTILES",
    "Branch",
    "BranchDirection",
    "DriveStiffnessResult",
    "drive_stiffness",
    "drive_stiffness_by_branch",
    "find_turning_points",
    "split_branches",
    "stiffness_bandwidth",
]

#: tolerance of the level comparisons, relative to the interval [-] (see module notes)
LEVEL_RTOL = 1e-9
#: percentile range of the robust bandwidth, [%]: the central 95 % of the estimates
ROBUST_PERCENTILES: tuple[float, float] = (2.5, 97.5)


class BranchDirection(enum.IntEnum):
    """Direction of a monotonic branch of the slider motion.

    On the thesis rig a positive current pushes the slider towards +x and closes the fingers
    (contacts at increasing X, paper Fig. 11), so increasing X is clamping.
    """

    CLAMPING = 1  #: X (or the commanded current) increasing
    RELEASING = -1  #: X (or the commanded current) decreasing


@dataclass(frozen=True, slots=True)
class Branch:
    """One monotonic segment of a log: samples ``start <= j < stop``.

    Parameters
    ----------
    start : int
        First sample (a turning point or 0).
    stop : int
        One past the last sample (the next turning point + 1, or the log length); at least
        ``start + 2``.
    direction : BranchDirection
        Clamping (increasing) or releasing (decreasing).
    """

    start: int
    stop: int
    direction: BranchDirection

    def __post_init__(self) -> None:
        for name in ("start", "stop"):
            object.__setattr__(self, name, require_integer("Branch", name, getattr(self, name)))
        if self.start < 0 or self.stop < self.start + 2:
            raise InputError(
                f"Branch: need 0 <= start and stop >= start + 2 (two samples at least), got start={self.start}, "
                f"stop={self.stop}"
            )
        try:
            object.__setattr__(self, "direction", BranchDirection(self.direction))
        except ValueError:
            raise InputError(
                f"Branch: direction must be +1 (CLAMPING) or -1 (RELEASING), got {self.direction!r}"
            ) from None

    @property
    def slice(self) -> slice:
        """``slice(start, stop)`` for indexing arrays of the log."""
        return slice(self.start, self.stop)

    @property
    def n_samples(self) -> int:
        """Number of samples in the branch."""
        return self.stop - self.start


def find_turning_points(signal: ArrayLike, hysteresis: float) -> np.ndarray:
    """Indices of the turning points of ``signal`` with a hysteresis (zig-zag detector).

    A turning point is the first sample at which the signal attains its maximum (or minimum)
    since the previous turning point, confirmed once the signal has moved back from it by more
    than ``hysteresis``.  Reversals of ``hysteresis`` or less are ignored.

    Parameters
    ----------
    signal : array
        Samples, 1-D [any unit].
    hysteresis : float
        Reversal that confirms a turning point, >= 0 [unit of the signal]; 0 confirms any strict
        reversal.

    Returns
    -------
    numpy.ndarray
        Sorted int64 indices, each in ``1 .. n - 2``; empty when the signal has no confirmed
        reversal.

    Raises
    ------
    InputError
        If the signal is not 1-D and finite with at least 2 samples, or ``hysteresis`` < 0.
    """
    owner = "find_turning_points"
    y = as_signal(owner, "signal", signal, "-", min_samples=2)
    h = require_non_negative(owner, "hysteresis", hysteresis, "unit of the signal")
    turns, _ = _zigzag(y, h)
    return readonly_index(np.asarray(turns, dtype=np.int64))


#: first block of samples searched for the next turning point [-]; doubled while none is found,
#: so a branch of any length costs O(length) in a few numpy passes
_ZIGZAG_BLOCK = 4096


def _zigzag(y: np.ndarray, h: float) -> tuple[list[int], int]:
    """Return (turning points, initial direction +1/-1, or 0 if the signal never moves > h).

    The sample-by-sample rule of :func:`find_turning_points` evaluated block-wise with numpy: on a
    rising stretch the extreme is the running maximum (``numpy.maximum.accumulate``, carried over
    from the block before), the turn is confirmed at the first sample more than ``h`` below it,
    and the turning point is the first sample that attained that maximum (a later equal sample
    does not move it); falling likewise.  The comparisons are the loop's own (``ext - v > h`` on
    the same floats), so the turning points are identical; only the bookkeeping is vectorised.
    """
    n = y.size
    # phase 0: the first move by more than h from the range seen so far fixes the initial
    # direction; the extreme is then the current sample (every earlier sample lies within h of
    # the opposite extreme)
    hi = lo = float(y[0])
    pos, block = 1, _ZIGZAG_BLOCK
    direction, ext_i = 0, -1
    while pos < n:
        seg = y[pos:pos + block]
        run_hi = np.maximum(np.maximum.accumulate(seg), hi)
        run_lo = np.minimum(np.minimum.accumulate(seg), lo)
        up, down = seg - run_lo > h, run_hi - seg > h
        either = up | down
        k = int(np.argmax(either))
        if either[k]:
            direction, ext_i = (1 if up[k] else -1), pos + k
            break
        hi, lo = float(run_hi[-1]), float(run_lo[-1])
        pos, block = pos + seg.size, 2 * block
    if direction == 0:
        return [], 0
    first_direction = direction
    turns: list[int] = []
    while True:
        ext, pos, block = float(y[ext_i]), ext_i + 1, _ZIGZAG_BLOCK
        found = False
        while pos < n:
            seg = y[pos:pos + block]
            if direction > 0:
                run = np.maximum(np.maximum.accumulate(seg), ext)
                reversal = run - seg > h
            else:
                run = np.minimum(np.minimum.accumulate(seg), ext)
                reversal = seg - run > h
            k = int(np.argmax(reversal))
            stop = k if reversal[k] else seg.size  # samples before the confirming one (or the block)
            if stop and run[stop - 1] != ext:  # a new extreme in this block: its first sample
                ext = float(run[stop - 1])
                ext_i = pos + int(np.argmax(seg[:stop] == ext))
            if reversal[k]:
                turns.append(ext_i)
                direction, ext_i, found = -direction, pos + k, True
                break
            pos, block = pos + seg.size, 2 * block
        if not found:
            return turns, first_direction


def split_branches(signal: ArrayLike, hysteresis: float) -> tuple[Branch, ...]:
    """Split a log into monotonic clamping / releasing branches at the signal's turning points.

    Parameters
    ----------
    signal : array
        The commanded current [A] (positive current moves +x) or the measured slider position
        [m], 1-D.
    hysteresis : float
        Reversal that confirms a turning point, >= 0 [unit of the signal]: 0 for a clean
        command, above the peak-to-peak noise for a measured position.

    Returns
    -------
    tuple of Branch
        Consecutive branches covering the whole log, alternating in direction; adjacent branches
        share their turning sample.

    Raises
    ------
    InputError
        If the signal never moves by more than ``hysteresis`` (no direction can be told), or as
        :func:`find_turning_points`.
    """
    owner = "split_branches"
    y = as_signal(owner, "signal", signal, "-", min_samples=2)
    h = require_non_negative(owner, "hysteresis", hysteresis, "unit of the signal")
    turns, direction = _zigzag(y, h)
    if direction == 0:
        raise InputError(
            f"{owner}: the signal spans only {float(np.ptp(y))!r} (max - min), not more than hysteresis = {h!r}: "
            "no motion, so no branch direction can be told"
        )
    bounds = [0, *turns, y.size - 1]
    branches = []
    for k in range(len(bounds) - 1):
        branches.append(Branch(bounds[k], bounds[k + 1] + 1, BranchDirection(direction)))
        direction = -direction
    return tuple(branches)


@dataclass(frozen=True, slots=True, eq=False)
class DriveStiffnessResult:
    """Finite-interval drive stiffness of one branch (:func:`drive_stiffness`).

    All per-estimate arrays have one entry per kept sample, in sample order.  Indices refer to
    the arrays passed in (for :func:`drive_stiffness_by_branch`: to the whole log).

    Parameters
    ----------
    interval : float
        Displacement interval [m].
    direction : BranchDirection
        Direction of the branch.
    index : numpy.ndarray
        Sample i of each estimate (int64).
    index_a, index_b : numpy.ndarray
        Endpoints a and b of each interval (int64), ``a <= i < b``.
    x : numpy.ndarray
        Position X_i at sample i [m].
    x_centre : numpy.ndarray
        Midpoint ``(X_a + X_b) / 2`` of the interval [m].
    x_span : numpy.ndarray
        ``|X_b - X_a|`` [m], ``interval`` up to one sampling step.
    k : numpy.ndarray
        ``(F_b - F_a) / (X_b - X_a)`` [N/m].
    dropped_edge : numpy.ndarray
        Samples whose interval leaves the branch (int64).
    dropped_backtrack : numpy.ndarray
        Samples after which the branch had already passed ``X_i + s interval/2`` (int64).
    n_samples : int
        Samples in the branch (kept + dropped).
    t : numpy.ndarray or None
        Time of sample i [s], when times were given.
    """

    interval: float
    direction: BranchDirection
    index: np.ndarray
    index_a: np.ndarray
    index_b: np.ndarray
    x: np.ndarray
    x_centre: np.ndarray
    x_span: np.ndarray
    k: np.ndarray
    dropped_edge: np.ndarray
    dropped_backtrack: np.ndarray
    n_samples: int
    t: np.ndarray | None = None

    def __post_init__(self) -> None:
        owner = "DriveStiffnessResult"
        require_positive(owner, "interval", self.interval, "m")
        object.__setattr__(self, "direction", _direction(owner, self.direction))
        for name in ("index", "index_a", "index_b", "dropped_edge", "dropped_backtrack"):
            object.__setattr__(self, name, readonly_index(getattr(self, name)))
        for name in ("x", "x_centre", "x_span", "k"):
            object.__setattr__(self, name, readonly(getattr(self, name)))
        if self.t is not None:
            object.__setattr__(self, "t", readonly(self.t))
        n = self.index.size
        for name in ("index_a", "index_b", "x", "x_centre", "x_span", "k", *(("t",) if self.t is not None else ())):
            arr = getattr(self, name)
            if arr.shape != (n,):
                raise InputError(f"{owner}: {name} must have shape ({n},) like index, got {arr.shape}")
        if not np.all(np.isfinite(self.k)):
            raise InputError(f"{owner}: k must be finite everywhere (drop samples instead of storing NaN)")
        if n and not (np.all(self.index_a <= self.index) and np.all(self.index < self.index_b)):
            raise InputError(f"{owner}: every estimate needs index_a <= index < index_b")
        if n + self.dropped_edge.size + self.dropped_backtrack.size != self.n_samples:
            raise InputError(
                f"{owner}: kept ({n}) + dropped ({self.dropped_edge.size} edge, {self.dropped_backtrack.size} "
                f"backtrack) must equal n_samples = {self.n_samples}"
            )

    @property
    def n_valid(self) -> int:
        """Number of kept estimates."""
        return int(self.index.size)

    @property
    def dropped(self) -> np.ndarray:
        """All dropped samples, sorted (int64)."""
        return np.sort(np.concatenate([self.dropped_edge, self.dropped_backtrack]))

    def __repr__(self) -> str:
        k = f", k in [{float(self.k.min()):.4g}, {float(self.k.max()):.4g}] N/m" if self.n_valid else ""
        return (
            f"DriveStiffnessResult({self.direction.name}, interval={self.interval:.4g} m, {self.n_valid} of "
            f"{self.n_samples} samples kept{k}; dropped {self.dropped_edge.size} edge, "
            f"{self.dropped_backtrack.size} backtrack)"
        )


def _direction(owner: str, direction: object) -> BranchDirection:
    try:
        return BranchDirection(direction)
    except ValueError:
        raise InputError(
            f"{owner}: direction must be BranchDirection.CLAMPING (+1), RELEASING (-1) or None (infer), "
            f"got {direction!r}"
        ) from None


def _infer_direction(owner: str, x: np.ndarray) -> BranchDirection:
    travel = float(x[-1] - x[0])
    span = float(np.max(x) - np.min(x))
    if span == 0.0:
        raise InputError(f"{owner}: position is constant ({float(x[0])!r} m): no stiffness without motion")
    if abs(travel) < 0.5 * span:
        raise InputError(
            f"{owner}: position is not one monotonic branch: it spans {span!r} m but ends only {travel!r} m from "
            "where it started (a clamping and a releasing stroke?); split it with split_branches() and use "
            "drive_stiffness_by_branch(), or pass direction="
        )
    return BranchDirection.CLAMPING if travel > 0 else BranchDirection.RELEASING


def _stiffness_core(f: np.ndarray, x: np.ndarray, interval: float, direction: BranchDirection,
                    time: np.ndarray | None, base: int) -> DriveStiffnessResult:
    """The vectorised endpoint search on one branch (validated inputs); indices offset by ``base``."""
    n = x.size
    y = x * float(direction)  # increasing along the branch; exact (sign flip)
    envelope = np.maximum.accumulate(y)
    half = 0.5 * interval
    tol = LEVEL_RTOL * interval
    a = np.searchsorted(envelope, y - half - tol, side="left")
    b = np.searchsorted(envelope, y + half - tol, side="left")
    i = np.arange(n)
    edge = (a < 1) | (b > n - 1)
    backtrack = ~edge & (b <= i)
    keep = ~(edge | backtrack)
    ii, aa, bb = i[keep], a[keep], b[keep]
    dx = x[bb] - x[aa]
    k = (f[bb] - f[aa]) / dx
    return DriveStiffnessResult(
        interval=interval,
        direction=direction,
        index=ii + base,
        index_a=aa + base,
        index_b=bb + base,
        x=x[ii],
        x_centre=0.5 * (x[aa] + x[bb]),
        x_span=np.abs(dx),
        k=k,
        dropped_edge=i[edge] + base,
        dropped_backtrack=i[backtrack] + base,
        n_samples=n,
        t=None if time is None else time[ii],
    )


def _validate(owner: str, force: ArrayLike, position: ArrayLike, interval: float,
              time: ArrayLike | None) -> tuple[np.ndarray, np.ndarray, float, np.ndarray | None]:
    f = as_signal(owner, "force", force, "N", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, force=f, position=x)
    interval = require_positive(owner, "interval", interval, "m")
    t = None
    if time is not None:
        t = as_signal(owner, "time", time, "s", min_samples=2)
        require_same_length(owner, force=f, time=t)
    return f, x, interval, t


def drive_stiffness(force: ArrayLike, position: ArrayLike, interval: float, *,
                    direction: BranchDirection | int | None = None,
                    time: ArrayLike | None = None) -> DriveStiffnessResult:
    """Finite-interval drive stiffness of one monotonic branch, eqs 1 / 21.

    Parameters
    ----------
    force : array
        Actuator force per sample, 1-D [N] (eq 19 estimate).
    position : array
        Slider position per sample, same length [m].
    interval : float
        Displacement interval ``X_b - X_a`` [m] (thesis: 0.05, 0.1, 0.5 mm in Fig. 13; 0.2 mm
        chosen in 5.5.6).
    direction : BranchDirection or int, optional
        Branch direction; ``None`` infers it from the net travel and refuses a log whose net
        travel is less than half its span (a reversal: use :func:`split_branches`).
    time : array, optional
        Sample times, same length [s]; copied to ``result.t`` for the kept samples.

    Returns
    -------
    DriveStiffnessResult
        Kept estimates with their endpoints, and the dropped samples by reason (module notes).

    Raises
    ------
    InputError
        On bad arrays (length, NaN), a non-positive interval, a constant or non-monotonic
        position with ``direction=None``, or a branch that spans less than the interval.
    """
    owner = "drive_stiffness"
    f, x, interval, t = _validate(owner, force, position, interval, time)
    d = _infer_direction(owner, x) if direction is None else _direction(owner, direction)
    span = float(np.max(x) - np.min(x))
    if span < interval:
        raise InputError(
            f"{owner}: the branch spans only {span!r} m, less than interval = {interval!r} m: no interval can be "
            "formed; use a smaller interval or a longer stroke"
        )
    return _stiffness_core(f, x, interval, d, t, 0)


def drive_stiffness_by_branch(force: ArrayLike, position: ArrayLike, interval: float,
                              branches: tuple[Branch, ...] | list[Branch], *,
                              time: ArrayLike | None = None) -> tuple[DriveStiffnessResult, ...]:
    """:func:`drive_stiffness` on each branch of a whole log (e.g. from :func:`split_branches`).

    Each branch uses its own ``direction``; indices in the results refer to the whole log.  A
    branch that spans less than the interval gives a result with every sample dropped as
    ``edge`` instead of raising, so one short tail does not hide the other branches.

    Parameters
    ----------
    force, position, interval, time
        As in :func:`drive_stiffness`, for the whole log.
    branches : sequence of Branch
        Segments of the log.

    Returns
    -------
    tuple of DriveStiffnessResult
        One per branch, in the order given.

    Raises
    ------
    InputError
        On bad arrays, or a branch that reaches beyond the log.
    """
    owner = "drive_stiffness_by_branch"
    f, x, interval, t = _validate(owner, force, position, interval, time)
    results = []
    for number, br in enumerate(branches):
        if not isinstance(br, Branch):
            raise InputError(f"{owner}: branches[{number}] must be a Branch, got {type(br).__name__}")
        if br.stop > x.size:
            raise InputError(f"{owner}: branches[{number}] ends at sample {br.stop} but the log has {x.size} samples")
        s = br.slice
        results.append(_stiffness_core(f[s], x[s], interval, br.direction, None if t is None else t[s], br.start))
    return tuple(results)


def stiffness_bandwidth(k: ArrayLike, *, percentiles: tuple[float, float] | None = None) -> float:
    """Spread of drive-stiffness estimates: ``max - min``, the "bandwidth" of paper Fig. 13 [N/m].

    Parameters
    ----------
    k : array
        Drive-stiffness estimates, 1-D, at least 2 [N/m] (e.g. ``result.k``).
    percentiles : (float, float), optional
        ``(low, high)`` in percent for a robust range ``P_high - P_low`` (numpy's linear
        interpolation), e.g. :data:`ROBUST_PERCENTILES` = (2.5, 97.5).  ``None`` (default) gives
        the thesis's max - min.

    Returns
    -------
    float
        The bandwidth [N/m]; divide by ``np.mean(k)`` for the thesis's percentages.

    Raises
    ------
    InputError
        If ``k`` has fewer than 2 values or NaN, or the percentiles are not ``0 <= low < high <= 100``.
    """
    owner = "stiffness_bandwidth"
    values = as_signal(owner, "k", k, "N/m", min_samples=2)
    if percentiles is None:
        return float(np.max(values) - np.min(values))
    try:
        low, high = (float(p) for p in percentiles)
    except (TypeError, ValueError):
        raise InputError(f"{owner}: percentiles must be a pair (low, high) in percent, got {percentiles!r}") from None
    if not (0.0 <= low < high <= 100.0):
        raise InputError(f"{owner}: percentiles must satisfy 0 <= low < high <= 100 [%], got {percentiles!r}")
    p_low, p_high = np.percentile(values, [low, high])
    return float(p_high - p_low)
