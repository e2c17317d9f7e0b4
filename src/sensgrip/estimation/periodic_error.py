"""A position-periodic disturbance of F^(X), identified from the log itself and removed.

Why
---
The slider position is read by a magnetic encoder, and the coil's field disturbs it (thesis
5.5.4, 5.5.6 and the Discussion: "a repetitive fluctuation on the displacement").  A reading
error ``e`` that repeats with position enters the pairs (X, F^) twice: X is off by ``e``, and
F^ (eq 19, which holds the guide term ``-K X``) is off by ``-K e``; along a path the pair
therefore deviates from the smooth force curve by ``-(k_drive + K) e(X)`` to first order.  That
deviation is periodic in X with an amplitude that changes only slowly along the stroke (with
the current and the drive stiffness).  A finite difference over 0.2 mm (eq 21), or any
non-negative window spanning 0.2 mm, cannot suppress a component of period ~0.25 mm: its
slope survives the averaging.  It has to be identified and subtracted.

What this module assumes (and why it is legitimate on a real rig)
------------------------------------------------------------------
* The disturbance is a sum of a few sinusoids **in position** whose periods are the same all
  along the branch.  On a real encoder a scale- or head-related error is tied to the magnetic
  scale, so it repeats with position, not with time; its periods are *not* given here but
  found in the data: the strongest narrow peaks of the periodogram (on the displacement-uniform
  grid) of the force's deviation from its 1 mm moving trend (stretches where that deviation is
  far above its median, the bumps a contact kink leaves, shrunk first), with periods between
  ``min_period`` and ``max_period`` and power at least :data:`PEAK_POWER_RATIO` times the
  median power around them (a *line*: a kink's smooth spectrum has none); then the harmonics
  and sub-harmonics of those lines at the weaker :data:`HARMONIC_POWER_RATIO` (an error tied to
  a scale pitch repeats with it, and only a handful of frequencies are tried).  A line must
  also be *narrow* (:data:`LINE_SHOULDER_RATIO`): 1.5 main-lobe half-widths beside its top the
  periodogram must have fallen below 0.4 of it, as a sinusoid's does (drifting amplitude
  included), while the broad bumps that the moving trend's side lobes leave on a steep force
  spectrum (a kink, the amplifier's low-gain error near 0 V) do not.  On the twin's 90 mm logs
  such bumps near 0.4 mm were taken for lines on most seeds and their sinusoids fitted to those
  force features, up to ~9 N/m of slope error there (the local stiffness's noise against a
  noise-free reference, 20 seeds, former kernel: 1.23 N/m median, 2.78 worst; 0.41 / 0.53 with
  this test; benchmarks/estimation_figures.py).  A
  log without such a disturbance gives no line and is left unchanged; a false line at the
  weaker level fits noise-sized sinusoids and costs little.
* Known limit: on *noise-free* data a contact kink can still pass the line test with narrow
  side-lobe peaks (the moving box trend's spectral zeros), and a few mN are then fitted around the
  kink (4 mN at an 800 N/m kink in the tests); the transition width is unchanged (the
  benchmark's widening row and the tests), and on measured data the noise floor hides those
  side lobes.  A Gaussian trend (no zeros) was tried and lost more than it gained.  Conversely a
  strong kink in a short branch can hide a weak line (a 2 mN ripple beside an 800 N/m kink on a
  6 mm branch is not found): the removal then does nothing, which is the plain regression.
* The amplitude and phase of each sinusoid may drift slowly: they are fitted in a sliding
  window of ``window`` (default 1 mm, two or more periods of every component) jointly with a
  local cubic trend, so the trend (the contact physics, which is not periodic) and the
  periodic part compete in one least-squares fit; the fitted coefficients are interpolated
  between window centres spaced ``window / 10`` apart.  A window the cubic cannot follow (its
  residual rms above :data:`MISFIT_RATIO` times the branch's median: a contact kink, a sharp
  force error) would lend part of that feature to the sinusoids; its coefficients are taken
  from the fitted windows beside it instead (interpolated).  Windows that only graze a kink
  still fit: just before an 800 N/m kink under a 3 um ripple the stiffness keeps ~4 N/m of
  error there (the plain regression: 22 N/m; without the guard: 17 N/m; tests).
* Nothing depends on the twin's numbers: neither the periods, nor the amplitudes, nor their
  dependence on the current, nor the phases.  What the method cannot separate is a *real*
  stiffness ripple that is itself periodic in X over the whole stroke with a period in the
  band; a gripper's contact mechanics has no such ripple (its stiffness changes at a few
  contact events), so on a gripper this is the encoder.

Cost: one FFT of the branch's grid and a small least-squares solve per window centre, all
vectorised (no per-sample loop).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.lib.stride_tricks import as_strided

from sensgrip.errors import InputError
from sensgrip.validation import require_integer, require_positive

__all__ = ["HARMONIC_POWER_RATIO", "LINE_SHOULDER_RATIO", "MAX_COMPONENTS", "MISFIT_RATIO", "PEAK_POWER_RATIO",
           "POOL_RTOL", "bin_on_grid", "confirmed_lines", "find_periods", "lag1_autocorrelation", "median",
           "periodic_part", "pool_periods", "remove_periodic_error"]

#: most sinusoids identified per branch [-]: the twin and the thesis show two (0.125, 0.25 mm);
#: four leaves room for other harmonics without fitting the noise
MAX_COMPONENTS = 6
#: periodogram peak / local median power that counts as a line anywhere in the band [-]: for white
#: noise the periodogram is exponential, a bin exceeds 20x its median with probability
#: exp(-20 ln 2) ~ 1e-6, small against the ~1e3 frequencies of a band (white-noise branches of
#: 8 mm: largest 7-14x over 10 seeds; the twin's 0.125 mm line: 300-460x)
PEAK_POWER_RATIO = 20.0
#: the same for a harmonic or sub-harmonic of a line found [-]: a few frequencies tried, P ~ 3 % each
HARMONIC_POWER_RATIO = 5.0
#: a line is narrow [-]: the periodogram 1.5 main-lobe half-widths (3 / span) either side of a peak
#: must be below this share of the peak.  A sinusoid of constant period puts only the Hann side-lobe
#: level there (~1e-3); its amplitude drifting along the stroke raises that (the twin's lines, whose
#: amplitude follows |I|: 0.03-0.24 over 20 seeds); the broad bumps the moving trend's side lobes
#: leave on a steep kink or force-error spectrum stand as high beside their top (0.47-1.2 on the
#: same logs) and were taken for lines at periods near 0.4 mm before this test
LINE_SHOULDER_RATIO = 0.4
#: window residual rms / the branch's median above which a sliding-fit window counts as not fitted
#: [-]: on a smooth stretch the rms of a window of ~200 bins scatters by ~5 %, so 3x is a feature
#: the cubic trend cannot follow (a contact kink: 10-100x), never chance
MISFIT_RATIO = 3.0
#: (m, q): frequencies f m / q tried beside a line of frequency f
_RELATED = ((1, 2), (2, 1), (3, 2), (2, 3), (1, 3), (3, 1))
#: zero padding of the periodogram [-]: frequency resolution 1/(8 span) before interpolation
_PAD = 8
#: least whole periods of a component in the branch [-]: fewer cannot be told from a trend
_MIN_CYCLES = 4.0
#: residual / force below which the residual is rounding, not a disturbance [-]
_ROUNDOFF = 1e-9
#: local rms of the detrended force, in branch medians, above which a stretch is shrunk [-]
_BUMP = 3.0
#: candidate peaks examined per component sought [-]
_TRIES_PER_COMPONENT = 3
#: neighbourhood of a peak whose median power is its floor, a factor in frequency [-]
_LOCAL_BAND = 1.4
#: relative difference below which two branches' periods are one line [-]: a branch of span S
#: resolves a period P to ~P^2 / (8 S) with the padded, interpolated periodogram (0.25 mm on a
#: 3.6 mm branch: ~0.9 %); the twin's lines found on two branches of one log agree to 0.3 %
POOL_RTOL = 0.02


def median(values: np.ndarray) -> float:
    """``numpy.median`` of a 1-D float array without NaNs, the same number (the middle order
    statistic, or the mean of the two middle ones) at a fifth of its call overhead: the pose and
    periodic searches take thousands of medians of short arrays per long log."""
    return _median_of_fresh(values.copy())  # the caller's array is left as it was


#: a normal's standard deviation per median absolute deviation, 1 / Phi^-1(3/4) [-] (the robust
#: spreads of the pose search and of the current reading's noise, calibration_file)
MAD_TO_SIGMA = 1.482602218505602


def lag1_autocorrelation(r: np.ndarray) -> float:
    """Lag-1 autocorrelation of residuals ``r``, within [0, 0.95] [-]: the variance inflation
    ``(1 + r) / (1 - r)`` of neighbouring bins' shared slow errors (encoder ripple, amplifier gain
    pattern); a negative one inflates nothing, 0.95 caps the inflation at 39x; 0 for fewer than 3."""
    if r.size < 3:
        return 0.0
    d = r - r.mean()
    den = float(d @ d)
    return 0.0 if den == 0.0 else float(np.clip((d[1:] @ d[:-1]) / den, 0.0, 0.95))


def robust_sigma(values: np.ndarray) -> float:
    """``MAD_TO_SIGMA`` times the median absolute deviation of ``values`` about their median."""
    return MAD_TO_SIGMA * median(np.abs(values - median(values)))


def _median_of_fresh(values: np.ndarray) -> float:
    """:func:`median` of an array the caller no longer needs (it is partitioned in place)."""
    n = values.size
    h = n // 2
    if n % 2:
        values.partition(h)
        return float(values[h])
    values.partition((h - 1, h))
    return float((values[h - 1] + values[h]) / 2.0)


def bin_on_grid(x: np.ndarray, f: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Counts, sum (X - origin) and sum F per grid bin of width ``step`` [m], and the grid origin [m]."""
    origin = float(np.min(x))
    rel = x - origin  # once for the bins and their sums
    idx = np.floor(rel / step).astype(np.int64)
    n_bins = int(idx.max()) + 1
    w = np.bincount(idx, minlength=n_bins).astype(float)
    sx = np.bincount(idx, weights=rel, minlength=n_bins)
    sf = np.bincount(idx, weights=f, minlength=n_bins)
    return w, sx, sf, origin


def _fill(values: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    """Values of the empty bins interpolated from the occupied ones."""
    if occupied.all():
        return values  # what the interpolation at its own nodes returns (a branch without gaps)
    idx = np.arange(values.size)
    return np.interp(idx, idx[occupied], values[occupied])


def _moving_trend(f: np.ndarray, half: int) -> np.ndarray:
    """Triangular moving average over 2 * half + 1 bins (a line passes unchanged; edges reflected)."""
    box = np.ones(half + 1) / (half + 1)
    tri = np.convolve(box, box)
    pad = tri.size // 2
    # numpy.pad(f, pad, mode="reflect", reflect_type="odd") written out (pad < f.size here: the
    # same numbers, 2 f_edge - f mirrored, without pad's general-case machinery)
    ext = np.concatenate((2.0 * f[0] - f[pad:0:-1], f, 2.0 * f[-1] - f[-2:-pad - 2:-1]))
    return np.convolve(ext, tri, mode="valid")


def _gradient(f: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``numpy.gradient(f, x)`` of 1-D arrays (at least 2 samples): the same formulas (second order
    inside on the uneven spacing, first order at the ends), without its general-case overhead."""
    dx = np.diff(x)
    out = np.empty_like(f)
    if f.size > 2:
        dx1, dx2 = dx[:-1], dx[1:]
        a = -(dx2) / (dx1 * (dx1 + dx2))
        b = (dx2 - dx1) / (dx1 * dx2)
        c = dx1 / (dx2 * (dx1 + dx2))
        out[1:-1] = a * f[:-2] + b * f[1:-1] + c * f[2:]
    out[0] = (f[1] - f[0]) / dx[0]
    out[-1] = (f[-1] - f[-2]) / dx[-1]
    return out


def find_periods(centres: np.ndarray, mean_f: np.ndarray, occupied: np.ndarray, step: float, *,
                 min_period: float, max_period: float, window: float,
                 max_components: int = MAX_COMPONENTS, mean_x: np.ndarray | None = None) -> np.ndarray:
    """Periods of the position-periodic disturbance of F^ on a displacement-uniform grid (module notes).

    Parameters
    ----------
    centres : numpy.ndarray
        Grid positions [m], uniform with spacing ``step``.
    mean_f : numpy.ndarray
        Mean F^ per bin [N] (any value in empty bins).
    occupied : numpy.ndarray
        Bool per bin, True where the bin holds samples.
    step : float
        Grid step [m].
    min_period, max_period : float
        Band searched [m].
    window : float
        Width of the moving trend removed before the spectral analysis [m].
    max_components : int
        Most periods returned.
    mean_x : numpy.ndarray, optional
        Mean X per bin [m]; when given, each bin's F is moved to its centre along the local slope.

    Returns
    -------
    numpy.ndarray
        Periods found [m], strongest first; empty when none stands out.
    """
    owner = "find_periods"
    require_positive(owner, "step", step, "m")
    lo = require_positive(owner, "min_period", min_period, "m")
    hi = require_positive(owner, "max_period", max_period, "m")
    if lo >= hi:
        raise InputError(f"{owner}: min_period = {lo!r} m must be below max_period = {hi!r} m")
    max_components = require_integer(owner, "max_components", max_components)
    n = mean_f.size
    span = n * step
    if occupied.sum() < 8 or span < _MIN_CYCLES * lo:
        return np.empty(0)
    f = _fill(mean_f, occupied)
    if mean_x is not None:
        # a bin's mean lies off its centre by the sampling pattern: move F to the centre along
        # the local slope, or that pattern (periodic when the sampling beats with the grid) is a "peak"
        xf = np.where(occupied, mean_x, centres)
        f = f - _gradient(f, xf) * (xf - centres)
    half = max(1, int(round(0.25 * window / step)))  # two boxes of window / 2: triangular window of `window`
    # a branch shorter than the box: np.convolve(mode="same") would return the box's length
    half = min(half, (n - 1) // 2)
    r = f - _moving_trend(f, half)
    if float(np.max(np.abs(r))) <= _ROUNDOFF * float(np.max(np.abs(f))):
        return np.empty(0)  # a smooth force to float resolution: its "spectrum" is rounding
    # a kink (a contact) leaves a local bump in r far above the ripple; its broad spectrum would
    # pull the lines: bins whose local rms exceeds _BUMP times the branch's median are shrunk
    box = np.ones(2 * half + 1)
    # the bins each box sum holds (the box clipped at the ends): whole numbers, the same as the box
    # convolved with ones, without that second convolution
    idx = np.arange(n)
    held = (np.minimum(idx, half) + np.minimum(n - 1 - idx, half) + 1).astype(float)
    env = np.sqrt(np.convolve(r * r, box, mode="same") / held)
    level = _BUMP * median(env)
    r = r * np.minimum(1.0, (level / np.maximum(env, 1e-300)) ** 2) * np.hanning(n)
    n_fft = _PAD * (1 << int(np.ceil(np.log2(n))))
    power = np.abs(np.fft.rfft(r, n_fft)) ** 2
    freq = np.fft.rfftfreq(n_fft, d=step)  # [1/m]
    band = (freq >= 1.0 / hi) & (freq <= 1.0 / lo) & (freq >= _MIN_CYCLES / span)
    if np.count_nonzero(band) < 8:
        return np.empty(0)
    lobe = 2.0 / span  # half-width of the Hann window's main lobe [1/m]
    df = freq[1] - freq[0]
    # freq is increasing, so every frequency set below is an index range found by bisection, and
    # the searches run on the band's slice (a fifth of the spectrum): the same sets as the
    # element-wise masks over the whole spectrum, at a fraction of the cost per branch
    kb0, kb1 = int(np.argmax(band)), int(band.size - np.argmax(band[::-1]))  # band is one run

    def ratio(j: int) -> float:
        # a line, not a slope: the peak must stand above the *local* floor (the spectrum within a
        # factor _LOCAL_BAND of its frequency, its own lobes left out); a kink's smooth spectrum
        # (contact onsets on noise-free data) has no such peak however low the noise is
        fj = freq[j]
        # (the ndarray methods: np.searchsorted's dispatch costs as much as the search here)
        a = int(freq.searchsorted(fj / _LOCAL_BAND, side="left"))
        b = int(freq.searchsorted(fj * _LOCAL_BAND, side="right"))
        d = freq[a:b] - fj  # increasing: |d| > 3 lobe is a prefix and a suffix
        c1 = int(d.searchsorted(-3.0 * lobe, side="left"))
        c2 = int(d.searchsorted(3.0 * lobe, side="right"))
        if c1 + (b - a - c2) < 8:
            return 0.0
        return float(power[j] / max(_median_of_fresh(np.concatenate((power[a:a + c1], power[a + c2:b]))), 1e-300))

    def refined(j: int) -> float:
        # the vertex of the parabola through the log powers, only at a local maximum (then within
        # half a bin); a harmonic's bin taken next to a target need not be one, and there a nearly
        # flat triple put the vertex tens of bins away, once at a negative frequency (seed 12, a
        # symmetric-finger 92 mm grasp: a period of -78 um reached the stiffness fit)
        a, b, c = np.log(np.maximum(power[j - 1:j + 2], 1e-300))
        denom = a - 2.0 * b + c
        shift = 0.5 * (a - c) / denom if denom < 0 and b >= a and b >= c else 0.0
        return float(freq[j] + shift * df)

    def shoulders(js: np.ndarray) -> np.ndarray:
        # power 1.5 main-lobe half-widths either side of each peak in js, relative to the peak [-]:
        # all in one interpolation (one per try had been a fifth of the search's time)
        fj = freq[js]
        sides = np.interp(np.concatenate((fj - 1.5 * lobe, fj + 1.5 * lobe)), freq, power)
        return np.maximum(sides[:js.size], sides[js.size:]) / np.maximum(power[js], 1e-300)

    lines: list[float] = []
    f_band, p_band = freq[kb0:kb1], power[kb0:kb1]
    searchable = np.ones(kb1 - kb0, dtype=bool)
    searchable[[k - kb0 for k in (0, freq.size - 1) if kb0 <= k < kb1]] = False  # the spectrum's ends
    # 1. lines that stand out anywhere in the band (many frequencies tried: a strict level).  Each
    # try takes the strongest frequency still searchable (the first of equals: argmax) and rules
    # out those within two lobes of it, marked within reach of the try only (|f - f_j| > 2 lobes
    # everywhere beyond it): a copy of the band's powers with the ruled-out bins at -inf (every
    # power is >= 0), so an argmax finds the next try (a walk of the band sorted by power, the
    # former way, visited ~900 ruled-out bins per branch one by one in Python).  The tries do not
    # depend on which of them are lines, so they are found first and their narrow-line test
    # formed at once; then tested in turn until max_components lines are found
    open_power = np.where(searchable, p_band, -np.inf)
    beyond = int(math.ceil(2.0 * lobe / df)) + 2  # bins from a try past which nothing is ruled out
    tries = []
    for _ in range(_TRIES_PER_COMPONENT * max_components):
        jb = int(open_power.argmax())
        if open_power[jb] == -np.inf:
            break  # nothing searchable is left
        tries.append(kb0 + jb)
        near = slice(max(jb - beyond, 0), jb + beyond + 1)
        # |f - f_j| <= 2 lobes: a run of the increasing offsets, found by bisection (the same bins)
        d = f_band[near] - f_band[jb]
        open_power[near][d.searchsorted(-2.0 * lobe, side="left"):d.searchsorted(2.0 * lobe, side="right")] = -np.inf
    narrow = shoulders(np.array(tries, dtype=np.intp)).tolist()
    for j, shoulder in zip(tries, narrow, strict=True):
        if len(lines) == max_components:
            break
        # (the narrow-line test first: it is the cheaper, and it rejects ~3 in 4 tries)
        if shoulder <= LINE_SHOULDER_RATIO and ratio(j) >= PEAK_POWER_RATIO:
            lines.append(refined(j))
    # 2. the harmonics and sub-harmonics of those lines (an error tied to a scale pitch repeats
    # with it): a handful of frequencies tried, so a weaker line suffices.  Each target's bin (the
    # strongest within half a lobe) and its narrow-line test depend on the target alone: formed for
    # all at once, the targets then taken in turn (whether one is tried depends on the lines before)
    reach = int(math.ceil(0.5 * lobe / df)) + 2  # bins within half a lobe of a frequency, and a margin
    targets = np.array([f0 * m / q for f0 in lines for m, q in _RELATED], dtype=float)
    seen = (freq[1] <= targets) & (targets <= freq[-2])  # the target's own bin lies inside the spectrum
    centre = np.where(seen, np.rint(targets / df), 0).astype(np.intp)
    bins = centre[:, None] + np.arange(-reach, reach + 1)[None, :]
    held = (bins >= 0) & (bins < freq.size)
    bins = np.clip(bins, 0, freq.size - 1)
    within = held & (np.abs(freq[bins] - targets[:, None]) <= 0.5 * lobe)
    best = bins[np.arange(targets.size), np.argmax(np.where(within, power[bins], -np.inf), axis=1)]
    narrow = (shoulders(best) <= LINE_SHOULDER_RATIO).tolist()
    for ft, ok, k, j, is_narrow in zip(targets.tolist(), seen.tolist(), centre.tolist(), best.tolist(), narrow,
                                       strict=True):
        if len(lines) == max_components or not ok or not band[k]:
            continue
        if min(abs(ft - fl) for fl in lines) <= 2.0 * lobe:
            continue
        if 0 < j < power.size - 1 and is_narrow and ratio(j) >= HARMONIC_POWER_RATIO:  # rejects ~19 in 20
            lines.append(refined(j))
    periods = [1.0 / fl for fl in lines]
    return np.asarray(periods, dtype=float)


def periodic_part(centres: np.ndarray, mean_x: np.ndarray, weight: np.ndarray, mean_f: np.ndarray,
                  periods: np.ndarray, window: float) -> np.ndarray:
    """The fitted periodic disturbance per bin [N] (module notes); zeros when ``periods`` is empty.

    Parameters
    ----------
    centres : numpy.ndarray
        Grid positions [m].
    mean_x, weight, mean_f : numpy.ndarray
        Mean X [m], sample count [-] and mean F^ [N] per bin (weight 0 for an empty bin).
    periods : numpy.ndarray
        Periods of the disturbance [m] (:func:`find_periods`).
    window : float
        Sliding-window width [m].

    Returns
    -------
    numpy.ndarray
        Periodic part of F^ at each bin [N].
    """
    n = centres.size
    if periods.size == 0 or n < 4:
        return np.zeros(n)
    step = float(centres[1] - centres[0])
    half = max(2, int(round(0.5 * window / step)))
    stride = max(1, half // 5)  # centres every window / 10: the amplitudes drift along the stroke
    mids = np.arange(0, n, stride)
    if mids[-1] != n - 1:
        mids = np.r_[mids, n - 1]
    offs = np.arange(-half, half + 1)
    omega = 2.0 * np.pi / periods
    n_h = 2 * omega.size
    # the per-bin rows (count, mean X, mean F, the harmonics) in one array padded by `half` empty
    # bins (count 0) at each end, so every window is a plain slice of it (an empty bin's count
    # makes its other entries irrelevant); the harmonics are written into it in place
    rows = np.zeros((3 + n_h, n + 2 * half))
    inner = rows[:, half:half + n]
    inner[0] = weight
    xb = inner[1]  # a bin's mean X, its centre where it is empty
    np.copyto(xb, centres)
    np.copyto(xb, mean_x, where=weight > 0)
    inner[2] = mean_f
    phase = omega[:, None] * xb[None, :]
    harm = inner[3:]  # (n_h, n): cos, then sin, per period
    np.cos(phase, out=harm[:omega.size])
    np.sin(phase, out=harm[omega.size:])
    # (3 + n_h, n, L): row c the window about bin c (sliding_window_view's view, built directly:
    # that function's checks cost as much as this whole step on a branch)
    view = as_strided(rows, shape=(rows.shape[0], n, offs.size), strides=(rows.strides[0],) + 2 * rows.strides[1:],
                      writeable=False)
    # a window holding too little data (a branch end, a gap) gets no estimate of its own, and
    # its system is not formed
    cover = np.count_nonzero(view[0, mids] > 0, axis=1) >= 0.5 * offs.size
    if not cover.any():
        return np.zeros(n)
    mids = mids[cover]
    # tricube x counts, as its square root on the rows of the design: gram = D D^T, rhs = D (sqrt(K) f)
    taper = (1.0 - np.abs(offs / (half + 1.0)) ** 3) ** 3
    # the weighted, transposed design (n_c, 4 + n_h, L), written row by row with the window axis
    # contiguous (a cubic trend in u, then the harmonics): the layout BLAS multiplies without a
    # copy, and a fraction of the memory traffic of an (n_c, L, p) form with a separate weighting
    design = np.empty((mids.size, 4 + n_h, offs.size))
    root_k = np.empty((mids.size, offs.size))
    f_win = np.empty((mids.size, offs.size))  # sqrt(K) f per window, for the fit and its residual
    for part, win in _windows_at(view, mids):  # win: (3 + n_h, rows of the part, L)
        rk = root_k[part]
        np.multiply(taper, win[0], out=rk)
        np.sqrt(rk, out=rk)
        d = design[part]
        d[:, 0, :] = rk
        # the trend in the bins' mean positions (not their centres), so a smooth force leaves no residual
        u = (win[1] - centres[mids[part]][:, None]) / ((half + 1.0) * step)
        for k in (1, 2, 3):
            np.multiply(d[:, k - 1, :], u, out=d[:, k, :])
        np.multiply(np.swapaxes(win[3:], 0, 1), rk[:, None, :], out=d[:, 4:, :])
        np.multiply(rk, win[2], out=f_win[part])
    gram = design @ np.swapaxes(design, 1, 2)  # batched matmul: BLAS, several times faster than einsum here
    rhs = (design @ f_win[..., None])[..., 0]
    scale = np.maximum(np.trace(gram, axis1=1, axis2=2), 1e-300)
    gram += (1e-10 * scale)[:, None, None] * np.eye(gram.shape[-1])  # guards an ill-posed window
    sol = np.linalg.solve(gram, rhs[..., None])[..., 0]
    coef = sol[:, 4:]  # harmonic coefficients
    at = mids.astype(float)
    # a window the cubic trend cannot follow (a contact kink, a sharp force feature) lends part of
    # that feature to the sinusoids: its coefficients are replaced by those of the nearest windows
    # that fit (interpolated).  Residual per window formed directly (y'y - b'D y would cancel ~1 N
    # trends against ~0.1 mN residuals)
    y = f_win
    y -= (sol[:, None, :] @ design)[:, 0, :]
    rms = np.sqrt(np.einsum("ij,ij->i", y, y) / np.maximum(np.einsum("ij,ij->i", root_k, root_k), 1e-300))
    good = rms <= MISFIT_RATIO * median(rms)
    if not good.all():
        coef = np.stack([np.interp(at, at[good], coef[good, q]) for q in range(n_h)], axis=1)
    grid = np.arange(n, dtype=float)
    out = np.zeros(n)
    for q in range(n_h):
        out += np.interp(grid, at, coef[:, q]) * harm[q]
    return out


def _windows_at(view: np.ndarray, mids: np.ndarray) -> list[tuple[slice, np.ndarray]]:
    """The windows of ``view`` (rows, bins, L) about the bins ``mids``, as (rows of mids, windows) parts.

    Centres a stride apart (the rule; the last one at the branch's end off that stride) are strided
    views of ``view``, no copy: the ~1 MB gathered per branch, freed and gathered again, came back
    as fresh pages from the system on every branch (~700 page faults each).  Other centres (a gap
    left a window uncovered) are gathered.
    """
    steps = np.diff(mids)
    if mids.size >= 3 and np.all(steps[:-1] == steps[0]):
        head = mids.size if steps[-1] == steps[0] else mids.size - 1
        step = int(steps[0])
        parts = [(slice(0, head), view[:, mids[0]:mids[head - 1] + 1:step, :])]
        if head < mids.size:
            parts.append((slice(head, mids.size), view[:, mids[-1]:mids[-1] + 1, :]))
        return parts
    return [(slice(0, mids.size), view[:, mids, :])]


def remove_periodic_error(force: np.ndarray, position: np.ndarray, interval: float, *,
                          min_period: float, max_period: float, window: float, step: float,
                          span: tuple[float, float] | None = None) -> np.ndarray:
    """F^ of one monotonic branch with its position-periodic disturbance removed, per sample [N].

    The same identification as the local stiffness uses (:func:`find_periods`,
    :func:`periodic_part` on a grid of ``step``), the fitted part interpolated at each sample's
    X.  Returns ``force`` itself (a copy) when no period is found.  With ``span`` (lo, hi) [m] the
    periods are still found on the whole branch (a line needs its many periods to stand out), but
    the sinusoids are fitted on the grid within the span only and removed from the samples there;
    the others are returned unchanged.  For a caller that reads one stretch (the pose's first
    touch): the fit costs the span's share of the branch's.
    """
    w, sx, sf, origin = bin_on_grid(position, force, step)
    centres = (np.arange(w.size) + 0.5) * step
    mean_x = np.divide(sx, w, out=np.zeros_like(sx), where=w > 0)
    mean_f = np.divide(sf, w, out=np.zeros_like(sf), where=w > 0)
    periods = find_periods(centres, mean_f, w > 0, step, min_period=min_period, max_period=max_period,
                           window=window, mean_x=mean_x)
    if periods.size == 0:
        return np.array(force, dtype=float)
    if span is None:
        part = periodic_part(centres, mean_x, w, mean_f, periods, window)
        return force - np.interp(position - origin, centres, part)
    sel = (centres >= span[0] - origin) & (centres <= span[1] - origin)
    out = np.array(force, dtype=float)
    if np.count_nonzero(sel) < 4:
        return out
    part = periodic_part(centres[sel], mean_x[sel], w[sel], mean_f[sel], periods, window)
    inside = (position >= span[0]) & (position <= span[1])
    out[inside] -= np.interp(position[inside] - origin, centres[sel], part)
    return out


def confirmed_lines(per_branch: list[np.ndarray], *, rtol: float = POOL_RTOL) -> np.ndarray:
    """The periods that at least two branches of one log found [m], most branches first.

    The reading error tied to the magnetic scale has the same periods on every pass over it,
    but a short branch, or one with a contact kink, may not resolve a line that longer branches
    show (a 3.6 mm branch with a kink missed the twin's 0.25 mm line that the two 5-9 mm branches
    of its log found, and its stiffness kept a +-15 N/m ripple).  A line needs two branches: one
    that a single branch shows is that branch's own (or its false alarm), never spread to the rest.

    Parameters
    ----------
    per_branch : list of numpy.ndarray
        The periods each branch of the log shows (:func:`find_periods`) [m].
    rtol : float
        Relative difference below which two periods are one line [-].

    Returns
    -------
    numpy.ndarray
        One period per confirmed line: the median over the branches that found it.
    """
    first: list[float] = []  # the line's first period: its key (lines are rtol apart, far more than their scatter)
    members: list[list[float]] = []
    for periods in per_branch:
        for period in np.asarray(periods, dtype=float).tolist():
            j = next((k for k, p0 in enumerate(first) if abs(period - p0) <= rtol * p0), None)
            if j is None:
                first.append(period)
                members.append([period])
            else:
                members[j].append(period)
    confirmed = sorted((m for m in members if len(m) >= 2), key=len, reverse=True)
    return np.array([median(np.array(m)) for m in confirmed])


def pool_periods(own: np.ndarray, confirmed: np.ndarray, *, rtol: float = POOL_RTOL,
                 max_components: int = MAX_COMPONENTS) -> np.ndarray:
    """A branch's own periods, then the log's confirmed lines it lacks (:func:`confirmed_lines`) [m].

    At most ``max_components``, the branch's own first (strongest first, as found).
    """
    out = [float(v) for v in np.asarray(own, dtype=float).tolist()]
    for period in np.asarray(confirmed, dtype=float).tolist():
        if len(out) >= max_components:
            break
        if all(abs(period - v) > rtol * v for v in out):
            out.append(period)
    return np.array(out[:max_components])
