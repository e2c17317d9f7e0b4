"""Frozen and glitched encoder readings in a recorded log (offline).

**Glitches** (:func:`find_glitched_readings`): a reading that jumps away and back, by more than
:data:`GLITCH_STEP_FLOOR` and :data:`GLITCH_STEP_RATIO` times the slider's step around it, within
:data:`GLITCH_MAX_DURATION` (a loose connector, electrical noise on the encoder's lines).  The
slider cannot step so and back, so the readings between are false; they are filled like a
freeze's (below), and their span flows through the same checks.  A one-sample glitch of 60 um
before a 92 mm touch had split the clamping pass there (a false turning point) and lost the
grasp's clamping onsets; a 40 ms, 50 um bump made a false onset once the paths stopped splitting
(user walkthrough).  A reversal the slider truly makes is kept (a vibration of the arm moves it
smoothly; :func:`sensgrip.estimation.pose.label_paths` joins short reversals to their pass).

**Freezes**:

A stuck encoder (a loose cable, a reader that stops updating its register) repeats its last
reading while the slider goes on moving; when it recovers, the reading jumps to where the slider
is.  The frozen samples pair a stale X with a current that kept changing, so F^(I, X) and the
drive stiffness read there are wrong: a freeze on the free path makes a kink where nothing
touched (a false onset at the freeze), and one across the contact moves the detected onset by
the distance the slider travelled while frozen (a 1 s freeze at a 92 mm disk's onset moved it
by 0.66 mm).

Offline, the whole log is at hand, so a freeze is recognised by its two signatures together:

1. **a run of identical readings** (bit for bit) of at least :data:`FROZEN_MIN_SAMPLES`
   samples, over which the current changed by more than :data:`FROZEN_CURRENT`: a held object
   slipping at constant current also holds X still and then jumps, and its readings are true;
2. **a jump at recovery**: the first reading after the run lies further from the frozen value
   than :data:`FROZEN_JUMP_FLOOR` and than :data:`FROZEN_JUMP_RATIO` times the slider's step per
   sample just before and just after the run.  A slider at rest in a lock (X truly constant while
   the current ramps) leaves the lock one step at a time; a frozen reader skips the whole
   distance the slider moved while it was frozen, which over at least
   :data:`FROZEN_MIN_SAMPLES` samples is several steps.  The ratio to the neighbouring steps
   keeps the rule independent of the sampling rate (at 10 Hz a step is 100x one at 1 kHz).

The frozen samples after the first (which was still a true reading) are the fault.
:func:`~sensgrip.estimation.analyze.analyze` replaces their X by the straight line in time
between the true readings around them (:func:`fill_frozen`: the analysis needs a uniform clock)
and says so.  On the free path that restores the clean log's result (a 300 ms freeze at -1.2 mm
then gives the same onsets and diameter to the micrometre).  A kink inside a freeze cannot be
seen: an onset detected within a window of a freeze's X range may be a later kink standing in
for a touch the freeze hid (a 1 s freeze over a 92 mm disk's first touch at 2.055 mm gave the
second finger's touch, 2.869 mm, as the first).  :func:`widen_hidden_onsets` tests whether
F^(X) is stiffer above the freeze's X range than below it, and if so widens the first onset at or
above the range to the range it could lie in; ``analyze`` then states the diameter with that
sigma and withholds the contact forces (which split F^ by the fingers' lag from the touch).  A run that lasts to the end of the log has no recovery to confirm it and
is kept; so is a freeze during which the slider barely moved (its readings are then within a few
counts of the truth, which is harmless).

**Gaps** (:func:`gap_spans`): samples missing from the log (a logger dropout, found by
:func:`sensgrip.estimation.clock.fit_log_clock`) hide the X the slider crossed meanwhile as a
freeze hides it, but no reading is false, so nothing is filled: the span (``kind="gap"``) flows
through :func:`widen_hidden_onsets` and :func:`good_samples` like a freeze's.  A 300 ms gap over a
92 mm disk's first touch had put the onset at the first sample after it, 0.165 mm late at +-35 um
(4.7 sigma), with no note.

The streaming monitor (:mod:`sensgrip.online.monitor`) cannot wait for the recovery; it declares
a stuck encoder on the current criterion alone, once the current has moved by its own
``stuck_current``, and restarts its branch there.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from sensgrip.errors import InputError
from sensgrip.estimation.clock import LogClock
from sensgrip.estimation.pose import FULL_CONTACT_RATIO, ContactOnset, Path, Pose, PoseResult
from sensgrip.units import MM
from sensgrip.validation import require_same_length

#: Fewest identical readings that can be a freeze [-]: the monitor's ``stuck_min_samples``
#: default (a slider moving at 1 um per sample at 1 kHz repeats a 1 um count at most a few times).
FROZEN_MIN_SAMPLES = 5
#: Change of current over the run that makes a frozen reading suspect [A]: 20x the shunt
#: sensor's 0.5 mA noise (sensgrip.devices.current_sensor), so a hold at constant current (a slip)
#: is never one; 10 mA moves the free slider by ~65 um (k_f ~ 5 N/A, eq 20's c, over the
#: stage's and the free gripper's ~750 N/m together), far more than a count.
FROZEN_CURRENT = 0.01
#: Smallest recovery jump that confirms a freeze [m]: 5 counts of the thesis's 1 um encoder
#: (II.F).  A freeze that hid less than this is within the reading's noise band, and harmless.
FROZEN_JUMP_FLOOR = 5.0e-6
#: Recovery jump over the slider's step per sample around the run that confirms a freeze [-]:
#: a freeze of FROZEN_MIN_SAMPLES samples hides >= 5 steps; a lock is left in about one.
FROZEN_JUMP_RATIO = 3.0
#: Steps per sample on each side of a run whose median is the slider's step there [-].
_NEIGHBOUR_STEPS = 10
#: the kinds of false reading a span stands for: a freeze (stale X, then a recovery jump) or a
#: glitch (X jumps away and back)
READING_FAULTS = ("frozen", "glitch")
#: the kinds of span: a false reading, or a gap of the log (samples missing, :func:`gap_spans`)
SPAN_KINDS = READING_FAULTS + ("gap",)
#: Smallest jump of a glitch, away and back [m]: 10 counts of the 1 um encoder (II.F), 25x the twin's
#: 0.4 um read noise on the stress twin (sensgrip.devices.encoder: 0.2 um, doubled), so noise never makes
#: one; the user walkthrough's glitch was 60 um for one sample, its bump 50 um for 40 ms.
GLITCH_STEP_FLOOR = 10.0e-6
#: Jump of a glitch over the slider's step per sample around it [-]: a slider that truly moves that
#: fast moves so on both sides (a fast closing at 20 mm/s steps 20 um per sample at 1 kHz)
GLITCH_STEP_RATIO = 5.0
#: Longest glitch [s]: the jump back must come within it.  The stage cannot step by GLITCH_STEP_FLOOR
#: in one sample and back (50 m/s^2 at 1 kHz against ~10 m/s^2 from a few N on its moving mass), so a
#: pair of such steps is the reading's, whatever lies between them, up to a time where a true
#: excursion and return of the slider would also show its travel in between.
GLITCH_MAX_DURATION = 0.1
#: jump back within this fraction of the jump away [-] (the slider moves on meanwhile)
GLITCH_RETURN_TOLERANCE = 0.5
#: F^(X) slope above a freeze's X range over the slope below it that may hide a contact's kink [-]:
#: a touch at least doubles the slope on the twin (free ~200 N/m, half contact ~580 N/m on 92 mm,
#: ``sensgrip analyze``'s medians), while the free gripper's slope varies by < 10 % over 0.4 mm
#: and falls with X where it stiffens (towards the open end).  A false alarm only widens an onset
#: and withholds the contact forces; a missed touch would report a later kink as the first.
HIDDEN_KINK_RATIO = 1.25
#: fewest samples of a side for its slope [-]
_SLOPE_MIN_SAMPLES = 10


@dataclass(frozen=True, slots=True)
class FrozenSpan:
    """One confirmed freeze of the encoder reading.

    Parameters
    ----------
    start : int
        Index of the run's first sample (still a true reading) [-].
    stop : int
        Index of the first sample after the run (the recovered reading) [-].
    t_start, t_stop : float
        Times of those two samples [s].
    position : float
        The frozen reading [m].
    jump : float
        Recovered reading minus the frozen one [m]: how far the slider moved unseen.
    current_change : float
        Peak-to-peak current over the run [A].
    kind : str
        :data:`SPAN_KINDS`: a freeze, a glitch, or a gap of the log (``start`` the last sample before
        it, ``stop`` the first after; no sample between is stale, none was logged).
    offset : float
        A glitch's mean false offset [m] (0 otherwise).
    missing : int
        A gap's missing samples [-] (0 otherwise).
    """

    start: int
    stop: int
    t_start: float
    t_stop: float
    position: float
    jump: float
    current_change: float
    kind: str = "frozen"
    offset: float = 0.0
    missing: int = 0

    def __post_init__(self) -> None:
        if not 0 <= self.start < self.stop:
            raise InputError(f"FrozenSpan: need 0 <= start < stop, got start={self.start}, stop={self.stop}")
        if self.kind not in SPAN_KINDS:
            raise InputError(f"FrozenSpan: kind must be one of {SPAN_KINDS}, got {self.kind!r}")

    @property
    def frozen_samples(self) -> int:
        """Stale samples (the run's samples after its first) [-]."""
        return self.stop - self.start - 1

    def describe(self) -> str:
        """One line for a report."""
        if self.kind == "gap":
            return (f"no samples from t = {self.t_start:.3f} s to {self.t_stop:.3f} s ({self.missing} missing), "
                    f"over which X went from {self.position / MM:.4f} to {(self.position + self.jump) / MM:.4f} mm")
        if self.kind == "glitch":
            return (f"X read {self.offset / MM:+.3f} mm off for {self.frozen_samples} sample(s) from t = "
                    f"{self.t_start:.3f} s to {self.t_stop:.3f} s, jumping there and back")
        return (f"X frozen at {self.position / MM:.4f} mm from t = {self.t_start:.3f} s to {self.t_stop:.3f} s "
                f"({self.frozen_samples} samples) while the current moved {self.current_change:.3g} A, then "
                f"jumped {self.jump / MM:+.3f} mm")


def find_frozen_readings(t: np.ndarray, current: np.ndarray, position: np.ndarray) -> tuple[FrozenSpan, ...]:
    """Confirmed freezes of the position reading (module notes).

    Parameters
    ----------
    t : ndarray
        Sample times [s], validated by the caller (:func:`sensgrip.validation.as_signal`).
    current : ndarray
        Coil current [A].
    position : ndarray
        Slider position as read [m].

    Returns
    -------
    tuple of FrozenSpan
        In time order; empty for a clean log.
    """
    require_same_length("find_frozen_readings", t=t, current=current, position=position)
    x = position
    n, m = x.size, FROZEN_MIN_SAMPLES - 1
    if n < FROZEN_MIN_SAMPLES + 1:
        return ()
    # boolean scans only (a 1e7-sample log: two 10 MB masks, no log-length float temporaries):
    # long[k] when x[k .. k + m] are identical, i.e. a run of FROZEN_MIN_SAMPLES starts at k
    same = x[1:] == x[:-1]
    long = same[:n - m].copy()
    for j in range(1, m):
        long &= same[j:n - m + j]
    starts = np.flatnonzero(long)
    if starts.size == 0:
        return ()
    # consecutive k belong to one run: it starts at its first k and ends m samples after its last
    breaks = np.flatnonzero(np.diff(starts) > 1)
    firsts = np.concatenate((starts[:1], starts[breaks + 1]))
    lasts = np.concatenate((starts[breaks], starts[-1:]))
    stops = lasts + m + 1  # the first sample that differs
    inside = stops < n  # frozen to the end of the log: no recovery confirms it
    firsts, stops = firsts[inside], stops[inside]
    if firsts.size == 0:
        return ()
    # the current's peak-to-peak over every run at once (a clean log holds thousands of short runs
    # where the slider creeps or turns: no per-run Python loop over them)
    bounds = np.stack((firsts, stops), axis=1).ravel()
    moved_all = np.maximum.reduceat(current, bounds)[::2] - np.minimum.reduceat(current, bounds)[::2]
    suspect = moved_all > FROZEN_CURRENT
    spans: list[FrozenSpan] = []
    for start, stop, moved in zip(firsts[suspect].tolist(), stops[suspect].tolist(), moved_all[suspect].tolist()):
        jump = float(x[stop] - x[start])
        before = np.abs(np.diff(x[max(0, start - _NEIGHBOUR_STEPS):start + 1]))
        after = np.abs(np.diff(x[stop:stop + _NEIGHBOUR_STEPS + 1]))
        neighbour = max(float(np.median(before)) if before.size else 0.0,
                        float(np.median(after)) if after.size else 0.0)
        if abs(jump) > max(FROZEN_JUMP_FLOOR, FROZEN_JUMP_RATIO * neighbour):
            spans.append(FrozenSpan(start=start, stop=stop, t_start=float(t[start]), t_stop=float(t[stop]),
                                    position=float(x[start]), jump=jump, current_change=moved))
    return tuple(spans)


def find_glitched_readings(t: np.ndarray, position: np.ndarray,
                           exclude: tuple[FrozenSpan, ...] = ()) -> tuple[FrozenSpan, ...]:
    """Glitches of the position reading: a jump away and a jump back (module notes' constants).

    A jump is a step of the reading larger than :data:`GLITCH_STEP_FLOOR` and than
    :data:`GLITCH_STEP_RATIO` times the median step in the :data:`_NEIGHBOUR_STEPS` samples on each
    side; a glitch is a jump followed, within :data:`GLITCH_MAX_DURATION` and with no other jump
    between, by one of the opposite sign back to within :data:`GLITCH_RETURN_TOLERANCE` of it.
    The readings after the first jump up to the jump back are false.  Jumps inside or at the end of
    a freeze (``exclude``) are the freeze's.

    Returns
    -------
    tuple of FrozenSpan
        ``kind="glitch"`` spans in time order: ``start`` the last true reading before, ``stop`` the
        first after; ``offset`` the mean of the false readings less the line between them [m].
    """
    require_same_length("find_glitched_readings", t=t, position=position)
    x, n = position, position.size
    if n < 3:
        return ()
    step = np.diff(x)
    big = np.flatnonzero(np.abs(step) > GLITCH_STEP_FLOOR)
    if big.size < 2:
        return ()
    taken = np.zeros(n, dtype=bool)
    for f in exclude:
        taken[f.start:f.stop + 1] = True
    spans: list[FrozenSpan] = []
    k = 0
    while k < big.size - 1:
        a, b = int(big[k]), int(big[k + 1])  # steps a -> a+1 and b -> b+1
        up, back = float(step[a]), float(step[b])
        ok = (up * back < 0.0 and abs(up + back) <= GLITCH_RETURN_TOLERANCE * abs(up)
              and t[b] - t[a] <= GLITCH_MAX_DURATION and not taken[a:b + 2].any())
        if ok:
            around = np.abs(np.concatenate((step[max(0, a - _NEIGHBOUR_STEPS):a], step[b + 1:b + 1 + _NEIGHBOUR_STEPS])))
            neighbour = float(np.median(around)) if around.size else 0.0
            ok = min(abs(up), abs(back)) > GLITCH_STEP_RATIO * neighbour
        if not ok:
            k += 1
            continue
        start, stop = a, b + 1
        inner = np.arange(start + 1, stop)
        line = np.interp(t[inner], (t[start], t[stop]), (x[start], x[stop]))
        spans.append(FrozenSpan(start=start, stop=stop, t_start=float(t[start]), t_stop=float(t[stop]),
                                position=float(x[start]), jump=float(x[stop] - x[start]), current_change=0.0,
                                kind="glitch", offset=float(np.mean(x[inner] - line))))
        k += 2
    return tuple(spans)


def gap_spans(clock: LogClock, position: np.ndarray) -> tuple[FrozenSpan, ...]:
    """The log's gaps (:attr:`sensgrip.estimation.clock.LogClock.gaps`) as spans of X the analysis did not see.

    A gap hides the X the slider crossed while no sample was logged, as a freeze does (module
    notes): the contact detector's bins and breakpoints hold no sample there, so a touch inside it
    comes out at the first sample after it.  As a span (``kind="gap"``, no stale sample) it flows
    through the freeze's checks: :func:`widen_hidden_onsets` widens an onset it may hide to cover the
    skipped range, and :func:`good_samples` with a margin leaves the samples the derivative filter
    reads next to it out of the relaxation fit.

    Parameters
    ----------
    clock : LogClock
        The log's clock (:func:`sensgrip.estimation.clock.fit_log_clock`).
    position : ndarray
        Slider position [m], one per sample of the clock.

    Returns
    -------
    tuple of FrozenSpan
        One per gap, in time order; empty without gaps.
    """
    require_same_length("gap_spans", time=clock.time, position=position)
    return tuple(FrozenSpan(start=g.before, stop=g.before + 1, t_start=g.t_before, t_stop=g.t_after,
                            position=float(position[g.before]), jump=float(position[g.before + 1] - position[g.before]),
                            current_change=0.0, kind="gap", missing=g.missing) for g in clock.gaps)


def hidden_cause(spans: tuple[FrozenSpan, ...]) -> tuple[str, str]:
    """What hid X, for a report's notes: ``("the frozen encoder", "the freeze")`` for false readings,
    ``("the log's gap", "the gap")`` for gaps, and both named when ``spans`` mix them."""
    kinds = {s.kind == "gap" for s in spans}
    if kinds == {True}:
        return "the log's gap", "the gap"
    if kinds == {True, False}:
        return "the frozen encoder or the log's gap", "the freeze or gap"
    return "the frozen encoder", "the freeze"


def good_samples(size: int, spans: tuple[FrozenSpan, ...], t: np.ndarray | None = None,
                 margin: float = 0.0) -> np.ndarray:
    """Boolean mask, per sample, of the samples outside the freezes' stale ones [-]; with ``t``
    [s] and ``margin`` [s], also outside ``margin`` of each freeze (where a filter of X, such as
    the stage-dynamics correction's, reads filled samples)."""
    keep = np.ones(size, dtype=bool)
    for s in spans:
        a, b = s.start + 1, s.stop
        if t is not None and margin > 0.0:
            a = int(np.searchsorted(t, t[s.start] - margin))
            b = int(np.searchsorted(t, t[s.stop] + margin, side="right"))
        keep[a:b] = False
    return keep


def fill_frozen(t: np.ndarray, position: np.ndarray, spans: tuple[FrozenSpan, ...]) -> np.ndarray:
    """``position`` with each freeze's stale samples replaced by the straight line in time from its
    last true reading to the recovered one [m] (a new read-only array; ``position`` itself when
    ``spans`` is empty).

    The analysis needs a uniform clock (the stage-dynamics correction differentiates X, the
    hinges' relaxation low-passes its history), so the stale samples are replaced rather than
    dropped.  The line is the estimate that assumes nothing about the contact; an onset that falls
    inside a span is located on it, and its uncertainty is widened to the span's extent
    (:func:`sensgrip.estimation.analyze.analyze`).
    """
    if not spans:
        return position
    x = np.array(position, dtype=float)
    for s in spans:
        k = np.arange(s.start + 1, s.stop)
        x[k] = np.interp(t[k], (t[s.start], t[s.stop]), (x[s.start], x[s.stop]))
    x.setflags(write=False)
    return x


def _slope(x: np.ndarray, f: np.ndarray) -> float | None:
    """Least-squares slope of f on x [N/m], None for too few or too bunched samples."""
    if x.size < _SLOPE_MIN_SAMPLES or float(np.ptp(x)) <= 0.0:
        return None
    return float(np.polyfit(x, f, 1)[0])


def widen_hidden_onsets(pose: PoseResult, spans: tuple[FrozenSpan, ...], position: np.ndarray,
                        force: np.ndarray, window: float
                        ) -> tuple[PoseResult, tuple[ContactOnset, ...], tuple[tuple[Path, float, float], ...]]:
    """``pose`` with each onset a freeze may stand for widened (module notes).

    A freeze hides a kink when F^(X) is stiffer above its X range than below it, on its path:
    the least-squares slopes over ``window`` on either side (the samples of that path, the stale
    ones left out), read as hiding one when the upper exceeds the lower by
    :data:`HIDDEN_KINK_RATIO` or when either side has too few samples to tell.  The first onset of
    that path at or above the range may then be a later kink standing in for the hidden one: the
    half-contact onset when the freeze lies before it, the full-contact onset when the freeze lies
    in half contact and F^(X) above it is as stiff as a lock (:data:`FULL_CONTACT_RATIO`; else the
    hidden kink is the second finger's touch, no onset).  That onset's 1-sigma becomes at least
    half the range from the freeze's smallest X to it, so that the 2-sigma interval holds the whole
    hidden range.

    Parameters
    ----------
    pose : PoseResult
        Poses detected on the filled log.
    spans : tuple of FrozenSpan
        The freezes (:func:`find_frozen_readings`).
    position : ndarray
        X as read, before filling [m].
    force : ndarray
        F^ per sample [N].
    window : float
        Slope window of the detector [m].

    Returns
    -------
    (PoseResult, tuple of ContactOnset, tuple of (Path, float, float))
        The poses with widened onsets (``pose`` itself when none is), the widened onsets, and
        every hidden range ``(path, x_low, x_high)`` [m] that may hold a kink.
    """
    if not spans:
        return pose, (), ()
    stale = ~good_samples(position.size, spans)
    widen: dict[int, float] = {}
    ranges: list[tuple[Path, float, float]] = []
    for s in spans:
        lo, hi = sorted((float(position[s.start]), float(position[s.stop])))
        for code, path in ((1, Path.CLAMPING), (-1, Path.RELEASING)):
            if code not in pose.path[s.start:s.stop + 1]:
                continue
            on = (pose.path == code) & ~stale
            below = on & (position >= lo - window) & (position <= lo)
            above = on & (position >= hi) & (position <= hi + window)
            k_lo = _slope(position[below], force[below])
            k_hi = _slope(position[above], force[above])
            if k_lo is not None and k_hi is not None and k_hi <= HIDDEN_KINK_RATIO * max(k_lo, 0.0):
                continue
            ranges.append((path, lo, hi))
            # which onset the hidden kink may be: the first touch when the freeze lies before the
            # path's half-contact onset; the lock when it lies in half contact and F^(X) above it is
            # as stiff as a lock (else the kink is the second finger's touch, not an onset)
            half = next((j for j, o in enumerate(pose.onsets) if o.path == path and o.pose == Pose.HALF_CONTACT), None)
            full = next((j for j, o in enumerate(pose.onsets) if o.path == path and o.pose == Pose.FULL_CONTACT), None)
            if half is not None and pose.onsets[half].x >= lo - window:
                j = half
            elif half is None and full is None:
                continue  # no onset stands for it; the range is reported
            elif (full is not None and pose.onsets[full].x >= lo - window
                  and (k_lo is None or k_hi is None or k_hi > FULL_CONTACT_RATIO * max(k_lo, 0.0))):
                j = full
            else:
                continue
            o = pose.onsets[j]
            widen[j] = max(widen.get(j, 0.0), 0.5 * (max(o.x, hi) - lo))
    onsets = list(pose.onsets)
    hidden = []
    for j, sigma in sorted(widen.items()):
        if sigma > onsets[j].uncertainty:
            onsets[j] = dataclasses.replace(onsets[j], uncertainty=sigma)
            hidden.append(onsets[j])
    if not hidden:
        return pose, (), tuple(ranges)
    return dataclasses.replace(pose, onsets=tuple(onsets)), tuple(hidden), tuple(ranges)
