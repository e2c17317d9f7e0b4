"""The streaming monitor's onsets: trigger, confirm with the offline detector, refine (module notes).

:class:`OnsetConfirmation` holds what :class:`~sensgrip.online.monitor.Monitor` needs to find a
grasp's contact onsets on its ring buffers, and nothing else: the trigger, the confirmation
attempts and a pending refinement.  It reads the monitor's rings and branch state (the monitor
calls it from its per-sample step, with itself as ``m``) and sets the monitor's onsets.  Both of
its schedules - a confirmation attempt after a trigger, a later refinement of a confirmed onset -
are one pattern, an attempt due ``lag`` samples after the branch's envelope reached a level, the
next one a step of the envelope further (:class:`EnvelopeSchedule`).

The onsets are the offline detector itself, :func:`sensgrip.estimation.pose.detect_contact_onsets`,
called on the window of the current clamping branch once the trailing stiffness has risen
through the method's level and the slider has gone far enough past it for the detector's hold
to be decidable.  A clamping branch that starts from the open end (as offline: its smallest X
within an interval of the smallest X seen - since the last lift-off, so that a long-lived
monitor also searches a later grasp that opens less than an earlier one) is searched; the
onset is the detector's, so it
matches the offline :func:`~sensgrip.estimation.analyze.analyze` with the same ``method`` on
the same samples (``open_skip`` = 0, the default; a controller starting at rest leaves out the
first millimetre, see :class:`MonitorConfig`).  Only the ``"threshold"`` method (thesis III.E) is streamed: its answer on
a window does not depend on samples beyond the hold, while the breakpoint method's BIC and
noise level are global to the path.  The event reports the onset sample and, in ``value``,
the sample that confirmed it (the detection latency).  A confirmation call costs the detector's
time on the window, which starts :data:`CONFIRM_REACH` before the trigger, or before the
half-contact onset for the full contact (the detector names a full contact only after the half
contact's held rise, which the window must then hold, as the whole branch does offline;
benchmarks/monitor_speed.py prints the largest call).  The detectors read the offline force:
with a calibration that holds the stage dynamics that is
:func:`~sensgrip.estimation.force.estimate_force_with_uncertainty` with the samples' times on
the window (from a half derivative window and the current's delay before it), so a confirmation
attempt waits a half-window (25 samples at 1 kHz) for the samples its last estimates need.  The
quasi-static force had put the threshold's half-contact onset 5.5 samples off offline's on the
twin's 92 mm disk (median, worst 23, on 20 seeds; 90 / 94 mm: 2 / 6.5, worst 33 / 13:
benchmarks/monitor_vs_offline.py), the offline force keeps it within one sample (0 on 60 of 60).  A window over a time gap has no uniform clock for the derivative
filter: it is read quasi-static, and the event's detail says so.  The threshold fires on the drive stiffness, and a
lagging second finger can keep one finger's contact below the level: on the controller's
2 mm/s approach on the twin (``sensgrip grasp``) the threshold's onset was the *second*
finger's, 0.65 mm late, on the 88 mm disk on 3 of 4 rigs (each calibrated on its own
Experiment 1), a diameter 1.4 mm too small.  So a confirmed
half-contact onset is located again (``refine``, default on) by the breakpoint detector on the
branch from its start to the latest sample it can read - the window holds the whole free
approach the breakpoint fit needs - and the breakpoint's onset replaces the threshold's when it
lies at or before it (the first touch cannot come after the level's).  The fit also needs an
interval of contact past the kink, which an Experiment-2 approach, where the threshold fires at
the first touch, does not yet hold at the confirmation (0.15 mm on the twin's 92 mm disk): the
event then carries the threshold's onset and says the refinement is pending, and the monitor
tries again on the samples it has seen, every :data:`_REFINE_STEP` of the branch from an
interval past the onset; the breakpoint's onset then replaces the threshold's with an
``ONSET_REFINED`` event (the onset's ``method`` says which detector located it, and the
diameter is read from it).  Where it cannot - the branch turns or restarts first, the grasp lifts
off, or :data:`CONFIRM_REACH` past the onset the fit has still found no kink before the
threshold's - a ``REFINE_SKIPPED`` event says why and the onset stays the threshold's.  A
refinement costs one detector call on the branch (~1-4 ms on a 3500-5000-sample approach here,
with the force estimate), once per grasp, or a few when it is retried.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from sensgrip.errors import InputError, SolverError
from sensgrip.estimation.force import estimate_force_with_uncertainty
from sensgrip.estimation.pose import (
    BIN_STEP,
    CONTACT_HOLD,
    ContactOnset,
    Path,
    Pose,
    closing_window,
    detect_contact_onsets,
)
from sensgrip.online.events import EventKind, MonitorEvent

if TYPE_CHECKING:  # the monitor calls in with itself; no import at run time (it imports this module)
    from sensgrip.online.monitor import Monitor

__all__ = ["CONFIRM_REACH", "EnvelopeSchedule", "OnsetConfirmation"]

#: envelope steps between two confirmation attempts after a trigger [m]: two encoder counts of 1 um
CONFIRM_STEP = 2.0e-6
#: travel before a trigger from which the detector's window starts [m]: five intervals of 0.2 mm,
#: so the window holds free-gripper samples below the level; it bounds a confirmation's cost
CONFIRM_REACH = 1.0e-3
#: attempts per trigger before it waits for the stiffness to fall below the level again [-]
CONFIRM_ATTEMPTS = 25
#: envelope steps between two attempts of a pending refinement [m]: 50 um, so that the attempts
#: between an interval past the onset and CONFIRM_REACH past it are at most 16 detector calls
REFINE_STEP = 50.0e-6
#: search states of the monitor (Monitor._search)
_HALF, _FULL, _DONE = 1, 2, 3


class EnvelopeSchedule:
    """Attempts due ``lag`` samples after the branch's envelope reached :attr:`level`, then every
    :attr:`step` of the envelope: the lag lets the force with the stage dynamics read the derivative
    filter's half-window after a sample (:mod:`sensgrip.online.monitor`, ``_lag``).

    Parameters
    ----------
    step : float
        Envelope travel from one attempt's level to the next [m].
    """

    __slots__ = ("step", "level", "due")

    def __init__(self, step: float) -> None:
        self.step = step
        self.level = math.inf  # envelope at which the next attempt is scheduled [m]
        self.due = -1  # good sample at which an attempt is due, -1 none

    def schedule(self, env: float, g: int, lag: int) -> None:
        """The envelope advanced to ``env`` at good sample ``g``: an attempt at ``g + lag`` once it reached the level."""
        if self.due < 0 and env >= self.level:
            self.level = env + self.step
            self.due = g + lag

    def take(self, g: int) -> bool:
        """Whether an attempt is due at good sample ``g`` (and then no longer)."""
        if self.due < 0 or g < self.due:
            return False
        self.due = -1
        return True


class OnsetConfirmation:
    """The onset search of one monitor (module notes): its trigger, attempts and schedules.

    State (all plain numbers, :meth:`state` / :meth:`from_state` for a snapshot): ``trigger``, the
    stiffness centre [m] that triggered the present search (NaN: not triggered); ``attempts``,
    confirmation attempts since; ``confirm_at``, their schedule; ``refining``, whether a
    refinement of the half-contact onset is pending, ``refine_at`` its schedule, ``ref_branch``
    the branch (its first good sample) it belongs to and ``ref_env`` that branch's envelope [m];
    ``ref_unfound``, whether an attempt that could read an interval of contact past the onset found
    no kink (the onset is then widened if the refinement is given up); ``ref_last``, a fast closing's
    onset as the last attempt located it [m] (NaN: none; :meth:`_refined`).
    """

    __slots__ = ("trigger", "attempts", "confirm_at", "refining", "refine_at", "ref_branch", "ref_env",
                 "ref_unfound", "ref_last")

    def __init__(self) -> None:
        self.confirm_at = EnvelopeSchedule(CONFIRM_STEP)
        self.refine_at = EnvelopeSchedule(REFINE_STEP)
        self.refining = False
        self.ref_branch = -1
        self.ref_env = -math.inf
        self.ref_unfound = False
        self.ref_last = math.nan
        self.new_branch()

    def new_branch(self) -> None:
        """A branch starts: the confirmation starts over (a pending refinement checks its branch itself)."""
        self.trigger = math.nan
        self.confirm_at.level = math.inf
        self.confirm_at.due = -1
        self.attempts = 0

    def state(self) -> tuple[float | int | bool, ...]:
        """Every field as a tuple of plain numbers (for :meth:`Monitor.snapshot`)."""
        return (self.trigger, self.attempts, self.confirm_at.level, self.confirm_at.due, self.refining,
                self.refine_at.level, self.refine_at.due, self.ref_branch, self.ref_env, self.ref_unfound,
                self.ref_last)

    @classmethod
    def from_state(cls, state: tuple[float | int | bool, ...]) -> OnsetConfirmation:
        """The search in the state of :meth:`state`."""
        c = cls()
        # a state of nine fields is a snapshot from before ref_unfound: no attempt had found "no kink"; of ten,
        # from before ref_last: no fast closing's attempt had located the onset
        (c.trigger, c.attempts, c.confirm_at.level, c.confirm_at.due, c.refining,
         c.refine_at.level, c.refine_at.due, c.ref_branch, c.ref_env, c.ref_unfound, c.ref_last) = (
            (*state, False, math.nan) if len(state) == 9 else (*state, math.nan) if len(state) == 10 else state)
        return c

    def search(self, m: Monitor, t: float, g: int, advanced: bool) -> list[MonitorEvent] | None:
        """Trigger on the trailing stiffness, confirm with the offline detector on the window.

        ``advanced``: sample ``g`` raised the branch's envelope (a new trailing stiffness).  An
        attempt is due ``_lag`` samples after the envelope reached the attempt's level (module notes:
        the force with the stage dynamics needs the derivative filter's half-window after a
        sample); it reads the samples up to ``g - _lag``."""
        if m._dir <= 0 or not m._from_open or m._search == _DONE or m._overflow:
            self.confirm_at.due = -1
            return None
        level = m.config.levels[0] if m._search == _HALF else m.config.levels[1]
        if advanced:
            if self.trigger != self.trigger:  # NaN: not triggered
                if m._k_trail > level and m._k_x >= m._x_at(m._branch_g) + m.config.open_skip:
                    self.trigger = m._k_x
                    # the detector's hold needs estimates up to the crossing + hold, i.e. data to + hold + interval/2
                    self.confirm_at.level = m._k_x + CONTACT_HOLD + m._half_int + CONFIRM_STEP
                    self.attempts = 0
                return None
            self.confirm_at.schedule(m._env, g, m._lag)
        if not self.confirm_at.take(g):
            return None
        self.attempts += 1
        found = self._confirm(m, g)
        if found is None:
            if self.attempts >= CONFIRM_ATTEMPTS or m._k_trail <= level:
                self.trigger = math.nan  # re-arm on the next rise through the level
            return None
        return found

    def _forces(self, m: Monitor, a: int, b: int) -> tuple[np.ndarray, str]:
        """F^ at the good samples ``a..b-1`` for the detectors, and "" or why it is eq 19's quasi-static one.

        With the calibration's stage dynamics it is :func:`estimate_force_with_uncertainty` with the
        samples' times, the offline analysis's force (inertia, damping and the current's delay),
        computed on the ring's samples from a half-window and the delay's reach before ``a`` to a
        half-window after ``b`` (the caller waited ``_lag`` samples for them), so that each sample's
        derivative filter reads the samples the offline filter reads."""
        idx = np.arange(a, b) & m._mask
        if m.config.calibration.dynamics is None:
            return m._rf[idx], ""
        lo = max(a - m._margin, m._g - m.config.buffer_size, 0)
        hi = min(b + m._lag, m._g)
        j = np.arange(lo, hi) & m._mask
        try:
            fe = estimate_force_with_uncertainty(m.config.calibration, m._ri[j], m._rx[j], m._rt[j])
        except InputError as exc:  # a time gap or a fault's dropped samples in the window: no uniform clock
            return m._rf[idx], f"the quasi-static force (eq 19 without the stage dynamics: {exc})"
        return np.array(fe.force[a - lo:b - lo]), ""

    def _confirm(self, m: Monitor, g: int) -> list[MonitorEvent] | None:
        a, b = m._branch_g, g - m._lag + 1
        if b - a < 3:
            return None
        idx = np.arange(a, b) & m._mask
        xs = m._rx[idx]
        # the window starts where the branch first passed its start + open_skip, or CONFIRM_REACH
        # before the trigger: an earlier rise through the level that held would have triggered and
        # been confirmed already, so the detector's first held rise is the same on the shorter window
        reach_from = self.trigger
        if m._half is not None:
            # the full contact: the detector names it only after a held rise through the half-contact
            # level, so the window holds the half contact's rise too (offline, the whole branch does)
            reach_from = min(reach_from, m._half.x)
        lo = max(float(xs[0]) + m.config.open_skip, reach_from - CONFIRM_REACH)
        start = int(np.argmax(xs >= lo)) if lo > xs[0] else 0
        if b - (a + start) < 3:
            return None
        idx = idx[start:]
        ff, why_static = self._forces(m, a + start, b)
        tt, xx = m._rt[idx], m._rx[idx]
        # onsets only, inside update(): the second touch's search (pose._second_touch) is not needed here
        res = detect_contact_onsets(tt, ff, xx, method=m.config.method, interval=m._interval,
                                    path=np.ones(idx.size, dtype=np.int64), levels=m.config.levels,
                                    seek_second_touch=False)
        out: list[MonitorEvent] = []
        for pose, kind in ((Pose.HALF_CONTACT, EventKind.HALF_CONTACT), (Pose.FULL_CONTACT, EventKind.FULL_CONTACT)):
            o = res.onset(pose, Path.CLAMPING)
            if o is None or (pose == Pose.HALF_CONTACT and m._half is not None) or \
                    (pose == Pose.FULL_CONTACT and m._full is not None):
                continue
            if pose == Pose.FULL_CONTACT and m._half is None:  # a full contact is only named after the half contact
                continue
            window = idx
            how = f"located by the {o.method} detector"
            pending = False
            if pose == Pose.HALF_CONTACT and m.config.refine:
                refined, why = self._refined(m, o, a, b)
                if refined is not None:
                    o, window = refined
                    how = "located by the breakpoint detector on the branch (refine)"
                else:
                    pending = True
                    how += f"; the breakpoint refinement is pending ({why})"
            if why_static:
                how += f"; read on {why_static}"
            j = int(window[o.index])
            sample = int(m._rk[j])
            onset = ContactOnset(pose=o.pose, path=o.path, x=o.x, t=o.t, uncertainty=o.uncertainty, index=sample,
                                 method=o.method)
            if pose == Pose.HALF_CONTACT:
                m._half = onset
                m._in_contact = True
                m._search = _FULL
                m._hold_ref = math.nan
                m._cache.clear()
                if pending:
                    # armed: the first attempt once the branch passed the onset by an interval
                    self.refining = True
                    self.refine_at.level = onset.x + m._interval + REFINE_STEP
                    self.refine_at.due = -1
                    self.ref_branch = m._branch_g
                    self.ref_unfound = False
                    self.ref_last = math.nan
            else:
                m._full = onset
                m._search = _DONE
            out.append(MonitorEvent(kind, sample, o.t, o.x, uncertainty=o.uncertainty,
                                    value=float(m._k - 1),
                                    detail=f"{pose.name.lower()} onset at X = {o.x:.6g} m, confirmed at sample "
                                           f"{m._k - 1}, {how}"))
        if out:
            self.trigger = math.nan
        return out or None

    def _refined(self, m: Monitor, onset: ContactOnset, a: int,
                 b: int) -> tuple[tuple[ContactOnset, np.ndarray] | None, str]:
        """The breakpoint detector's half-contact onset on the branch's good samples ``a..b`` and the
        window's ring indices, when it lies at or before the threshold's ``onset`` (module notes);
        else None and why."""
        idx = np.arange(a, b) & m._mask
        xs = m._rx[idx]
        start = int(np.argmax(xs >= float(xs[0]) + m.config.open_skip)) if m.config.open_skip > 0.0 else 0
        idx = idx[start:]
        reach = float(np.max(m._rx[idx])) - onset.x if idx.size else 0.0
        if idx.size < 3:
            return None, "the branch holds fewer than 3 samples"
        ff, _ = self._forces(m, a + start, b)
        try:
            res = detect_contact_onsets(m._rt[idx], ff, m._rx[idx], method="breakpoint",
                                        interval=m._interval, path=np.ones(idx.size, dtype=np.int64),
                                        seek_second_touch=False)
        except (InputError, SolverError) as exc:  # a window the breakpoint fit cannot use: keep the threshold's
            return None, f"the breakpoint fit failed on the branch: {exc}"
        o = res.onset(Pose.HALF_CONTACT, Path.CLAMPING)
        if o is None:
            return None, (f"the breakpoint detector found no contact on the branch, which reaches {reach:.3g} m past "
                          f"the threshold's onset (its fit wants {m._interval:.3g} m of contact past the kink)")
        if o.x > onset.x:
            return None, (f"the breakpoint detector's onset {o.x:.6g} m lies after the threshold's (the first touch "
                          "cannot come after the level's)")
        # a fast closing's touch is located over more of the branch past it than an interval (pose module notes,
        # "Fast closings"): located on less, it is not the touch offline finds on the whole branch.  And it is
        # taken once two attempts (a REFINE_STEP apart) agree: the window stops short of the branch's next kink,
        # and a partial branch can show one near its end that the whole branch does not (the twin's 1 rad/s
        # 92 mm grasp: a kink ~0.37 mm past the touch on the branch seen 0.6 mm past it, benchmarks/
        # monitor_vs_offline.py --angular-frequency 1)
        need = closing_window(m._rt[idx], m._rx[idx], o.x, interval=m._interval)
        if need > m._interval:
            if o.x < onset.x - CONFIRM_REACH:
                # the level's crossing lags a weak first touch by up to ~0.9 mm (refine_later's widening); a kink
                # farther back is the free path's, which a fast closing's partial branch can show and the whole one
                # does not (the same grasp, seed 3: -0.14 mm for a touch at 2.14 mm; slow closings matched offline
                # on 60 of 60 grasps without this rule, so it is left to the fast ones)
                return None, (f"the breakpoint detector's onset {o.x:.6g} m lies more than {CONFIRM_REACH:.3g} m "
                              "before the threshold's, farther than the level's crossing lags a touch")
            past = float(np.max(m._rx[idx])) - o.x
            last, self.ref_last = self.ref_last, o.x
            if past < need:
                return None, (f"the branch reaches {past:.3g} m past the breakpoint's onset, short of the {need:.3g} m "
                              "past it over which a closing this fast is located")
            if not abs(o.x - last) <= 0.5 * BIN_STEP:
                return None, (f"the breakpoint's onset {o.x:.6g} m of a closing this fast is taken once two attempts "
                              "agree")
        return (o, idx), ""

    def refine_later(self, m: Monitor, t: float, g: int, advanced: bool) -> list[MonitorEvent] | None:
        """A pending refinement of the half-contact onset (module notes): an attempt each
        :data:`REFINE_STEP` of the envelope from an interval past the threshold's onset, on the branch's
        samples seen so far; given up, with an event saying why, when the branch ends or has gone
        :data:`CONFIRM_REACH` past the onset."""
        half = m._half
        why = ""
        if m._branch_g == self.ref_branch and m._dir > 0:
            self.ref_env = m._env
        if half is None or not m._in_contact:
            why = "the grasp ended (lift-off) before the branch reached an interval past the onset"
        elif m._branch_g != self.ref_branch or m._dir <= 0:
            why = (f"the clamping branch ended {self.ref_env - half.x:.3g} m past the threshold's onset, short of "
                   f"the {m._interval:.3g} m of contact the breakpoint fit needs past the kink")
        elif m._overflow:
            why = f"the branch outgrew the {m.config.buffer_size}-sample ring buffer"
        if not why:
            if advanced:
                self.refine_at.schedule(m._env, g, m._lag)
            if not self.refine_at.take(g):
                return None
            found, why = self._refined(m, half, m._branch_g, g - m._lag + 1)
            if found is None and why.startswith("the breakpoint detector found no contact"):
                self.ref_unfound = True
            if found is not None:
                o, window = found
                sample = int(m._rk[int(window[o.index])])
                m._half = ContactOnset(pose=o.pose, path=o.path, x=o.x, t=o.t, uncertainty=o.uncertainty,
                                       index=sample, method=o.method)
                m._forget_diameters()
                self.refining = False
                return [MonitorEvent(EventKind.ONSET_REFINED, sample, o.t, o.x, uncertainty=o.uncertainty,
                                     value=float(m._k - 1),
                                     detail=f"half_contact onset located again by the breakpoint detector at X = "
                                            f"{o.x:.6g} m (the threshold's: {half.x:.6g} m) on the branch up to sample "
                                            f"{m._k - 1}")]
            if m._env < half.x + CONFIRM_REACH:
                return None
            why += f"; given up {CONFIRM_REACH:.3g} m past the onset"
        if half is not None and self.ref_unfound:
            # the level's crossing can lag a weak first touch by most of the window the detector
            # searched (a small disk near the stroke's end: the second finger's touch 0.93 mm after
            # the first crossed it, 85 mm, and the diameter read 82.90 +- 0.15 mm; user walkthrough):
            # the touch lies somewhere in that window, and the onset's sigma says so (the crossing is
            # kept: where the first touch is strong enough, on 88-94 mm, it is the touch itself)
            half = ContactOnset(pose=half.pose, path=half.path, x=half.x, t=half.t,
                                uncertainty=max(0.5 * CONFIRM_REACH, half.uncertainty), index=half.index,
                                method=half.method)
            m._half = half
            m._forget_diameters()
            why += (f"; the touch may lie anywhere in the {CONFIRM_REACH:.3g} m searched before the crossing: "
                    f"its 1-sigma is widened to {half.uncertainty:.3g} m")
        self.refining = False
        return [MonitorEvent(EventKind.REFINE_SKIPPED, half.index if half else m._k - 1,
                             half.t if half else t, half.x if half else m._x_good,
                             uncertainty=half.uncertainty if half else 0.0, value=float(m._k - 1),
                             detail=f"the half_contact onset stays the threshold's: {why}")]
