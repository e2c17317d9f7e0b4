"""A session log of several grasps, each analysed on its own.

A robot's log (``sensgrip serve --log``, a rig running grasp after grasp) holds several grasps,
often of different objects.  :func:`~sensgrip.estimation.analyze.analyze` reads a log as
repeated grasps of one object: the onsets of every clamping pass from the open gripper are
combined (their mean, said in a note, with a WARNING when they spread more than one object's
creep moves them).  Here the log is cut into grasps first and each is analysed alone.

Where a grasp starts: a clamping pass that starts at a turning point of X within
:data:`OPEN_MARGIN` of the log's open end (its smallest X), i.e. the gripper opened between the
grasps.  The cut is made at that turning point (the reading's extremum, :func:`label_paths`), so
each grasp holds its whole closing from the open gripper and its whole opening.  A reversal that
does not reopen the gripper that far (a re-grasp in contact, a force controller's back-off, a
slip) stays inside its grasp and is said in the session's notes: cut there, the next grasp would
start in contact and its first kink would be taken for a touch.

The pieces are views of the log's arrays; every estimate reads only the grasp's own samples (the
free path before its touch, its own passes), as if the grasp had been logged alone.

What belongs to the gripper and what to the grasp.  The gripper's: the hinges' stiffness factor
``g`` (the print), their relaxation law (relaxed fraction ``beta`` and time ``tau``: the material),
the stage's calibration.  The grasp's: the object, its placement, and the creep state the grasp
starts with (the hold and the opening of the grasps before it).  ``g``, ``beta`` and ``tau`` are still
fitted per grasp (:func:`~sensgrip.estimation.relaxation.fit_free_relaxation`), as measured on a
robot's short grasps (a controller closing at 2 mm/s to 2 N, opening at 1 A/s; 20 twin rigs x 4
grasps, ``benchmarks/session_robot_grasps.py``).  Their diameter stated at +-0.375 mm median
(worst +-0.98 mm) where it was off by 0.064 mm was not a loose ``g``: the detector missed the fast
release and the fit read its contact as free travel (g 1.45 against the twin's 1.2; in a scratch
probe, ``g`` held at the true 1.2 still left the offset at the onset +-0.13-0.23 mm).  With the fit
on free travel only (:mod:`sensgrip.estimation.relaxation`, "Samples used") each grasp's own fit
gives g 1.25 median (1.13-1.40, +-0.07) and the diameter +-0.115 mm median, off by 0.054 mm,
99 % within 2 sigma.  The detector has since found those releases too (:mod:`sensgrip.estimation.pose`,
"Fast releases": 79 of 80 releasing half-contact onsets, 0.015 mm median error, the one missing said in
the grasp's notes), which left these figures as they were.  What pooling was to buy: 9 of the 79
grasps were stated looser than 0.25 mm (worst +-0.70 mm, honestly: their errors lay within 2
sigma), e.g. a session's first grasp, from rested hinges, whose fit took tau 0.47 s where the same
rig's other grasps gave 6-7 s; a ``tau`` and ``g`` fitted over the session's grasps would have fixed
it.  Each grasp's fit now fits F̂'s shared errors under their prior
(:mod:`sensgrip.estimation.relaxation`, "Shared errors and uncertainty"), and that bought it per
grasp: g 1.227 median (1.215-1.302, +-0.025), the diameter +-0.063 mm median (worst +-0.198 mm),
off by 0.021 mm (worst 0.227 mm), 100 % within 2 sigma, none looser than 0.25 mm (stop 30), so the
session's grasps are still not pooled.  A pooled
``g`` is also less certain than the grasps' count suggests: F̂'s errors shared by every sample (the
calibration's, part of each grasp's ``g`` sigma) are common to all grasps and do not average out.

What the session adds is a check: the gripper's ``g`` is one, so grasps whose fitted ``g`` disagree
beyond chance (:func:`hinge_factor_check`) are said in the session's notes: a grasp that stands out
read contact as free travel, or the gripper changed between grasps.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from sensgrip.errors import InputError
from sensgrip.estimation.analyze import (
    AnalysisResult,
    analyze_arrays,
    check_size_model,
    gripper_of,
    measured_inputs,
    note_recorded_design,
)
from sensgrip.estimation.force import ForceCalibration
from sensgrip.estimation.pose import BRANCH_HYSTERESIS, METHODS, label_paths, path_runs
from sensgrip.estimation.size import SizeModel
from sensgrip.design.model import GripperDesign
from sensgrip.io.log import Log
from sensgrip.mechanics import GripperModel
from sensgrip.units import MM
from sensgrip.validation import require_choice, require_positive

__all__ = ["HINGE_CHECK_TAIL", "OPEN_MARGIN", "GraspSpan", "GraspAnalysis", "analyze_grasps", "hinge_factor_check",
           "split_grasps"]

#: how close to the log's open end (its smallest X) a turning point must lie to start a new grasp
#: [m]: 1 mm.  Less than the free travel before the first touch on every disk the nylon gripper
#: grasps from its open end (94 mm: 1.0 mm past X = 0, opened to -2.2 mm at -0.4 A, II.G2), so a
#: gripper that opens between grasps always starts one; more than a re-grasp or a force
#: controller's back-off in contact (tenths of a mm), which stay inside their grasp
OPEN_MARGIN = 1.0e-3
#: chi-square tail below which the grasps' hinge factors are said to disagree [-]: 1 %, so that a
#: session of agreeing grasps is flagged once in a hundred; the per-grasp sigmas hold F̂'s errors that
#: all grasps share and their differences cancel, so the test is conservative (it flags less often)
HINGE_CHECK_TAIL = 0.01


@dataclass(frozen=True, slots=True)
class GraspSpan:
    """One grasp's samples in a session log.

    Parameters
    ----------
    index : int
        Grasp number, from 1, in time order.
    start, stop : int
        First sample and one past the last (``slice(start, stop)`` of the log's arrays).
    t_start, t_stop : float
        Time of the first and the last sample [s].
    opens_from : float
        X at the grasp's first sample [m]: the turning point it starts from (the log's first
        sample for the first grasp).
    """

    index: int
    start: int
    stop: int
    t_start: float
    t_stop: float
    opens_from: float

    def __post_init__(self) -> None:
        if not (isinstance(self.index, int) and self.index >= 1):
            raise InputError(f"GraspSpan: index must be an integer >= 1, got {self.index!r}")
        if not (isinstance(self.start, int) and isinstance(self.stop, int) and 0 <= self.start < self.stop):
            raise InputError(f"GraspSpan: need 0 <= start < stop, got start={self.start!r}, stop={self.stop!r}")
        if not self.t_stop >= self.t_start:
            raise InputError(f"GraspSpan: t_stop ({self.t_stop!r} s) is before t_start ({self.t_start!r} s)")

    @property
    def samples(self) -> slice:
        """The grasp's samples of the log's arrays."""
        return slice(self.start, self.stop)

    @property
    def n_samples(self) -> int:
        """Samples in the grasp."""
        return self.stop - self.start


@dataclass(frozen=True, slots=True, eq=False)
class GraspAnalysis:
    """One grasp of a session: its span and its analysis, or why it has none.

    Parameters
    ----------
    span : GraspSpan
        Where the grasp lies in the log.
    result : AnalysisResult or None
        :func:`~sensgrip.estimation.analyze.analyze_arrays` on the grasp's samples; None when
        the grasp could not be analysed.
    error : str or None
        Why not (e.g. the slider moved less than two stiffness intervals), else None.
    """

    span: GraspSpan
    result: AnalysisResult | None
    error: str | None = None

    def __post_init__(self) -> None:
        if (self.result is None) == (self.error is None):
            raise InputError("GraspAnalysis: exactly one of result and error must be given")


def _grasp_starts(position: np.ndarray, codes: np.ndarray, open_margin: float) -> tuple[list[int], list[int]]:
    """Samples where a grasp starts, and the releasing -> clamping turns left inside a grasp (module notes).

    A grasp starts where the slider arrived at the open end before its closing: the first sample of
    the releasing pass from which X stays within :data:`BRANCH_HYSTERESIS` of the turn's.  Not the
    turn itself: while the gripper waits open the hinges' relaxation keeps opening it (34 um over a
    2 s dwell on the twin), so the extremum lies at the end of the wait, and the wait (the free
    gripper at rest, the start of its relaxation) belongs to the grasp it precedes, as in a log of
    that grasp alone."""
    x_open = float(np.min(position))
    starts, kept = [], []
    runs = path_runs(codes)
    for (a, b, code), (_, _, nxt) in zip(runs[:-1], runs[1:]):
        if code < 0 < nxt:
            turn = b - 1  # the turning sample belongs to the releasing branch that ends there
            if float(position[turn]) > x_open + open_margin:
                kept.append(turn)
                continue
            above = np.flatnonzero(position[a:turn + 1] > position[turn] + BRANCH_HYSTERESIS)
            starts.append(a + int(above[-1]) + 1 if above.size else a)
    return starts, kept


def split_grasps(t: np.ndarray, position: np.ndarray, *, open_margin: float = OPEN_MARGIN
                 ) -> tuple[tuple[GraspSpan, ...], tuple[str, ...]]:
    """Cut a session log into grasps (module notes).

    Parameters
    ----------
    t : numpy.ndarray
        Time per sample [s].
    position : numpy.ndarray
        Measured slider position X per sample [m].
    open_margin : float
        A turning point within this of the log's smallest X starts a grasp [m].

    Returns
    -------
    spans : tuple of GraspSpan
        The grasps, in time order, covering every sample once; one span (the whole log) when the
        gripper never reopened.
    notes : tuple of str
        The reversals left inside a grasp, in words.
    """
    owner = "split_grasps"
    open_margin = require_positive(owner, "open_margin", open_margin, "m")
    x = np.asarray(position)
    tt = np.asarray(t)
    if x.ndim != 1 or tt.shape != x.shape or x.size < 2:
        raise InputError(f"{owner}: t and position must be 1-D with one value per sample (>= 2), got shapes "
                         f"{tt.shape} and {x.shape}")
    starts, kept = _grasp_starts(x, label_paths(x), open_margin)
    cuts = [0, *[s for s in starts if s > 0], x.size]
    spans = tuple(GraspSpan(index=k + 1, start=a, stop=b, t_start=float(tt[a]), t_stop=float(tt[b - 1]),
                            opens_from=float(x[a]))
                  for k, (a, b) in enumerate(zip(cuts[:-1], cuts[1:])))
    notes = []
    if kept:
        where = ", ".join(f"{tt[k]:.3f} s (X = {x[k] / MM:.3f} mm)" for k in kept[:5]) + (", ..." if len(kept) > 5 else "")
        notes.append(f"the slider reversed towards opening {len(kept)} time(s) without reopening within "
                     f"{open_margin / MM:.3g} mm of the log's open end ({float(np.min(x)) / MM:.3f} mm): each is read as "
                     f"part of its grasp (a re-grasp, a back-off in contact, the stage ringing after a current step), not as "
                     f"a new grasp: {where}")
    return spans, tuple(notes)


def analyze_grasps(log: Log, calibration: ForceCalibration, design: GripperDesign | GripperModel | None = None,
                   size_model: SizeModel | None = None,
                   interval: float = 0.2e-3, *, method: str = "breakpoint", open_margin: float = OPEN_MARGIN,
                   progress: Callable[[int, int], None] | None = None) -> tuple[tuple[GraspAnalysis, ...], tuple[str, ...]]:
    """Each grasp of a session log analysed on its own (module notes).

    Parameters
    ----------
    log : Log
        Reads ``t_s``, ``i_vcm_a`` (or ``i_cmd_a``) and ``x_act_m`` only.
    calibration, design, size_model, interval, method
        As :func:`sensgrip.estimation.analyze.analyze`.
    open_margin : float
        A turning point within this of the log's smallest X starts a grasp [m].
    progress : callable, optional
        Called as ``progress(done, total)`` before the first grasp and after each one [grasps].

    Returns
    -------
    grasps : tuple of GraspAnalysis
        One per grasp, in time order; a grasp that cannot be analysed (too little travel, ...)
        carries the one-line reason instead of a result.
    notes : tuple of str
        The session's own notes (reversals left inside a grasp; grasps whose hinge factors disagree,
        :func:`hinge_factor_check`).

    Raises
    ------
    LogFormatError
        A needed channel is missing.
    InputError
        A bad calibration, design, interval or margin (the grasps' own faults are returned).
    """
    owner = "analyze_grasps"
    # what every grasp shares is checked once, so that an InputError below is the grasp's own
    if not isinstance(calibration, ForceCalibration):
        raise InputError(f"{owner}: calibration must be a ForceCalibration, got {type(calibration).__name__}")
    t, current, position, _ = measured_inputs(log, calibration.current_channel)
    gripper = gripper_of(design)
    check_size_model(owner, size_model, gripper)
    require_choice(owner, "method", method, METHODS)
    interval = require_positive(owner, "interval", interval, "m")
    spans, notes = split_grasps(t, position, open_margin=open_margin)
    out = []
    if progress is not None:
        progress(0, len(spans))
    for span in spans:
        s = span.samples
        try:
            res = analyze_arrays(t[s], current[s], position[s], calibration, gripper=gripper, size_model=size_model,
                                 interval=interval, method=method)
        except InputError as exc:
            # this grasp's own fault (a piece that hardly moves, a few samples at the log's end):
            # the others are still read
            out.append(GraspAnalysis(span, None, f"grasp {span.index}: {exc}"))
        else:
            out.append(GraspAnalysis(span, note_recorded_design(res, log, gripper)))
        if progress is not None:
            progress(len(out), len(spans))
    check = hinge_factor_check(out)
    return tuple(out), notes if check is None else (*notes, check)


def hinge_factor_check(grasps: Sequence[GraspAnalysis]) -> str | None:
    """A note when the grasps' hinge factors disagree beyond chance, else None (module notes).

    Parameters
    ----------
    grasps : sequence of GraspAnalysis
        A session's grasps; those whose free path gave a relaxation fit
        (:attr:`~sensgrip.estimation.analyze.AnalysisResult.relaxation`) are compared.

    Returns
    -------
    str or None
        The note: each grasp's ``g`` and 1-sigma, their inverse-variance mean, the chi-square and its
        tail; None with fewer than two fits or a tail above :data:`HINGE_CHECK_TAIL`.
    """
    fits = [(g.span.index, g.result.relaxation) for g in grasps
            if g.result is not None and g.result.relaxation is not None]
    fits = [(k, f.hinge_scale, math.sqrt(f.covariance[0][0])) for k, f in fits if f.covariance[0][0] > 0.0]
    if len(fits) < 2:
        return None
    value = np.array([v for _, v, _ in fits])
    weight = 1.0 / np.array([s for _, _, s in fits]) ** 2
    mean = float(np.sum(weight * value) / np.sum(weight))
    stat = float(np.sum(weight * (value - mean) ** 2))
    tail = float(chi2.sf(stat, len(fits) - 1))
    if tail >= HINGE_CHECK_TAIL:
        return None
    each = ", ".join(f"grasp {k} {v:.3f} +- {s:.3f}" for k, v, s in fits)
    return (f"WARNING: the grasps' hinge factors disagree beyond chance (chi-square {stat:.1f} on {len(fits) - 1} "
            f"degrees of freedom, tail {tail:.2g}; mean {mean:.3f}): {each}.  The hinges are the gripper's: a grasp "
            "that stands out read contact as free travel, or the gripper changed between grasps; its diameter and "
            "contact forces may be off by more than their sigma")
