"""The clock of a log's time axis: uniform samples under jittered or single-precision stamps, and gaps.

Why: the stage-dynamics correction (:func:`sensgrip.estimation.force.slider_motion`, a
Savitzky-Golay filter of X) and the hinges' relaxation fit (:mod:`sensgrip.estimation.relaxation`,
a low-pass of X stepped sample by sample) assume one sampling step.  A rig's logs break that
assumption in two ways that call for opposite answers:

* **the stamps are not the clock.**  A DAQ samples on its own crystal while the logging PC stamps
  each sample when it arrives (+-0.2 ms at 1 kHz), or Simulink stores ``tout`` in single
  precision (at t = 3725 s a float32 resolves 0.24 ms).  The *samples* are uniform; only their
  stamps stray.  Such a log is read on the fitted uniform clock ``t0 + k dt``, and said so.
* **samples are missing** (a logger dropout): a step of several ``dt``.  Nothing may be made up
  across it; the filters work on each uniform block between gaps
  (:func:`sensgrip.estimation.force.estimate_force_with_uncertainty`,
  :func:`sensgrip.estimation.relaxation.lowpass_zero_state`), and the X range a gap skipped is a
  span the contact detector could not see
  (:func:`sensgrip.estimation.encoder_faults.gap_spans`, read like a frozen encoder's).

The test (:func:`fit_log_clock`): every step is rounded to a whole number ``m_k >= 1`` of the
step ``dt``, which is the mean of the one-step steps (robust to gaps; a median would take the
float32 log's shorter quantised step, 0.977 ms of 1 ms); the sample indices ``k`` are the running
sum and ``t0, dt`` the least-squares line through ``(k, t)``.  The samples are uniform with gaps
when every stamp lies within :data:`STAMP_TOLERANCE` of a step of that grid: then each step is
within half a step of a whole number of them, no step is near 0 or near a half-integer number of
them, and ``k`` is unambiguous.  A log whose steps all lie within
:data:`SAMPLING_JITTER_RTOL` of their mean (every clean log) is taken as it is without the fit
(no log-length temporaries: ``benchmarks/analyze_profile.py``).

Next to a gap the derivative filter reads the quadratic fitted to its block's end window, the rule
that holds at the log's own ends; those samples keep their F^ and its stated sigma (the end
window's error on a grasp's motion is ~5e-3 m/s^2 at worst, 1 mN through the moving mass, a tenth of
F^'s ~10 mN sigma: tests/estimation/test_log_clock.py) and are left out of the relaxation fit with
everything within the filter's 51 ms window of the gap
(:func:`sensgrip.estimation.encoder_faults.good_samples`).  A block between two gaps shorter than
the window is read on its own quadratic, whose x'' is noisier (few samples), which F^'s sigma does
not carry; such blocks are left out of the relaxation fit too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sensgrip.errors import InputError

__all__ = ["SAMPLING_JITTER_RTOL", "STAMP_TOLERANCE", "ClockGap", "LogClock", "fit_log_clock"]

#: accepted deviation of a time step from the log's mean step for its stamps to be its clock as
#: they are [-]: a sample taken 5 % of a 1 ms step early or late, at the grasp's few mm/s, is ~0.1-0.3
#: um off the uniform grid, the size of the encoder's own read noise (0.2 um rms), which the
#: derivative filter already carries (x'' ~2e-4 m/s^2 rms, 3e-5 N through the moving mass; the test
#: in tests/estimation/test_gain_error.py measures the jitter's share).  Beyond it the stamps are fitted
#: (:func:`fit_log_clock`)
SAMPLING_JITTER_RTOL = 0.05
#: largest distance of a stamp from the fitted uniform grid, in steps, for the samples to be read as
#: uniform [-]: a quarter step keeps every step within half a step of a whole number of steps, so the
#: count of missing samples is unambiguous; a PC's +-0.2 ms at 1 kHz and a float32 ``tout`` at 3725 s
#: (+-0.12 ms) lie well inside it
STAMP_TOLERANCE = 0.25
#: samples per block of the fast uniformity check [-] (512 kB temporaries, reused block to block)
_STEP_BLOCK = 1 << 16
#: stamp kinds: the stamps are the clock; they stray (a PC's arrival times); they are float32
STAMP_KINDS = ("uniform", "jittered", "single precision")


@dataclass(frozen=True, slots=True)
class ClockGap:
    """Samples missing from a log: a step of several sampling steps.

    Parameters
    ----------
    before : int
        Index of the last sample before the gap [-] (the next sample, ``before + 1``, follows it).
    missing : int
        Samples the fitted clock misses there [-], >= 1.
    t_before, t_after : float
        Stamps of the samples either side [s].
    """

    before: int
    missing: int
    t_before: float
    t_after: float

    def __post_init__(self) -> None:
        if self.before < 0 or self.missing < 1 or not self.t_after > self.t_before:
            raise InputError(f"ClockGap: need before >= 0, missing >= 1 and t_after > t_before, got {self.before}, "
                             f"{self.missing}, {self.t_before!r} s, {self.t_after!r} s")


@dataclass(frozen=True, slots=True, eq=False)
class LogClock:
    """The sampling of a log's time axis (module notes).

    Parameters
    ----------
    step : float
        Sampling step dt [s] (0 when no uniform clock fits: ``problem`` says why).
    time : numpy.ndarray
        The times to analyse on [s], read-only: the stamps themselves when they are uniform, else the
        fitted clock ``t0 + k dt`` (missing samples keep their place).
    stamps : str
        :data:`STAMP_KINDS`: the stamps are the clock, they stray from it, or they are float32.
    stamp_error : float
        Largest distance of a stamp from the fitted grid [s] (0 when the stamps are the clock).
    gaps : tuple of ClockGap
        Where samples are missing, in time order.
    problem : str
        Why the samples are no uniform sampling (with or without gaps), "" when they are.
    """

    step: float
    time: np.ndarray
    stamps: str = "uniform"
    stamp_error: float = 0.0
    gaps: tuple[ClockGap, ...] = ()
    problem: str = ""

    def __post_init__(self) -> None:
        if self.stamps not in STAMP_KINDS:
            raise InputError(f"LogClock: stamps must be one of {STAMP_KINDS}, got {self.stamps!r}")
        if not (self.step > 0.0) and not self.problem:
            raise InputError(f"LogClock: a clock without a problem needs step > 0 [s], got {self.step!r}")

    def blocks(self) -> tuple[tuple[int, int], ...]:
        """``(start, stop)`` sample ranges of the uniform blocks between gaps [-]."""
        cuts = [0] + [g.before + 1 for g in self.gaps] + [self.time.size]
        return tuple(zip(cuts[:-1], cuts[1:]))

    def require_uniform(self, what: str, owner: str = "") -> None:
        """Raise, naming the log's problem and that ``what`` needs a uniform clock, when none fits.

        Raises
        ------
        InputError
            When ``problem`` is set (``owner``, when given, leads the message).
        """
        if self.problem:
            lead = f"{owner}: " if owner else ""
            raise InputError(f"{lead}the log's time t_s {self.problem}: {what} needs uniformly spaced samples "
                             "(missing samples are fine); fix the log's time channel")

    def describe(self) -> str | None:
        """One line on stamps that are not the clock, None when they are."""
        if self.stamps == "uniform" or self.problem:
            return None
        why = ("stored in single precision" if self.stamps == "single precision"
               else "jittered (stamped on arrival?)")
        return (f"the time stamps t_s are {why}: up to {1e3 * self.stamp_error:.3g} ms off a uniform "
                f"{1e3 * self.step:.6g} ms grid, so the samples are read on that fitted clock")


def _uniform_as_stamped(t: np.ndarray) -> float | None:
    """The mean step [s] when every step lies within SAMPLING_JITTER_RTOL of it, else None (block by block)."""
    n_steps = t.size - 1
    dt = float(t[-1] - t[0]) / n_steps
    if not dt > 0.0:
        return None
    worst = 0.0
    for a in range(0, n_steps, _STEP_BLOCK):
        e = min(a + _STEP_BLOCK, n_steps)
        steps = np.subtract(t[a + 1:e + 1], t[a:e])
        # max |step - dt| is max(largest step - dt, dt - smallest step)
        worst = max(worst, float(steps.max()) - dt, dt - float(steps.min()))
    return dt if worst <= SAMPLING_JITTER_RTOL * dt else None


def fit_log_clock(t: np.ndarray) -> LogClock:
    """The sampling of a log's time axis (module notes): its step, its gaps, how its stamps stray.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times [s], finite, at least 2 (validated by the caller, e.g.
        :func:`sensgrip.validation.as_signal`).

    Returns
    -------
    LogClock
        Never raises on a finite axis: a log that is no uniform sampling gets a ``problem`` that
        :meth:`LogClock.require_uniform` raises where a uniform clock is needed.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return LogClock(step=0.0, time=t, problem=f"holds {t.size} sample(s)")
    dt = _uniform_as_stamped(t)
    if dt is not None:
        return LogClock(step=dt, time=t)
    steps = np.diff(t)
    single32 = bool(np.array_equal(t.astype(np.float32).astype(float), t))
    # a float32 time far from its zero resolves coarser than the log's steps: say so, it is the fix
    resolution = float(np.spacing(np.float32(np.max(np.abs(t))))) if single32 else 0.0
    hint = (f" (t_s is stored in single precision, which resolves only {resolution:.3g} s at t = "
            f"{float(np.max(np.abs(t))):.6g} s: log it in double precision)" if single32 else "")
    bad = np.flatnonzero(~(steps > 0.0))
    if bad.size:
        k = int(bad[0])
        return LogClock(step=0.0, time=t, problem=f"does not increase at sample {k + 1} (t = {float(t[k])!r} s, then "
                                                  f"{float(t[k + 1])!r} s; {bad.size} such step(s)){hint}")
    dt = float(np.median(steps))
    for _ in range(3):  # the mean of the one-step steps (a median is a quantised log's shorter step)
        single = np.abs(steps - dt) < 0.5 * dt
        dt = float(np.mean(steps[single]))
    m = np.rint(steps / dt).astype(np.int64)
    # least squares t = t0 + k dt on the running index, centred (a log may start at t = 1.7e9 s)
    kc = np.concatenate(([0], np.cumsum(m))).astype(float)
    kc -= float(np.mean(kc))
    tc = t - t[0]
    tm = float(np.mean(tc))
    dt = float(kc @ (tc - tm)) / float(kc @ kc)
    grid = (t[0] + tm) + dt * kc
    err = np.abs(t - grid)
    worst = int(np.argmax(err))
    stamp_error = float(err[worst])
    if stamp_error > STAMP_TOLERANCE * dt or np.any(m < 1):
        lo, hi = float(np.min(steps)), float(np.max(steps))
        return LogClock(step=0.0, time=t, problem=(
            f"is no uniform sampling: its steps range {1e3 * lo:.4g} to {1e3 * hi:.4g} ms and stamp {worst} "
            f"(t = {t[worst]:.6f} s) lies {1e3 * stamp_error:.3g} ms off the best uniform {1e3 * dt:.4g} ms grid, "
            f"more than a quarter step{hint}"))
    exact = stamp_error <= SAMPLING_JITTER_RTOL * dt
    stamps = "uniform" if exact else ("single precision" if single32 else "jittered")
    where = np.flatnonzero(m > 1)
    gaps = tuple(ClockGap(before=int(j), missing=int(m[j]) - 1, t_before=float(t[j]), t_after=float(t[j + 1]))
                 for j in where)
    if not exact:
        grid.setflags(write=False)
    return LogClock(step=dt, time=t if exact else grid, stamps=stamps, stamp_error=0.0 if exact else stamp_error, gaps=gaps)
