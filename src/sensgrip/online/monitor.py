"""Streaming monitor: one sample (t, I, X) at a time -> force, stiffness, pose and onsets, faults.

:class:`Monitor` runs inside a 1 kHz loop.  Everything it estimates comes from the estimation
package's public functions (it re-derives none of them); what is its own is the bookkeeping that
feeds them one sample or one window at a time:

* **Force** F^ per sample: :func:`sensgrip.estimation.force.estimate_actuator_force` (its scalar
  fast path).  Its 1-sigma: :func:`~sensgrip.estimation.force.estimate_force_with_uncertainty`
  costs ~2 ms a call (it rebuilds its variance polynomials), so the monitor calls it once, at
  construction, on a grid of (I, X) (:class:`~sensgrip.online.tables.SigmaTable`) and interpolates that grid bilinearly
  per sample (the band is a smooth polynomial in I and X; tests/online pin the interpolation to
  the function).  Outside the grid the function itself is called.  A kriging calibration's gain
  correction m(I) is tabulated once on the nodes the offline estimate uses
  (:class:`GainCorrectionTable`).  The per-sample force (the reading, the trailing stiffness
  and the trigger) is quasi-static: a calibration's stage dynamics (``m x'' + c x'`` and the
  current's delay) need a centred derivative window, i.e. a delay of half the window.  The
  detectors' windows are read with them (next items).
* **Drive stiffness** over the interval: eq 21 with the exact endpoint rule of
  :mod:`sensgrip.estimation.stiffness` (first passages of the branch's running extreme), on the
  *trailing* interval: when sample j advances the branch, ``a`` is the first passage of
  ``y_j - interval`` and ``b = j``, so the estimate is available at once and belongs to the
  interval's centre.  The first passages are kept in a buffer sorted by construction and searched
  with :func:`bisect.bisect_left`: this is the streaming wrapper the brief allows for an array
  function that cannot run per sample (``drive_stiffness`` costs ~50 us a call).  Its 1-sigma is
  the random part of F^ at both ends, ``sqrt(2) s / dX`` with the calibration's residual scatter
  s (the systematic part of F^'s band cancels in the difference).
* **Paths** (clamping / releasing): the zig-zag of :func:`sensgrip.estimation.stiffness.split_branches`
  with :data:`sensgrip.estimation.pose.BRANCH_HYSTERESIS`, sample by sample (same turning points).
* **Onsets**: the offline detector itself, called on the clamping branch's window once the
  trailing stiffness has risen through the level, and the breakpoint detector's refinement of a
  confirmed half-contact onset: :mod:`sensgrip.online.confirmation` (its module notes are the
  specification), which the per-sample step calls.
* **Diameter** and **contact forces**: :func:`~sensgrip.estimation.size.diameter_from_model` (or
  ``diameter_from_regression``) of the half-contact onset, and
  :func:`~sensgrip.estimation.contact_forces.estimate_contact_forces` at the current sample.  Both
  solve the gripper model (40 ms and 50-150 ms here), so they are computed on request
  (:meth:`Monitor.diameter`, :meth:`Monitor.contact_forces`), cached per grasp, never inside
  :meth:`Monitor.update`.
* **Diameter** by a size model on both fingers' touches (``predictor="finger_mean"``, the one
  ``sensgrip fit-size`` recommends): the monitor confirms the first finger's touch ~0.8 mm of travel
  before the second finger touches, so a diameter asked for then reads the first touch through the
  model's finger-lag line, the lag's scatter (the disk's placement) in its sigma.  Each later request
  looks for the second touch on the clamping branch held in the ring (the breakpoint detector's end of
  transition region I, as the contact forces' lag and offline's
  :func:`~sensgrip.estimation.size.regression_touches`), and once it is seen reads both touches, as
  ``analyze`` does; the grasp controller asks again at the hold's end and the Robotiq emulator with
  each solve of the contact forces.  ``python benchmarks/monitor_size_model.py`` (20 rigs x 88-95 mm,
  closed-loop grasps at 2 N and 2 mm/s, the model fitted on 90-94 mm grasps of 5 rigs, seeds 0-19 /
  20-39): on 90-94 mm the lag line's 0.020 (worst 0.084 / 0.074) mm becomes 0.010 / 0.009 (worst
  0.031 / 0.034) mm, 95 % within 2 sigma, as offline reads the same logs (0.011 / 0.009, worst 0.033 /
  0.030 mm).
* **Contact forces** (:meth:`Monitor.contact_forces`) are the leading finger's (the one that touched
  first), on the kinetostatic model at the diameter, with what the offline analysis measures and a
  stream can measure too: the **second finger's lag** is the width of transition region I, the
  breakpoint detector's on the clamping branch held in the ring, its 1-sigma both ends' in quadrature
  (:meth:`~sensgrip.estimation.pose.PoseResult.transition_width`, as offline; measured channels only; when it
  shows no second touch, the lag is the offline rule's unseen one: uniform over the travel since the
  first touch, narrowed by F^'s slope either side of it on the branch,
  :func:`~sensgrip.estimation.contact_forces.unseen_lag`), and the **hinge factor** s is read from F^ - at
  the confirmed lock (:func:`~sensgrip.estimation.contact_forces.hinge_scale_from_lock`), else at the
  present X (F^ over the model's two-finger force there).  Not modelled: the compliant disk, the hinges' creep frame
  (its unfitted 1-sigma, ``relaxation_sigma``, enters by a central difference), the encoder's reading
  error; for the rigid disk a locked grasp carries :data:`RIGID_DISK_REL_SIGMA` of its proximal force on
  both phalanges.  In half contact without a lock the factor read at X takes the hinges' relaxation since the
  touch (~0.2 mm of X over a 2 N grasp and its 1 s hold on the twin) for softer hinges and reads the
  leading proximal force 2-5 % high, the symmetric model (no factor, no lag) 2-3 % low: the estimate
  is their mean and half their difference a 1-sigma term (an empirical bracket on the twin, not a
  bound).  The 1-sigma adds F^'s, the lag's, the frame's and the lagging share's
  (:data:`~sensgrip.estimation.contact_forces.LAGGING_SHARE_REL_SIGMA`) by central differences of
  the whole estimate, s read again at each.  The dict says what it assumes (``model``) and whether
  to use it (``valid``; ``why``): not where the model puts the leading finger past its lock while no
  full-contact onset was confirmed (the lock the detector did not see: the split between the
  phalanges is unknown).  Before this the estimate was the symmetric model's with F^'s and the
  diameter's sigma only: 2.3 % low (worst 3.4 %) in half contact at a 0.6 % sigma (32 % within 2
  sigma), the locked leading finger's distal force ~48 % low.  Now (``python
  benchmarks/monitor_contact_forces.py [--force-n 3.5]``, 20 rigs x 87-95 mm, against the leading
  finger): at 2 N, half contact, the proximal force 0.5 % off median (worst 2.4 %), 100 % within 2
  sigma, the 40 grasps on 93 / 95 mm whose unseen lock the model shows marked not valid; at 3.5 N,
  the 40 confirmed locks: distal 1.0 % (2.5 %), 98 %, proximal (0.3 N) 5.3 % (9.2 %), 100 %; half
  contact 2.8 % (6.2 %), 100 %.
* **Lift-off**: after a contact, a releasing branch that opens past the half-contact onset by
  :data:`BRANCH_HYSTERESIS`.
* **Slip**: the object slides or gives way in the fingers, and the slider moves while the hold's
  *command* is unchanged.  The command is the current in an open-loop hold, and the force target
  in a force-regulated one (:class:`~sensgrip.online.controller.GraspController` moves the current
  to hold F^ at its target, so the current is never steady there; the controller passes its
  reference as ``update(..., force_target=)``: the robot's command, not a measurement).  In
  contact, once that command has stayed within ``steady_current`` / ``steady_force`` for
  ``settle_samples``, a slip is a travel of X within ``slip_window`` samples of more than
  ``slip_travel`` *beyond the hold's own drift*, the travel over the ``drift_samples`` before the
  window carried over it.  The test is armed once the hold is quiet - that statistic below
:data:`SLIP_QUIET` of the threshold for ``settle_samples`` -, at a hold's start (a held current
rings the stage on for a second) and after each slip (one slip, one event).  Why this and not the two other candidates: (i) plain travel at a steady
  command (the earlier test) is fooled by the creep of the printed hinges in a regulated hold: at a
  constant force the slider follows the creeping rest pose, up to 0.33 mm over a 4 s hold on a
  10 kN/m disk and 11 um in 50 ms (twin, benchmarks/slip_detection.py), against ~27 um in 50 ms for
  a 0.1 mm give-way; the creep is smooth (a 5 s time constant), so 0.1 s of it extrapolates over
  the window to within 6.5 um (the worst clean hold, regulated; 6 um at a held current).  (ii) Travel beyond what the drive stiffness explains from the change of F^
  adds nothing in a regulated hold, where F^ is held at the target both while the hinges creep
  and while the object slips, and it needs the drive stiffness in the present pose, which the
  monitor measures only on a clamping branch's advance (a hold does not advance it).  At a held
  current the same test holds (F^ changes there only through X: a slip is both "a drop of the
  holding force" and "an unexpected motion").  A slip slower than ``slip_travel`` per window over the drift (15 um in 50 ms,
  0.3 mm/s) is taken for creep.  On the twin (``python benchmarks/slip_detection.py``: 240 rigs,
  nylon and steel, 88 / 92 / 95 mm at 3 and 30 kN/m, 2 N): no false slip on 240 clean holds of
  4.5 s regulated + 4.5 s at the held current; a give-way of the disk's diameter by 0.1 / 0.2 mm
  under regulation flagged on 200 / 200, latency median 14 / 9 ms (worst 44 / 24 ms), by 0.05 mm
  on 58 %; at a held current 0.05 / 0.1 mm on 95 / 97 %.

Faults are events and the faulty samples are kept out of every estimate, so they cannot become
a contact: a **time gap** (more than ``gap_factor`` sample periods of ``rate_hz``), an **encoder glitch** (a
jump of more than ``glitch_step`` from the last good reading; after ``jump_confirm`` readings
that agree with each other it is an **encoder jump** and the branch restarts there), **current
saturation** (``|I| >= saturation_current``, the amplifier's limit), a **stuck encoder** (X
unchanged, bit for bit, over at least ``stuck_min_samples`` while the current moved by more than
``stuck_current``: the lightest contact stiffness would move the slider by many counts).  After a
jump or a stuck encoder the branch restarts, and a restarted branch that does not start from the
open end is never searched for onsets.

**Sample rate.**  The median of the stream's first :data:`RATE_CHECK_STEPS` time steps must be
``1 / rate_hz`` within :data:`RATE_RTOL`, or :meth:`Monitor.update` raises an InputError naming
both rates.  An error, not an event: a wrong rate is a setting, not a sensor fault, and nothing the
monitor counts in samples holds under it (the time-gap test flagged every sample of a 500 Hz stream
at the default 1 kHz, ``settle_samples`` and ``slip_window`` would last twice as long); raised
within the first few samples, before any grasp, it stops a field set-up at once with the fix
in words, where an event would let a wrongly set monitor run on.  A dropout burst later in the stream is a
fault like any other: :meth:`Monitor.update` returns each time gap as it comes, and the history
holds a run of time gaps with no other event between them as one entry (the first gap's sample and
time, ``value`` the samples missing over the run, the number of gaps in ``detail``), so a flaky
link cannot push the grasp's events out of the bounded history.

Memory is fixed: ring buffers of ``buffer_size`` samples (a clamping branch longer than that is
not searched, and says so), an event history of ``history`` events.  :meth:`Monitor.snapshot`
returns a frozen :class:`MonitorSnapshot`; :meth:`Monitor.restore` rebuilds a monitor that gives
the same output for the same samples.  A snapshot pickles (to hand it to another process or to save
it) and carries the fingerprint of the config it was taken with (:func:`config_fingerprint`: each
field by content, the calibration, the designs and the size model by a hash of their values, not by
the objects' identity, so a config built again from the same files matches); ``restore`` refuses a
snapshot of another config and names the fields that differ (a state read with another
calibration's forces or another design's levels would continue as nonsense).
"""

from __future__ import annotations

import math
from array import array
from bisect import bisect_left
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensgrip.devices.amplifier import AmplifierParams
from sensgrip.errors import InputError, ObjectSizeError, SolverError
from sensgrip.estimation.contact_forces import (
    LAGGING_SHARE_REL_SIGMA,
    UnseenLag,
    contact_force_table,
    estimate_contact_forces,
    hinge_scale_from_lock,
    unseen_lag,
)
from sensgrip.estimation.force import (
    DYNAMICS_WINDOW,
    SAMPLING_JITTER_RTOL,
    ForceCalibration,
    estimate_actuator_force,
)
from sensgrip.estimation.pose import (
    BRANCH_HYSTERESIS,
    CONTACT_THRESHOLD,
    FULL_CONTACT_THRESHOLD,
    ContactOnset,
    Path,
    Pose,
    PoseResult,
    detect_contact_onsets,
)
from sensgrip.estimation.relaxation import UNFITTED_RELAXATION_SIGMA
from sensgrip.estimation.size import (
    X_ZERO_REPEATABILITY,
    DiameterEstimate,
    SizeModel,
    diameter_from_model,
    diameter_from_regression,
    regression_touches,
)
from sensgrip.estimation.stiffness import LEVEL_RTOL
from sensgrip.mechanics import GripperModel
from sensgrip.online.confirmation import _HALF, OnsetConfirmation
from sensgrip.online.events import EventKind, MonitorEvent
from sensgrip.online.snapshot import MonitorSnapshot, fields_fingerprint
from sensgrip.online.tables import GainCorrectionTable, SigmaTable
from sensgrip.validation import require_bool, require_integer, require_number, require_positive

__all__ = ["STREAM_METHODS", "Monitor", "MonitorConfig", "MonitorReading", "MonitorSnapshot", "config_fingerprint"]

#: pose methods the monitor streams (module notes)
STREAM_METHODS = ("threshold",)
#: amplifier output limit [A], thesis 5.5.5 (sensgrip.devices.amplifier.AmplifierParams)
SATURATION_CURRENT = AmplifierParams().current_limit
#: default 1-sigma of the unmodelled relaxation offset at the onset [m] (the estimation's, with its source)
RELAXATION_SIGMA = UNFITTED_RELAXATION_SIGMA
_NO_EVENTS: tuple[MonitorEvent, ...] = ()
#: time steps at the start of a stream whose median is checked against ``rate_hz`` [-]: the median
#: of 8 steps is the rate's even when 3 of them are dropouts
RATE_CHECK_STEPS = 8
#: accepted deviation of that median step from ``1 / rate_hz`` [-]: the offline dynamics filter's
#: accepted deviation of a time step (sensgrip.estimation.force.SAMPLING_JITTER_RTOL)
RATE_RTOL = SAMPLING_JITTER_RTOL
#: slip test defaults (module notes, "Slip"; the figures are benchmarks/slip_detection.py's on clean twin
#: holds of both designs, disks 88-95 mm at 3 and 30 kN/m, regulated to 2 N and at a held current).
#: Samples from a steady command to the first window, and of quiet before the test is armed [-]
#: (the earlier default): a regulated hold's slider still closes by ~0.1 mm over the first ~0.15 s
#: after the reference reaches the target, and a held current rings the stage for ~1 s
SLIP_SETTLE = 200
#: samples of the drift measured before the window [-]: the creep's drift changes over seconds
#: (5 s time constant, twin.imperfections (c)), so 0.1 s of it extrapolates over the 50-sample window
SLIP_DRIFT = 100
#: travel beyond the drift within the window that is a slip [m]: the clean holds' largest while the
#: test is armed is ~6.5 um regulated and ~5.5 um at a held current; a 0.1 mm give-way of the disk's
#: diameter moves a regulated slider ~27 um in the first 50 ms
SLIP_TRAVEL = 15.0e-6
#: fraction of slip_travel under which a hold counts as quiet [-]: the test is armed after
#: settle_samples below it, at a hold's start and after a slip.  Without it the ringing of a held
#: current - the command frozen, the controller's damping gone, the stage's own 3 % left - read
#: 13 um at the first window (steel, 88 mm, seed 17), and after a give-way it crossed the threshold
#: again with either sign for ~1 s, one event per re-arm
SLIP_QUIET = 0.5
#: _loud_g when the hold is quiet (the test armed)
_NEVER = -(1 << 40)
#: what :meth:`Monitor.contact_forces` assumes (its ``model``; module notes, "Contact forces")
CONTACT_FORCE_MODEL = ("kinetostatic model at the diameter of the first touch; the leading finger; the second finger "
                       "lagging by the width of transition region I (breakpoint detector on the clamping branch; "
                       "unseen: uniform over the travel since the first touch, narrowed by F^'s slope either side "
                       "of it); hinge factor from F^ at this X, or at the confirmed lock; rigid disk; no hinge-creep "
                       "frame shift; no encoder reading-error removal")
#: 1-sigma of the locked proximal force for the rigid disk the monitor assumes, relative [-], applied to both
#: phalanges: on a printed disk (the twin's 3e4 N/m) the proximal force is 5-10 % below the rigid lock's on
#: 94-95 mm (sensgrip.estimation.contact_forces module notes, "a compliant disk"), which the monitor does not
#: measure (the branch fit needs the encoder-error removal of the offline analysis)
RIGID_DISK_REL_SIGMA = 0.05
#: band of an unchanged force target [N]: 25 mN, the force of the 5 mA current band (steady_current)
#: at ~5 N/A of dF^/dI (eq 19 of the twin stage's calibration, 4.8-5.1 N/A over the stroke); the
#: controller's reference ramp (10 N/s, 10 mN a sample) leaves it within 3 samples
STEADY_FORCE = 0.025


@dataclass(frozen=True, slots=True, eq=False)
class MonitorConfig:
    """Parameters of a :class:`Monitor`.

    Parameters
    ----------
    calibration : ForceCalibration
        The stage's force calibration.
    gripper : GripperModel or None
        The gripper, for the model-based diameter and the contact forces.
    size_model : SizeModel or None
        A diameter regression, preferred over the model when given; in the reading frame (``frame
        "reading"``: a stream has no relaxation fit).
    interval : float
        Drive-stiffness interval [m] (thesis 0.2 mm).
    rate_hz : float
        Nominal sample rate [Hz] (the time-gap test); the stream's first steps must match it
        (module notes, "Sample rate").
    method : str
        Pose method (:data:`STREAM_METHODS`).
    levels : (float, float)
        Half- and full-contact stiffness levels of the threshold method [N/m]: the trigger and
        the detector's levels.  Default the thesis's 400 N/m and 2 kN/m, set for the nylon
        gripper; a monitor for another design takes that design's
        (:func:`sensgrip.estimation.levels.design_contact_levels`, which
        :func:`sensgrip.online.controller.grasp_monitor_config` applies): a stiffer design's free
        gripper can stand above 400 N/m over the whole stroke, and the level is then never
        crossed from below.
    refine : bool
        Locate a confirmed half-contact onset again with the offline breakpoint detector on the
        clamping branch up to the confirming sample (:mod:`sensgrip.online.confirmation`).  The event still
        comes at the threshold's latency; its X, t and index are the breakpoint's.
    relaxation_sigma : float
        1-sigma of the hinges' relaxation offset at the onset, in slider travel [m], added to the
        model diameter's uncertainty: a stream has no free path both ways to fit it on
        (:mod:`sensgrip.estimation.relaxation`), so the model's inverse takes the onset as it
        is.  Default :data:`RELAXATION_SIGMA`.
    open_skip : float
        Travel from the start of a searched clamping branch that is left out of the search [m]
        (beyond the interval the offline detector skips itself).  0 searches what the offline
        analysis searches; a controller that starts from rest at the open end sets it (e.g.
        1 mm): the free gripper's stiffness can exceed the contact level within its first
        0.5 mm from the open end (estimation.pose module notes; the twin's 90 mm disk, seed 2),
        and no graspable object touches that early (the largest, 96.5 mm on the nylon preset, at X = 0,
        the as-built pose; the grasp controller starts open at X ~ -3 mm and skips to ~ -2 mm).
    starts_open : bool
        Whether the stream starts with the gripper open (a grasp does), so that its first
        clamping branch is searched for onsets; False for a log that starts part-way, such as an
        Experiment-2 log at the bias current (offline, that branch does not start from the
        log's open end either).
    buffer_size : int
        Samples held in the ring buffers (a power of two) [-]: 16384 = 16 s at 1 kHz.
    history : int
        Events kept in :attr:`Monitor.events` [-].
    sigma_grid : int
        Points per axis of the (I, X) grid of F^'s 1-sigma [-].
    gap_factor : float
        A step in t longer than this many periods is a time gap [-].
    glitch_step : float
        Largest plausible change of X between two samples [m]: 0.5 mm in 1 ms is 0.5 m/s, far
        above the stage's motion at the thesis's currents (mm/s).
    jump_confirm : int
        Consecutive readings that confirm a jump as a new level [-].
    saturation_current : float
        Current reading at which the amplifier is saturated [A] (1.45 A, thesis 5.5.5).
    stuck_current : float
        Change of current over a frozen reading that makes it a stuck encoder [A]: 0.05 A is
        0.25 N, which moves the slider by >= 8 um even against a 30 kN/m disk.
    stuck_min_samples : int
        Fewest identical readings before a stuck encoder is declared [-].
    steady_current : float
        Current band in which the current counts as steady for the slip test of an open-loop hold [A].
    steady_force : float
        Band of the force target in which it counts as unchanged for the slip test of a regulated hold
        [N] (module notes, "Slip").
    settle_samples : int
        Samples after the hold's command (the current, or the force target) became steady before slip
        is watched [-]: the stage's ringing and the regulator's approach to the target.
    slip_window : int
        Samples over which a slip's travel is measured [-].
    drift_samples : int
        Samples before the window over which the hold's own drift (the hinges' creep) is measured and
        extrapolated over the window [-]; at most ``settle_samples``.
    slip_travel : float
        Travel within ``slip_window``, beyond the extrapolated drift, that is a slip [m].
    """

    calibration: ForceCalibration
    gripper: GripperModel | None = None
    size_model: SizeModel | None = None
    interval: float = 0.2e-3
    rate_hz: float = 1000.0
    method: str = "threshold"
    levels: tuple[float, float] = (CONTACT_THRESHOLD, FULL_CONTACT_THRESHOLD)
    refine: bool = True
    relaxation_sigma: float = RELAXATION_SIGMA
    open_skip: float = 0.0
    starts_open: bool = True
    buffer_size: int = 16384
    history: int = 256
    sigma_grid: int = 129
    gap_factor: float = 1.5
    glitch_step: float = 0.5e-3
    jump_confirm: int = 3
    saturation_current: float = SATURATION_CURRENT
    stuck_current: float = 0.05
    stuck_min_samples: int = 5
    steady_current: float = 0.005
    steady_force: float = STEADY_FORCE
    settle_samples: int = SLIP_SETTLE
    slip_window: int = 50
    drift_samples: int = SLIP_DRIFT
    slip_travel: float = SLIP_TRAVEL

    def __post_init__(self) -> None:
        owner = "MonitorConfig"
        if not isinstance(self.calibration, ForceCalibration):
            raise InputError(f"{owner}: calibration must be a ForceCalibration, got {type(self.calibration).__name__}")
        if self.gripper is not None and not isinstance(self.gripper, GripperModel):
            raise InputError(f"{owner}: gripper must be a GripperModel, got {type(self.gripper).__name__}")
        if self.size_model is not None and not isinstance(self.size_model, SizeModel):
            raise InputError(f"{owner}: size_model must be a SizeModel, got {type(self.size_model).__name__}")
        if self.size_model is not None and self.size_model.frame != "reading":
            # a stream has no free path both ways to fit the hinges' relaxation on (relaxation_sigma below)
            raise InputError(f"{owner}: size_model reads the touches less the hinges' relaxation (frame "
                             f"{self.size_model.frame!r}), which a stream cannot fit; give a size model fitted on the "
                             "readings (fit-size without --frame relaxed), on grasps made as the monitor's are")
        if self.method not in STREAM_METHODS:
            raise InputError(f"{owner}: method must be one of {STREAM_METHODS} (the streamed pose methods), "
                             f"got {self.method!r}")
        if not (isinstance(self.levels, tuple) and len(self.levels) == 2):
            raise InputError(f"{owner}: levels must be a (half, full) pair of stiffness levels [N/m], got {self.levels!r}")
        levels = (require_positive(owner, "levels[0]", self.levels[0], "N/m"),
                  require_positive(owner, "levels[1]", self.levels[1], "N/m"))
        if not levels[1] > levels[0]:
            raise InputError(f"{owner}: levels must rise from half to full contact, got {self.levels!r} N/m")
        object.__setattr__(self, "levels", levels)
        for name, unit in (("interval", "m"), ("rate_hz", "Hz"), ("gap_factor", "-"), ("glitch_step", "m"),
                           ("saturation_current", "A"), ("stuck_current", "A"), ("steady_current", "A"),
                           ("steady_force", "N"), ("slip_travel", "m")):
            object.__setattr__(self, name, require_positive(owner, name, getattr(self, name), unit))
        size = require_integer(owner, "buffer_size", self.buffer_size, low=64)
        if size & (size - 1):
            raise InputError(f"{owner}: buffer_size must be a power of two, got {size}")
        object.__setattr__(self, "open_skip", require_number(owner, "open_skip", self.open_skip, "m", low=0.0))
        require_bool(owner, "starts_open", self.starts_open)
        require_bool(owner, "refine", self.refine)
        object.__setattr__(self, "relaxation_sigma",
                           require_number(owner, "relaxation_sigma", self.relaxation_sigma, "m", low=0.0))
        for name in ("history", "sigma_grid", "jump_confirm", "stuck_min_samples", "settle_samples", "slip_window",
                     "drift_samples"):
            object.__setattr__(self, name, require_integer(owner, name, getattr(self, name), low=1))
        if self.drift_samples > self.settle_samples:
            raise InputError(f"{owner}: drift_samples ({self.drift_samples}) must be at most settle_samples "
                             f"({self.settle_samples}): the drift is measured on the settled hold")
        if self.slip_window + self.drift_samples >= size:
            raise InputError(f"{owner}: slip_window + drift_samples ({self.slip_window + self.drift_samples}) must be "
                             f"shorter than buffer_size ({size})")


@dataclass(frozen=True, slots=True)
class MonitorReading:
    """What the monitor knows after the latest sample (uncertainties are 1-sigma).

    Parameters
    ----------
    index : int
        Samples fed so far minus one (the latest sample).
    t : float
        Its time [s].
    force, force_sigma : float
        F^ at the latest good sample and its 1-sigma [N].
    stiffness, stiffness_sigma : float
        Trailing drive stiffness and its 1-sigma [N/m]; NaN before the first interval.
    stiffness_x : float
        Centre of the stiffness interval [m]; NaN with the stiffness.
    position : float
        Latest good slider reading [m].
    path : int
        +1 clamping, -1 releasing, 0 before the first move beyond the hysteresis.
    pose : Pose
        Pose by the onsets confirmed so far.
    onsets : tuple of ContactOnset
        Onsets of the current grasp.
    good : bool
        Whether the latest sample was used (no fault).
    """

    index: int
    t: float
    force: float
    force_sigma: float
    stiffness: float
    stiffness_sigma: float
    stiffness_x: float
    position: float
    path: int
    pose: Pose
    onsets: tuple[ContactOnset, ...]
    good: bool


def config_fingerprint(config: MonitorConfig) -> dict[str, str]:
    """A fingerprint of each field of ``config``, by content (:func:`sensgrip.online.snapshot.fields_fingerprint`):
    two configs built apart from the same calibration file and design give the same fingerprint;
    any changed parameter changes it."""
    if not isinstance(config, MonitorConfig):
        raise InputError(f"config_fingerprint: config must be a MonitorConfig, got {type(config).__name__}")
    return fields_fingerprint(config)


#: ring buffers (numpy, size buffer_size) and first-passage buffers (array('d'), size buffer_size)
_RINGS = ("_rt", "_ri", "_rx", "_rf", "_rk")
_PASSAGES = ("_py", "_px", "_pf")
#: every scalar attribute (what a snapshot holds besides the buffers and events)
_SCALARS = (
    "_k", "_g", "_t_prev", "_t_last", "_x_good", "_has_good", "_x_raw", "_saturated", "_jump_n", "_jump_x",
    "_stuck_n", "_stuck_lo", "_stuck_hi", "_stuck", "_restart", "_force", "_sigma",
    "_k_trail", "_k_sigma", "_k_x", "_dir", "_hi", "_lo", "_ext", "_ext_g", "_branch_g", "_from_open",
    "_x_open", "_env", "_n_pass", "_search", "_half", "_full",
    "_in_contact", "_hold_ref", "_hold_regulated", "_steady_g", "_hold_travel", "_loud_g", "_good_last",
    "_grasp_id", "_overflow", "_first_steps", "_gap_run",
)
#: the onset search (OnsetConfirmation), held in a snapshot as its state() tuple
_SEARCH = "_onset_search"


class Monitor:
    """Streaming monitor of one gripper (module notes).

    Parameters
    ----------
    config : MonitorConfig
    """

    __slots__ = ("config", "events", "_params", "_mask", "_interval", "_half_int", "_tol", "_gap",
                 "_cache", "_sigma_of", "_gain_of", "_fingerprint", "_lag", "_margin", _SEARCH, *_RINGS, *_PASSAGES,
                 *_SCALARS)

    def __init__(self, config: MonitorConfig) -> None:
        if not isinstance(config, MonitorConfig):
            raise InputError(f"Monitor: config must be a MonitorConfig, got {type(config).__name__}")
        self.config = config
        self._fingerprint: dict[str, str] | None = None  # config_fingerprint(config), at the first snapshot
        n = config.buffer_size
        self._params = config.calibration.params
        self._mask = n - 1
        self._interval = config.interval
        self._half_int = 0.5 * config.interval
        self._tol = LEVEL_RTOL * config.interval
        self._gap = config.gap_factor / config.rate_hz
        dyn = config.calibration.dynamics
        # with stage dynamics the detectors read the offline force, whose derivative filter (a window of
        # DYNAMICS_WINDOW, odd, >= 5 samples: estimation.force's Savitzky-Golay filter) is centred: a
        # sample's force is known a half-window later (_lag), and it reads a half-window and the
        # current's delay before it (_margin)
        self._lag = 0 if dyn is None else max(int(round(DYNAMICS_WINDOW * config.rate_hz)) | 1, 5) // 2
        self._margin = 0 if dyn is None else self._lag + math.ceil(dyn.delay * config.rate_hz) + 1
        self._sigma_of = SigmaTable(config.calibration, config.saturation_current, config.sigma_grid)
        self._gain_of = GainCorrectionTable(config.calibration, config.saturation_current)
        self.events: deque[MonitorEvent] = deque(maxlen=config.history)
        for name in _RINGS:
            setattr(self, name, np.zeros(n))
        for name in _PASSAGES:
            setattr(self, name, array("d", bytes(8 * n)))
        self._k = 0  # samples fed
        self._g = 0  # good samples stored
        self._t_prev = self._t_last = math.nan
        self._first_steps: tuple[float, ...] | None = ()  # the first time steps until the rate is checked, then None
        self._gap_run = 0  # time gaps merged into the latest history entry (module notes, "Faults")
        self._onset_search = OnsetConfirmation()  # trigger, confirmation and refinement (online.confirmation)
        self._x_good = self._x_raw = math.nan
        self._has_good = False
        self._saturated = False
        self._jump_n = 0
        self._jump_x = math.nan
        self._stuck_n = 0
        self._stuck_lo = self._stuck_hi = 0.0
        self._stuck = False
        self._restart = False
        self._force = self._sigma = math.nan
        self._k_trail = self._k_sigma = self._k_x = math.nan
        self._x_open = math.inf
        self._grasp_id = 0
        self._cache: dict[str, Any] = {}
        self._new_branch(0, 0)
        self._search = _HALF
        self._half: ContactOnset | None = None
        self._full: ContactOnset | None = None
        self._in_contact = False
        self._hold_ref = math.nan  # the hold's command the slip test compares with: current [A] or force target [N]
        self._hold_regulated = False
        self._hold_travel = math.nan  # the slip test's latest travel beyond the drift [m], NaN while not watched
        self._loud_g = _NEVER  # after a slip: the latest sample whose travel passed SLIP_QUIET of the threshold
        self._steady_g = 0
        self._good_last = False

    # -- state ------------------------------------------------------------------------------------

    def _new_branch(self, start_g: int, direction: int) -> None:
        """Start a branch at good sample ``start_g`` (phase 0 when ``direction`` is 0)."""
        self._dir = direction
        self._branch_g = start_g
        self._hi = -math.inf
        self._lo = math.inf
        self._ext = math.nan
        self._ext_g = start_g
        self._env = -math.inf
        self._n_pass = 0
        self._onset_search.new_branch()
        self._overflow = False
        self._from_open = False
        self._k_trail = self._k_sigma = self._k_x = math.nan

    def snapshot(self) -> MonitorSnapshot:
        """The monitor's whole state, frozen and picklable (restore with :meth:`restore`)."""
        if self._fingerprint is None:
            self._fingerprint = config_fingerprint(self.config)
        scalars = {name: getattr(self, name) for name in _SCALARS}
        scalars[_SEARCH] = self._onset_search.state()
        buffers = {name: getattr(self, name) for name in _RINGS}
        buffers.update({name: np.frombuffer(getattr(self, name), dtype=float) for name in _PASSAGES})
        return MonitorSnapshot(scalars=scalars, buffers=buffers, events=tuple(self.events), config=self._fingerprint)

    @classmethod
    def restore(cls, config: MonitorConfig, snapshot: MonitorSnapshot) -> Monitor:
        """A monitor in the state of ``snapshot`` (same output for the same following samples).

        Raises
        ------
        InputError
            When ``config`` is not the config the snapshot's monitor ran with (compared by content,
            :func:`config_fingerprint`; the message names the fields that differ), or the snapshot
            holds another layout.
        """
        if not isinstance(snapshot, MonitorSnapshot):
            raise InputError(f"Monitor.restore: snapshot must be a MonitorSnapshot, got {type(snapshot).__name__}")
        if not isinstance(config, MonitorConfig):
            raise InputError(f"Monitor.restore: config must be a MonitorConfig, got {type(config).__name__}")
        mine = config_fingerprint(config)
        theirs = dict(snapshot.config)
        differ = sorted(name for name in set(mine) | set(theirs) if mine.get(name) != theirs.get(name))
        if differ:
            what = "; ".join(f"{name}: {theirs.get(name, 'absent')} in the snapshot, {mine.get(name, 'absent')} here"
                             for name in differ)
            raise InputError(f"Monitor.restore: the snapshot was taken with another config ({', '.join(differ)} "
                             f"differ: {what}); restore with the config its monitor ran with")
        m = cls(config)
        m._fingerprint = mine
        expected = {*_SCALARS, _SEARCH}
        if set(snapshot.scalars) != expected:
            # e.g. a snapshot from before the onset search moved to online.confirmation (its _trigger,
            # _due_g, _ref_due, ... are now one _onset_search entry) or before the slip test's state
            missing, extra = sorted(expected - set(snapshot.scalars)), sorted(set(snapshot.scalars) - expected)
            raise InputError(f"Monitor.restore: the snapshot was taken by another version of the monitor (its state "
                             f"lacks {missing or 'nothing'} and holds {extra or 'nothing'} that this one does not "
                             "know); restore it with the sensgrip it was taken with, or start a fresh monitor")
        if any(snapshot.buffers[name].shape != (config.buffer_size,) for name in (*_RINGS, *_PASSAGES)):
            raise InputError("Monitor.restore: the snapshot was taken with another buffer_size "
                             f"(expected {config.buffer_size} samples)")
        for name, value in snapshot.scalars.items():
            if name == _SEARCH:
                m._onset_search = OnsetConfirmation.from_state(value)
            else:
                setattr(m, name, value)
        for name in _RINGS:
            setattr(m, name, np.array(snapshot.buffers[name], dtype=float))
        for name in _PASSAGES:
            setattr(m, name, array("d", snapshot.buffers[name].tobytes()))
        m.events.extend(snapshot.events)
        return m

    # -- the per-sample step ----------------------------------------------------------------------

    def update(self, t: float, current: float, position: float,
               force_target: float | None = None) -> tuple[MonitorEvent, ...]:
        """Feed one sample; return the events it raised (usually none).

        Parameters
        ----------
        t : float
            Sample time [s], increasing.
        current : float
            Coil current reading [A].
        position : float
            Slider reading [m].
        force_target : float or None
            The force reference F^ is regulated to over this sample [N], when a controller
            regulates it (the robot's command, not a measurement: module notes, "Slip"); None when
            the current is the command (an open-loop hold, a ramp, a replayed log).

        Raises
        ------
        InputError
            A non-finite value or a time that does not increase.
        """
        if not (math.isfinite(t) and math.isfinite(current) and math.isfinite(position)):
            raise InputError(f"Monitor.update: t, current and position must be finite, got {t!r} s, {current!r} A, "
                             f"{position!r} m")
        if force_target is not None and not (isinstance(force_target, (int, float)) and math.isfinite(force_target)):
            raise InputError(f"Monitor.update: force_target must be a finite force [N] or None, got {force_target!r}")
        k = self._k
        out: list[MonitorEvent] | None = None
        cfg = self.config
        if k:
            dt = t - self._t_prev
            if dt <= 0.0:
                raise InputError(f"Monitor.update: t must increase, got {t!r} s after {self._t_prev!r} s")
            if self._first_steps is not None:
                self._check_rate(dt)
            if dt > self._gap:
                missing = round(dt * cfg.rate_hz) - 1
                out = [MonitorEvent(EventKind.DROPPED_SAMPLES, k, t, position, value=float(missing),
                                    detail=f"{missing} sample(s) missing before t = {t:.6g} s")]
        self._k = k + 1
        self._t_prev = t
        good = True
        # current saturation: the force model does not hold at the amplifier's limit
        if abs(current) >= cfg.saturation_current:
            good = False
            if not self._saturated:
                self._saturated = True
                out = (out or []) + [MonitorEvent(EventKind.CURRENT_SATURATION, k, t, position, value=current,
                                                  detail=f"current {current:.4g} A at the amplifier limit")]
        else:
            self._saturated = False
        # stuck encoder: a frozen reading while the current moves
        if position == self._x_raw:
            n_st = self._stuck_n + 1
            self._stuck_n = n_st
            if current < self._stuck_lo:
                self._stuck_lo = current
            elif current > self._stuck_hi:
                self._stuck_hi = current
            if (not self._stuck and n_st + 1 >= cfg.stuck_min_samples
                    and self._stuck_hi - self._stuck_lo > cfg.stuck_current):
                self._stuck = True
                self._restart = True
                moved = self._stuck_hi - self._stuck_lo
                out = (out or []) + [MonitorEvent(EventKind.STUCK_ENCODER, k, t, position, value=current,
                                                  detail=f"reading frozen at {position:.6g} m for {n_st + 1} samples "
                                                         f"while the current moved {moved:.3g} A")]
        else:
            self._stuck_n = 0
            self._stuck_lo = self._stuck_hi = current
            self._stuck = False
        self._x_raw = position
        if self._stuck:
            good = False
        # encoder glitch or jump
        if good and self._has_good:
            if abs(position - self._x_good) > cfg.glitch_step:
                if self._jump_n and abs(position - self._jump_x) <= cfg.glitch_step:
                    self._jump_n += 1
                else:
                    self._jump_n = 1
                    self._jump_x = position
                    out = (out or []) + [MonitorEvent(EventKind.ENCODER_GLITCH, k, t, position,
                                                      value=position - self._x_good,
                                                      detail=f"reading jumped {position - self._x_good:.4g} m")]
                if self._jump_n >= cfg.jump_confirm:
                    self._jump_n = 0
                    self._restart = True
                    out = (out or []) + [MonitorEvent(EventKind.ENCODER_JUMP, k, t, position,
                                                      value=position - self._x_good,
                                                      detail="the reading stayed at the new level: branch restarted")]
                else:
                    good = False
            else:
                self._jump_n = 0
        self._good_last = good
        if good:
            self._t_last = t
            more = self._good_sample(t, current, position, force_target)
            if more:
                out = (out or []) + more
        if out is None:
            return _NO_EVENTS
        self._record(out)
        return tuple(out)

    def _check_rate(self, dt: float) -> None:
        """Refuse a stream whose first steps' median is not ``1 / rate_hz`` (module notes, "Faults")."""
        steps = self._first_steps + (dt,)
        if len(steps) < RATE_CHECK_STEPS:
            self._first_steps = steps
            return
        self._first_steps = None
        median = float(np.median(steps))
        rate = self.config.rate_hz
        if abs(median * rate - 1.0) > RATE_RTOL:
            raise InputError(f"Monitor.update: the stream is sampled at {1.0 / median:.6g} Hz (median of its first "
                             f"{len(steps)} time steps, {median:.6g} s), but MonitorConfig(rate_hz={rate:g}) expects "
                             f"{1.0 / rate:.6g} s: give the rig's rate as rate_hz (the time-gap test and every "
                             "count of samples read it)")

    def _record(self, out: list[MonitorEvent]) -> None:
        """Append to the history; a time gap right after a time gap joins its entry (module notes, "Faults")."""
        events = self.events
        for e in out:
            if e.kind != EventKind.DROPPED_SAMPLES:
                events.append(e)
                continue
            last = events[-1] if events else None
            if last is None or last.kind != EventKind.DROPPED_SAMPLES or self._gap_run < 1:
                self._gap_run = 1
                events.append(e)
                continue
            self._gap_run += 1
            missing = last.value + e.value
            events[-1] = MonitorEvent(EventKind.DROPPED_SAMPLES, last.index, last.t, last.x, value=missing,
                                      detail=f"{self._gap_run} time gaps, {missing:.0f} sample(s) missing from "
                                             f"t = {last.t:.6g} s to {e.t:.6g} s (one history entry)")

    def gain_correction(self, current: float) -> float:
        """The calibration's gain correction m(I) [-] (F^ = F_eq19 + K_f(X) I m(I)); 0 without one."""
        return self._gain_of(current)

    def _good_sample(self, t: float, current: float, position: float,
                     force_target: float | None) -> list[MonitorEvent] | None:
        """Store one good sample and update force, path, stiffness, pose (module notes)."""
        out: list[MonitorEvent] | None = None
        f = estimate_actuator_force(self._params, current, position)
        p = self._params
        f += (f + p.k * (position - p.x0) - p.offset) * self._gain_of(current)  # K_f(X) I m(I)
        self._force = f
        self._sigma = self._sigma_of(current, position)
        g = self._g
        j = g & self._mask
        self._rt[j] = t
        self._ri[j] = current
        self._rx[j] = position
        self._rf[j] = f
        self._rk[j] = self._k - 1
        self._g = g + 1
        self._x_good = position
        self._has_good = True
        if self._restart:  # after a jump or a stuck encoder the data are not continuous
            self._restart = False
            self._new_branch(g, 0)
        if position < self._x_open:
            self._x_open = position
        if g - self._branch_g >= self._mask:
            self._overflow = True
        # -- path: the zig-zag of split_branches, one sample at a time ------------------------------
        d = self._dir
        h = BRANCH_HYSTERESIS
        if d == 0:
            if position > self._hi:
                self._hi = position
            if position < self._lo:
                self._lo = position
            if position - self._lo > h:
                self._start_direction(1, position, g)
            elif self._hi - position > h:
                self._start_direction(-1, position, g)
        elif d > 0:
            if position > self._ext:
                self._ext, self._ext_g = position, g
            elif self._ext - position > h:
                out = [self._turn(-1, t, g)]
        else:
            if position < self._ext:
                self._ext, self._ext_g = position, g
            elif position - self._ext > h:
                out = [self._turn(1, t, g)]
        d = self._dir
        advanced = d != 0 and self._passage(g, d * position, position, f)
        search = self._onset_search
        if advanced or search.confirm_at.due >= 0:
            more = search.search(self, t, g, advanced)
            if more:
                out = (out or []) + more
        if search.refining:
            more = search.refine_later(self, t, g, advanced)
            if more:
                out = (out or []) + more
        more = self._watch_contact(t, current, position, f, g, force_target)
        if more:
            out = (out or []) + more
        return out

    def _start_direction(self, d: int, position: float, g: int) -> None:
        self._dir = d
        self._ext, self._ext_g = position, g
        start = self._branch_g
        near_open = self._x_at(start) <= self._x_open + self._interval
        self._from_open = near_open and (start > 0 or self.config.starts_open)
        self._rebuild_passages(start, g)

    def _x_at(self, g: int) -> float:
        return float(self._rx[g & self._mask])

    def _turn(self, d: int, t: float, g: int) -> MonitorEvent:
        """A turning point at the branch's extreme: the new branch starts there."""
        turn_g = self._ext_g
        x_turn = self._x_at(turn_g)
        self._new_branch(turn_g, d)
        self._ext, self._ext_g = self._x_at(g), g
        # a releasing branch after a clamping one may be the next grasp's start; the open end is
        # judged on the branch's start
        self._from_open = x_turn <= self._x_open + self._interval
        self._rebuild_passages(turn_g, g)
        return MonitorEvent(EventKind.TURN, int(self._rk[turn_g & self._mask]), float(self._rt[turn_g & self._mask]),
                            x_turn, detail="clamping begins" if d > 0 else "releasing begins")

    def _rebuild_passages(self, start: int, stop: int) -> None:
        """First passages of the branch's samples start..stop-1 (at a branch start only)."""
        self._n_pass = 0
        self._env = -math.inf
        d = self._dir
        for g in range(start, stop):
            j = g & self._mask
            x = float(self._rx[j])
            self._passage(g, d * x, x, float(self._rf[j]))

    def _passage(self, g: int, y: float, x: float, f: float) -> bool:
        """Record a first passage if ``y`` raises the branch's envelope; trailing stiffness then."""
        if y <= self._env:
            return False
        self._env = y
        n = self._n_pass
        if n > self._mask:
            self._overflow = True
            return False
        py = self._py
        py[n] = y
        self._px[n] = x
        self._pf[n] = f
        self._n_pass = n + 1
        a = bisect_left(py, y - self._interval - self._tol, 0, n)
        if a < 1 or a >= n:
            # the level was reached by the branch's first sample (no crossing before it), or the
            # envelope jumped by more than the interval in one sample: no interval (edge)
            return False
        xa = self._px[a]
        dx = x - xa
        self._k_trail = (f - self._pf[a]) / dx
        self._k_sigma = math.sqrt(2.0) * self.config.calibration.residual_std / abs(dx)
        self._k_x = 0.5 * (x + xa)
        return True

    # -- onsets -----------------------------------------------------------------------------------

    def _watch_contact(self, t: float, current: float, position: float, f: float, g: int,
                       force_target: float | None) -> list[MonitorEvent] | None:
        """Lift-off and slip while in contact (module notes, "Lift-off" and "Slip")."""
        if not self._in_contact:
            self._hold_travel = math.nan
            return None
        half = self._half
        if self._dir < 0 and position < half.x - BRANCH_HYSTERESIS:
            self._in_contact = False
            self._search = _HALF
            self._half = self._full = None
            self._loud_g = _NEVER
            self._grasp_id += 1
            # a new grasp cycle: its open end is the lowest X from here on, not the lowest ever (a
            # later grasp that opens less, or creep that leaves the gripper a little more closed,
            # would otherwise never come "from the open end" again)
            self._x_open = position
            return [MonitorEvent(EventKind.LIFT_OFF, self._k - 1, t, position,
                                 detail=f"opened past the half-contact onset {half.x:.6g} m")]
        cfg = self.config
        self._hold_travel = math.nan
        # the hold's command: the force target under regulation, else the current itself
        regulated = force_target is not None
        ref, band = (force_target, cfg.steady_force) if regulated else (current, cfg.steady_current)
        if regulated != self._hold_regulated or not abs(ref - self._hold_ref) <= band:  # also for the NaN start
            self._hold_ref = ref
            self._hold_regulated = regulated
            self._steady_g = g
            # a new hold is watched once it is quiet: its first settle_samples of the statistic count as loud
            self._loud_g = g + cfg.settle_samples + cfg.slip_window
            return None
        w = cfg.slip_window
        if g - self._steady_g < cfg.settle_samples + w:
            return None
        mask = self._mask
        x_w = float(self._rx[(g - w) & mask])
        n_d = cfg.drift_samples
        # the hold's own drift (creep) over the drift_samples before the window, carried over the window
        drift = (x_w - float(self._rx[(g - w - n_d) & mask])) * (w / n_d)
        travel = position - x_w - drift
        self._hold_travel = travel
        if self._loud_g != _NEVER:
            # the hold is watched once quiet (below SLIP_QUIET of the threshold) for settle_samples: after
            # a slip, whose ringing (a held current) or tail (regulated) passes the threshold again - one
            # slip, one event -, and at a hold's start, where a held current can ring on for a second
            if abs(travel) > SLIP_QUIET * cfg.slip_travel:
                self._loud_g = g
            elif g - self._loud_g > cfg.settle_samples:
                self._loud_g = _NEVER
            if self._loud_g != _NEVER:
                self._hold_travel = math.nan  # not watched yet
                return None
        if not abs(travel) > cfg.slip_travel:
            return None
        self._loud_g = g
        if regulated:
            how = (f"at an unchanged force target of {force_target:.4g} N (F^ {f:.4g} N, "
                   f"{f - float(self._rf[(g - w) & mask]):+.3g} N over the window)")
        else:
            how = (f"at a steady {current:.4g} A (holding force changed by "
                   f"{f - float(self._rf[(g - w) & mask]):+.3g} N)")
        return [MonitorEvent(EventKind.SLIP, self._k - 1, t, position, value=travel,
                             detail=f"slider moved {travel:.3g} m in {w} samples beyond the hold's drift "
                                    f"({drift:+.3g} m) {how}")]

    # -- what the monitor knows -------------------------------------------------------------------

    @property
    def samples(self) -> int:
        """Samples fed so far."""
        return self._k

    @property
    def force(self) -> float:
        """F^ at the latest good sample [N]."""
        return self._force

    @property
    def onsets(self) -> tuple[ContactOnset, ...]:
        """Onsets of the current grasp (half, then full)."""
        return tuple(o for o in (self._half, self._full) if o is not None)

    @property
    def hold_travel(self) -> float:
        """The slip test's latest travel of X over the window beyond the hold's drift [m] (module notes,
        "Slip"); NaN while no settled hold is watched.  A slip is ``abs(hold_travel) > slip_travel``."""
        return self._hold_travel

    @property
    def in_contact(self) -> bool:
        """Whether a half-contact onset was confirmed and no lift-off followed."""
        return self._in_contact

    @property
    def pose(self) -> Pose:
        """Pose by the confirmed onsets: full / half contact once the branch's travel passed them."""
        if not self._in_contact:
            return Pose.NO_CONTACT
        x = self._x_good
        if self._dir > 0:
            x = max(x, self._env)
        if self._full is not None and x >= self._full.x:
            return Pose.FULL_CONTACT
        return Pose.HALF_CONTACT

    def reading(self) -> MonitorReading:
        """Everything the monitor knows after the latest sample."""
        return MonitorReading(index=self._k - 1, t=self._t_prev, force=self._force, force_sigma=self._sigma,
                              stiffness=self._k_trail, stiffness_sigma=self._k_sigma, stiffness_x=self._k_x,
                              position=self._x_good, path=self._dir, pose=self.pose, onsets=self.onsets,
                              good=self._good_last)

    def diameter(self) -> DiameterEstimate | None:
        """Object diameter from the grasp's half-contact onset (cached per grasp); None without a model.

        Solves the gripper model (tens of ms): call it when the answer is needed, not every sample.
        A size model on both fingers' touches (``finger_mean``) reads the first touch through its
        finger-lag line until the second finger's touch is seen: each call looks for it on the
        clamping branch held in the ring (the breakpoint detector's end of transition region I, as
        offline: :func:`~sensgrip.estimation.size.regression_touches`), and once it is seen reads
        both touches, as ``analyze`` does (module notes, "Diameter"; ``python
        benchmarks/monitor_size_model.py``).  A size model read beyond its calibration disks says so
        in the estimate's ``beyond_calibration`` (:func:`~sensgrip.estimation.size.extrapolation_note`
        words it).
        """
        cfg = self.config
        if cfg.size_model is None and cfg.gripper is None:
            return None
        o = self._half
        if cfg.size_model is not None and cfg.size_model.predictor == "finger_mean" and o is not None:
            second = self._second_touch()
            if second is not None and second[0] > o.x:
                both = f"diameter-{self._grasp_id}-{second}"
                if both not in self._cache:
                    self._cache[both] = diameter_from_regression(o.x, o.uncertainty, cfg.size_model, second=second)
                return self._cache[both]
        key = f"diameter-{self._grasp_id}-{o is not None}"
        if key not in self._cache:
            x, s = (None, None) if o is None else (o.x, o.uncertainty)
            if cfg.size_model is not None:
                # the first finger's touch only (no second touch seen yet): a size model on both fingers'
                # touches reads it through its finger-lag line (diameter_from_regression without `second`)
                self._cache[key] = diameter_from_regression(x, s, cfg.size_model)
            else:
                self._cache[key] = diameter_from_model(x, s, cfg.gripper,
                                                       model_sigma_x=math.hypot(X_ZERO_REPEATABILITY,
                                                                                cfg.relaxation_sigma))
        return self._cache[key]

    def contact_forces(self) -> dict[str, Any] | None:
        """Proximal and distal contact force of the leading finger at the latest good sample, with 1-sigma [N].

        None without a design, a diameter or a contact.  Solves the gripper model at the diameter
        (:func:`~sensgrip.estimation.contact_forces.estimate_contact_forces`, ten times) and runs the
        breakpoint detector on the clamping branch: on request only (module notes, "Contact forces").

        Returns
        -------
        dict or None
            ``proximal``, ``distal`` and their ``_sigma`` [N]; ``model`` (what the estimate assumes, in
            words), ``valid`` (False: the estimate is not to be used, ``why`` says why; "" when valid),
            ``finger_delay_m`` / ``finger_delay_sigma_m`` (the second finger's lag used [m]) and
            ``finger_delay_source`` (``transition_region_i`` or ``unseen``), ``hinge_scale`` and
            ``hinge_scale_sigma`` (the hinges' factor against the model read from F^ [-]).
        """
        cfg = self.config
        try:
            est = self.diameter()
        except ObjectSizeError:  # the onset is outside the model's range: no diameter, so no forces
            return None
        if cfg.gripper is None or est is None or est.diameter is None or not self._in_contact:
            return None
        try:
            return self._contact_forces(est.diameter, est.uncertainty or 0.0)
        except ObjectSizeError:
            return None

    def _forget_diameters(self) -> None:
        """Drop the cached diameters: the grasp's onset was located again or widened (the branch's fit and
        the second finger's touch, which do not depend on it, stay)."""
        for key in [k for k in self._cache if k.startswith("diameter-")]:
            del self._cache[key]

    def _second_touch(self) -> tuple[float, float] | None:
        """The second finger's proximal touch on the grasp's clamping branch and its 1-sigma [m]
        (:func:`~sensgrip.estimation.size.regression_touches` of the branch's fit), or None while none
        was seen.  Sought again on each request while the branch is held (it grows, and the fit with
        it); the last one seen is kept for the grasp once the branch has turned or left the ring."""
        key = f"second-touch-{self._grasp_id}"
        res, _ = self._clamping_branch()
        second = None if res is None else regression_touches(res)[1]
        if second is not None:
            self._cache[key] = second
        return self._cache.get(key)

    def _clamping_branch(self) -> tuple[PoseResult | None, tuple[np.ndarray, np.ndarray] | None]:
        """The breakpoint detector's pose on the clamping branch held in the ring, from the open end past
        ``open_skip`` to the latest sample it may read, and that branch's X and F^ [m, N]; (None, None)
        when no such branch is in the ring, (None, branch) when the fit cannot use it.  Kept for the
        latest sample: the diameter and the contact forces of one request read the same fit."""
        key = ("clamping-branch", self._grasp_id, self._g)
        kept = self._cache.get("clamping-branch")
        if kept is not None and kept[0] == key:
            return kept[1]
        a, b = self._branch_g, self._g - self._lag
        in_ring = a >= self._g - self.config.buffer_size
        found: tuple[PoseResult | None, tuple[np.ndarray, np.ndarray] | None] = (None, None)
        if self._dir > 0 and self._from_open and not self._overflow and b - a >= 3 and in_ring:
            idx = np.arange(a, b) & self._mask
            xs = self._rx[idx]
            skip = self.config.open_skip
            start = int(np.argmax(xs >= float(xs[0]) + skip)) if skip > 0.0 else 0
            ff, _ = self._onset_search._forces(self, a + start, b)
            idx = idx[start:]
            try:
                res = detect_contact_onsets(self._rt[idx], ff, self._rx[idx], method="breakpoint",
                                            interval=self._interval, path=np.ones(idx.size, dtype=np.int64))
            except (InputError, SolverError):  # a branch the fit cannot use: no second touch seen
                res = None
            found = (res, (self._rx[idx], ff))
        self._cache["clamping-branch"] = (key, found)
        return found

    def _finger_delay(self, diameter: float) -> tuple[float, float, str]:
        """The second finger's lag behind the first [m], its 1-sigma [m] and where it comes from (module
        notes, "Contact forces"): the width of transition region I by the breakpoint detector on the
        clamping branch, else unseen (uniform over the travel since the first touch, narrowed by F^'s
        slope either side of the touch on the branch, the model's at ``diameter`` [m]: offline's rule,
        contact_forces.unseen_lag)."""
        half = self._half
        res, branch = self._clamping_branch()
        lag = None if res is None else res.transition_width(Pose.HALF_CONTACT, Path.CLAMPING)
        if lag is not None and lag[0] > 0.0:
            return lag[0], lag[1], "transition_region_i"
        # offline's rule for a second touch not seen (sensgrip.estimation.analyze): anywhere from the first
        # touch to the travel since it, uniform, narrowed by the slope test where the branch is in the ring
        travel = max(self._x_good - half.x, 0.0)
        found = (UnseenLag.over(0.0, travel) if branch is None
                 else unseen_lag(*branch, half.x, half.x + travel, diameter, self.config.gripper,
                                 onset_sigma=half.uncertainty))
        return found.delay, found.sigma, "unseen"

    def _lock_force(self) -> tuple[float, float] | None:
        """F^ and its 1-sigma at the confirmed full-contact onset's sample [N], None if it left the ring."""
        full = self._full
        lo = max(self._branch_g, self._g - self.config.buffer_size)
        idx = np.arange(lo, self._g) & self._mask
        k = int(np.searchsorted(self._rk[idx], full.index))
        if k >= idx.size or int(self._rk[idx[k]]) != full.index:
            return None
        j = idx[k]
        return float(self._rf[j]), self._sigma_of(float(self._ri[j]), float(self._rx[j]))

    def _contact_forces(self, diameter: float, diameter_sigma: float) -> dict[str, Any]:
        """:meth:`contact_forces` at a diameter [m] and its 1-sigma [m] (module notes, "Contact forces")."""
        cfg = self.config
        gripper, half = cfg.gripper, self._half
        table = contact_force_table(gripper, diameter)
        pose = self.pose
        lock = self._lock_force() if pose == Pose.FULL_CONTACT and self._full is not None else None
        x0 = self._x_good

        def scale(force: float, delay: float, factor: float, shift: float = 0.0) -> float:
            # the hinges' factor s that makes the model's two fingers carry F^ (module notes): at the lock
            # when one was seen (hinge_scale_from_lock), else at this X in half contact
            if lock is not None:
                return hinge_scale_from_lock(lock[0] + (force - self._force), lock[1], diameter, gripper,
                                             finger_delay=delay, position_at_lock=self._full.x, onset_x=half.x,
                                             lagging_share_factor=factor)[0]
            x_al = table.aligned(np.array([x0 - shift]), half.x)
            unit = table.finger_force(x_al)[0] + (factor * table.lagging_finger_force(x_al, delay)[0] if delay > 0
                                                  else table.finger_force(x_al)[0])
            return force / unit if unit > 0.0 else 1.0

        def at(force: float, delay: float, factor: float, shift: float = 0.0, sigma_d: float = 0.0):
            return estimate_contact_forces(np.array([x0 - shift]), np.array([force]), 0.0, diameter, gripper,
                                           diameter_sigma=sigma_d, pose=np.array([int(pose)], dtype=np.int64),
                                           onset_x=half.x, stiffness_scale=scale(force, delay, factor, shift),
                                           finger_delay=delay, lagging_share_factor=factor)

        delay, delay_sigma, source = self._finger_delay(diameter)
        f, sf = self._force, self._sigma
        cf = at(f, delay, 1.0, 0.0, diameter_sigma)
        var = np.array([cf.proximal_sigma[0], cf.distal_sigma[0]]) ** 2
        # F^, the lag and the lagging finger's modelled share each move s and the split together: central
        # differences of the whole estimate (the estimate's own propagation holds s fixed)
        d_hi, d_lo = delay + delay_sigma, max(delay - delay_sigma, 0.0)  # a lag is >= 0
        frame = cfg.relaxation_sigma  # the hinges' creep moves X's frame against the onset's: unfitted in a stream
        for hi, lo, step in (((f + sf, delay, 1.0), (f - sf, delay, 1.0), 1.0),
                             ((f, delay, 1.0, frame), (f, delay, 1.0, -frame), 1.0),
                             ((f, d_hi, 1.0), (f, d_lo, 1.0), 2.0 * delay_sigma / max(d_hi - d_lo, 1e-300)),
                             ((f, delay, 1.0 + LAGGING_SHARE_REL_SIGMA), (f, delay, 1.0 - LAGGING_SHARE_REL_SIGMA), 1.0)):
            if hi == lo:
                continue
            a, b = at(*hi), at(*lo)
            var += (0.5 * step * np.array([a.proximal[0] - b.proximal[0], a.distal[0] - b.distal[0]])) ** 2
        value = np.array([cf.proximal[0], cf.distal[0]])
        if lock is None and delay > 0.0:
            # no lock to read the hinge factor at: the factor read at this X takes the hinges' relaxation since
            # the touch for softer hinges, and the symmetric reading needs no factor but ignores the lag; the
            # estimate is their mean, half their difference a 1-sigma (module notes, "Contact forces")
            sym = at(f, 0.0, 1.0)
            other = np.array([sym.proximal[0], sym.distal[0]])
            var += (0.5 * (value - other)) ** 2
            value = 0.5 * (value + other)
        if pose == Pose.FULL_CONTACT:
            # the rigid disk the monitor assumes: a compliant one lets the locked finger roll on, its proximal
            # force 5-10 % below the rigid lock's and the distal one up by about as much [N]
            var += (RIGID_DISK_REL_SIGMA * value[0]) ** 2
        s = scale(f, delay, 1.0)
        s_sigma = abs(scale(f + sf, delay, 1.0) - scale(f - sf, delay, 1.0)) / 2.0
        unseen = cf.unseen_lock is not None and bool(cf.unseen_lock[0])
        why = ""
        if unseen:
            why = ("the model puts the leading finger past its lock (its distal phalanx touching) where no full-contact "
                   "onset was confirmed: how F^ splits between the phalanges is not known")
        elif pose == Pose.FULL_CONTACT and lock is None:
            why = "the full-contact onset's sample left the ring buffer: no hinge factor at the lock"
        return {"proximal": float(value[0]), "distal": float(value[1]),
                "proximal_sigma": float(math.sqrt(var[0])), "distal_sigma": float(math.sqrt(var[1])),
                "model": CONTACT_FORCE_MODEL, "valid": not why, "why": why,
                "finger_delay_m": delay, "finger_delay_sigma_m": delay_sigma, "finger_delay_source": source,
                "hinge_scale": s, "hinge_scale_sigma": s_sigma}
