"""The whole chain on one log: coil current and slider position -> force, stiffness, pose, size, contact forces.

:func:`analyze` reads only ``t_s``, ``i_vcm_a`` (or ``i_cmd_a`` when no current is measured) and
``x_act_m`` through :meth:`sensgrip.io.log.Log.channel` (which refuses ``true_*`` channels) and
never the metadata, so a twin log and the same three columns exported as a plain CSV give the
same result.  It is wiring only; each step is an array function a streaming monitor can call on
one window at a time:

1. F^ and its 1-sigma: :func:`~sensgrip.estimation.force.estimate_force_with_uncertainty`;
2. paths: :func:`~sensgrip.estimation.pose.label_paths` on the position;
3. pose, onsets, transition regions: :func:`~sensgrip.estimation.pose.detect_contact_onsets`, each
   path's first touch moved to where it lies on the reading less the encoder's periodic error, fitted
   on the free path before it through F^'s own response
   (:func:`~sensgrip.estimation.reading_error.corrected_stretch`, when the calibration holds the
   scale's lines);
4. drive stiffness per branch: :func:`~sensgrip.estimation.local_stiffness.local_drive_stiffness`
   (and its median per pose, samples within half an interval of an onset left out);
5. object diameter from the first clamping half-contact onset (the thesis's choice, III.E): the
   regression of a size file (:func:`~sensgrip.estimation.size.diameter_from_regression`) when
   given, else the inverse of the design's kinetostatic model
   (:func:`~sensgrip.estimation.size.diameter_from_model`) when a design is given.  The model
   path first removes the hinges' relaxation offset at the onset, fitted to the log's own free
   path (:func:`~sensgrip.estimation.relaxation.fit_free_relaxation`): the model knows the
   unrelaxed gripper, and on the twin the offset reaches 0.1 mm at the onset (0.2 mm of
   diameter).  When the clamping pass locks (a full-contact onset), the model's inverse at that
   onset serves instead (:func:`~sensgrip.estimation.size.diameter_from_model`,
   ``contact="distal"``: half the proximal onset's dd/dX, a fraction of its relaxation and
   placement error; ``diameter_proximal`` keeps the proximal one, ``diameter_distal`` this one;
   their inverse-variance combination was measured and adds nothing,
   ``benchmarks/diameter_full_contact.py``).  That onset is read on X less the encoder's periodic error and
   less ``w s``, the free path's relaxation offset at the onset times the weight ``w`` the
   full-contact branch measures, on a disk of the stiffness that branch measures (the proximal
   phalanx's indentation moves the distal touch by 5-30 um); its sigma holds the onset's, the
   relaxation offset's and weight's, the periodic error removal's, the stiffness's and the reading's
   zero (:data:`~sensgrip.estimation.size.X_ZERO_REPEATABILITY`).  The branch fit reads the
   diameter, so the chain reads the lock (hinge factor, branch fit) at the proximal diameter for
   those readings and again at the full-contact one; what does not read the diameter (X less the
   encoder's error, the kink of X(F^)) is done once, and the contact forces only at the diameter
   reported.  A grasp without a lock, or whose branch gives no stiffness, keeps
   the proximal onset and says so in the notes.  (The streaming monitor,
   :mod:`sensgrip.online.monitor`, stays on the proximal onset.)  The regression path does not
   remove the relaxation: its calibration disks carried the same relaxation when it was fitted, as
   the thesis's did;
6. contact forces (:func:`~sensgrip.estimation.contact_forces.estimate_contact_forces`, the
   kinetostatic method; when a clamping distal onset is detected, the hinge factor from the force
   at the lock, the kink of X(F^) there, and the disk's contact stiffness from the full-contact
   branch, all on X less the encoder's periodic reading error identified on the clamping
   half-contact pass before the lock), reported at the end of clamping: the sample of largest X
   on the clamping path.

Nothing is guessed: a grasp with no detected onset has no diameter and no contact forces.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from sensgrip.design.model import GripperDesign, PhalanxRole
from sensgrip.errors import ConvergenceError, InputError, LogFormatError, ObjectSizeError, SolverError
from sensgrip.estimation.contact_forces import (
    LAGGING_SHARE_REL_SIGMA,
    BranchFit,
    ContactForceEstimate,
    EncoderErrorFit,
    encoder_error_from_pass,
    estimate_contact_forces,
    fit_full_contact_branch,
    hinge_scale_from_lock,
    lagging_free_scale,
    lock_from_branch,
    unseen_lag,
)
from sensgrip.estimation.clock import fit_log_clock
from sensgrip.estimation.encoder_faults import (
    FrozenSpan,
    fill_frozen,
    find_frozen_readings,
    find_glitched_readings,
    gap_spans,
    good_samples,
    hidden_cause,
    widen_hidden_onsets,
)
from sensgrip.estimation.force import (
    DYNAMICS_WINDOW,
    ForceCalibration,
    ForceEstimate,
    estimate_force_and_motion,
    estimate_force_with_uncertainty,
    force_error_modes,
    slider_motion,
)
from sensgrip.estimation.levels import design_contact_levels
from sensgrip.estimation.local_stiffness import (
    LocalStiffnessResult,
    branch_periods,
    kernel_support,
    pooled_drive_stiffness,
)
from sensgrip.estimation.pose import (
    BIN_STEP,
    CONTACT_THRESHOLD,
    ESTIMATED_POSES,
    FULL_CONTACT_THRESHOLD,
    ContactOnset,
    Path,
    Pose,
    PoseResult,
    detect_contact_onsets,
    label_paths,
    path_runs,
)
from sensgrip.estimation.reading_error import CorrectedStretch, corrected_stretch
from sensgrip.estimation.relaxation import (
    UNFITTED_RELAXATION_SIGMA,
    UNRESOLVED_OFFSET_SIGMA,
    FreeRelaxationFit,
    fit_free_hinge_scale,
    fit_free_relaxation,
)
from sensgrip.estimation.size import (
    X_ZERO_REPEATABILITY,
    DiameterEstimate,
    SizeModel,
    diameter_from_model,
    diameter_from_regression,
    extrapolation_note,
    model_onset,
    regression_touches,
)
from sensgrip.io.checks import array_unit_problems
from sensgrip.io.log import Log
from sensgrip.mechanics import GripperModel, free_drive_stiffness
from sensgrip.units import MM
from sensgrip.validation import as_signal, readonly_owned, require_positive, require_same_length

__all__ = ["AnalysisResult", "analyze", "analyze_arrays", "contact_forces_along", "measured_inputs", "relaxed_touches"]

#: X before the clamping distal onset where the encoder-error pass ends [m]: the kink of the lock
#: (half-contact stiffness to ~2e4 N/m) must stay out of its smooth trend; the onset is located to
#: ~0.02 mm (the benchmark's onset row), so 0.05 mm keeps it out with margin at ~2 % of the pass
ENCODER_LOCK_MARGIN = 0.05e-3
#: factor of the disk stiffness either side of the measured one for the indentation's share of the
#: full-contact diameter's sigma (the onset against ln k is smooth: the indentation is ~F/k)
INDENTATION_STEP = 1.1
#: current channels an estimator may read, in order of preference
CURRENT_CHANNELS = ("i_vcm_a", "i_cmd_a")


@dataclass(frozen=True, slots=True, eq=False)
class AnalysisResult:
    """Everything :func:`analyze` found in one log.

    Parameters
    ----------
    t, position, current : numpy.ndarray
        The measured inputs [s], [m], [A]; X with the stale samples of ``frozen_readings`` filled.
    force : ForceEstimate
        F^ and its 1-sigma per sample [N].
    pose : PoseResult
        Per-sample pose and path, onsets, transition regions.
    stiffness : tuple of LocalStiffnessResult
        Local-regression drive stiffness of every branch long enough for the interval.
    stiffness_median : dict
        Pose -> median drive stiffness [N/m], None when the pose was not seen.
    diameter : DiameterEstimate or None
        Object diameter (its ``diameter`` None when no onset was detected); None when neither a
        size model nor a design was given.
    contact_forces : ContactForceEstimate or None
        Contact forces per sample of one finger, None without a diameter and a design.
    end_of_clamping : int or None
        Sample of largest X on the clamping pass the contact forces were read on (the lock's,
        else the first touch's), where they are reported.
    interval : float
        Stiffness interval [m].
    notes : tuple of str
        Why a figure is missing, in words.
    relaxation : FreeRelaxationFit or None
        The hinges' relaxation fitted to the free path (with a design and no size model, or a size
        model in the ``relaxed`` frame).
    relaxation_at_onset : tuple of float or None
        The relaxation offset and its 1-sigma at the clamping proximal onset [m], removed from the
        onset before the model's inverse (or the relaxed size model's regression).
    diameter_proximal : DiameterEstimate or None
        The model's inverse at the proximal onset alone (with a design and no size model); ``diameter``
        is it when the grasp gave no full-contact diameter.
    diameter_distal : DiameterEstimate or None
        The model's inverse at the clamping full-contact onset, None without one (module notes, step 5).
    frozen_readings : tuple of FrozenSpan
        Freezes of the encoder reading found in the log, whose stale samples every estimate reads
        filled (:func:`~sensgrip.estimation.encoder_faults.fill_frozen`), and the log's gaps (``kind="gap"``,
        :func:`~sensgrip.estimation.encoder_faults.gap_spans`: samples missing, nothing filled).
    """

    t: np.ndarray
    position: np.ndarray
    current: np.ndarray
    force: ForceEstimate
    pose: PoseResult
    stiffness: tuple[LocalStiffnessResult, ...]
    stiffness_median: dict[Pose, float | None]
    diameter: DiameterEstimate | None
    contact_forces: ContactForceEstimate | None
    end_of_clamping: int | None
    interval: float
    notes: tuple[str, ...] = ()
    relaxation: FreeRelaxationFit | None = None
    relaxation_at_onset: tuple[float, float] | None = None
    diameter_proximal: DiameterEstimate | None = None
    diameter_distal: DiameterEstimate | None = None
    frozen_readings: tuple[FrozenSpan, ...] = ()

    def __post_init__(self) -> None:
        for name in ("t", "position", "current"):
            # a Log's channels are frozen arrays it owns: kept (240 MB less at 1e7 samples); a
            # caller's writeable array is copied
            object.__setattr__(self, name, readonly_owned(getattr(self, name)))
        if not (self.t.shape == self.position.shape == self.current.shape == self.force.force.shape):
            raise InputError("AnalysisResult: t, position, current and force must have one value per sample")

    @property
    def onsets(self) -> tuple[ContactOnset, ...]:
        """The detected contact onsets."""
        return self.pose.onsets

    def contact_forces_at_end_of_clamping(self) -> dict[str, float] | None:
        """Proximal and distal contact force and their 1-sigma at the end of clamping [N], or None."""
        cf, k = self.contact_forces, self.end_of_clamping
        if cf is None or k is None:
            return None
        return {"proximal": float(cf.proximal[k]), "distal": float(cf.distal[k]),
                "proximal_sigma": float(cf.proximal_sigma[k]), "distal_sigma": float(cf.distal_sigma[k])}


def measured_inputs(log: Log, current_channel: str | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """``(t, current, position, current_channel)`` from the channels an estimator may read.

    Parameters
    ----------
    log : Log
        The log.
    current_channel : str, optional
        The current reading the calibration was fitted on (``ForceCalibration.current_channel``):
        read it, and refuse a log that holds only the other.  Default: ``i_vcm_a`` when present,
        else ``i_cmd_a``.

    Raises
    ------
    LogFormatError
        One line naming what is missing; a log holding the quantities only as ground truth
        (``true_*``) is told so; a log without the calibration's current reading names it; an
        Experiment 1 log of step averages (metadata ``rows``) is no grasp.
    """
    if not isinstance(log, Log):
        raise InputError(f"analyze: log must be a sensgrip Log, got {type(log).__name__}")
    if log.metadata.get("rows") is not None:
        # an Experiment 1 log: one settled row per (weight, current) step, the gripper decoupled; read
        # as a grasp it gave "no contact detected" from two dozen rows, with exit 0
        raise LogFormatError("the log holds step averages (metadata 'rows': an Experiment 1 calibration log), not a "
                             "grasp's samples; give it to sensgrip calibrate, and a grasp log to analyze")
    if current_channel is not None and current_channel not in CURRENT_CHANNELS:
        raise InputError(f"analyze: current_channel must be one of {CURRENT_CHANNELS}, got {current_channel!r}")
    names = set(log.measured_names)
    current = next((c for c in CURRENT_CHANNELS if c in names), None)
    missing = ([] if current is not None else ["i_vcm_a (or i_cmd_a)"]) + ([] if "x_act_m" in names else ["x_act_m"])
    if missing:
        truth = [n for n in log.ground_truth_names if n in ("true_i_vcm_a", "true_x_act_m")]
        hint = (f"; the log holds {', '.join(truth)} only as ground truth, which an estimator may not read"
                if truth else "")
        held = ", ".join(log.measured_names) or "no measured channel"
        raise LogFormatError(f"the log lacks {' and '.join(missing)} (it holds {held}){hint}")
    if current_channel is not None:
        if current_channel not in names:
            # a commanded current carries the amplifier's gain error (App. B, ~1.3 %), which the calibration
            # learnt on the reading it was fitted on; read through the other, F^ is off by it (a calibration
            # of i_cmd_a read on i_vcm_a put a 92 mm grasp's distal force at 0.48 N for 1.04 N, 67 sigma)
            raise LogFormatError(f"the calibration was fitted on {current_channel} and the log holds {current}, not "
                                 f"{current_channel}: F^ from another current reading is not the calibration's; "
                                 f"calibrate on a log of the same current reading ({current})")
        current = current_channel
    return log.time, log.channel(current), log.channel("x_act_m"), current


#: closing speed at the clamping onset above which a calibration without stage dynamics is noted
#: [m/s]: Experiment 2's 1.5 mm/s at a 92 mm onset (1 kHz, thesis II.E), where the estimation figures
#: hold, with a margin; a serve grasp closing at 5 mm/s read the second finger's touch as the first
#: without the dynamics and the first within 0.07 mm with them (user walkthrough)
SPEED_WITHOUT_DYNAMICS = 2.0e-3
#: closing speed at the clamping half-contact onset above which, with the stage dynamics, the onset's stated
#: sigma does not hold the derivative window's smearing of the touch's change of speed [m/s] (the note).
#: The detector locates a fast closing's first touch over 0.1 s of travel (sensgrip.estimation.pose,
#: "Fast closings"), which keeps the 51 ms window's bend a small part of the profile up to ~5 mm/s.  On
#: the twin, 20 rigs per twin, 85-94 mm (python benchmarks/onset_encoder_phase.py --angular-frequency W),
#: the clamping touches' median error and share within 2 sigma over the three twins, 0.2 mm windows ->
#: widened: 0.6 rad/s (2.5-3 mm/s at the touch) +13-14 um, 61-87 % -> +6-7 um, 94-99 %; 1 rad/s (4-5 mm/s)
#: +48-49 um, 17-23 % -> +3-5 um, 98-100 %; 1.5 rad/s (6-8 mm/s) +93-99 um, 4-10 % -> +8 um median but
#: 88-90 mm +16 to +35 um, 81-97 % (60 % on the stress twin's 90 mm; +8-9.5 um, 80-97 %, 55 % once the wider
#: second-touch search, pose.SECOND_TOUCH_WIDE_WINDOWS, caps more windows); 0.3 rad/s (1.5 mm/s) unchanged.  Set
#: between 1 rad/s's 4-5 mm/s and 1.5 rad/s's 6-8 mm/s, as this function reads them (scratch, 3 rigs)
SPEED_SMEARED = 5.5e-3
#: spread of the clamping passes' half-contact onsets above which a log's passes are unlikely to be
#: grasps of one object [m]: repeated grasps of one disk in a robot session moved the true touch by
#: up to 0.33 mm through the hinges' creep (user walkthrough, serve, six grasps of 92 mm)
PASS_SPREAD_WARNING = 0.4e-3
#: added to "no contact detected" when the calibration holds no stage dynamics: F^ is then eq 19's
#: quasi-static force and carries m x'' + c x', which changes fastest near the turning point at
#: the closed end of the stroke, where the touches of small disks lie.  On the nylon twin (seeds
#: 1-3, 85-87 mm, 1.5-period grasps) 8 of 9 grasps gave no onset without the dynamics and 9 of 9
#: the true one with them (``--frf``; the encoder's periods alone changed nothing)
NO_DYNAMICS_CLAUSE = ("; the calibration holds no stage dynamics (sensgrip calibrate --frf CHIRP_LOG), so F^ carries "
                      "the stage's inertia and damping force, which can hide a contact near the closed end of the "
                      "stroke (small disks): recalibrate with --frf before taking this as no contact")
#: said when the breakpoint detector found touches with a calibration that holds no scale lines: the first
#: touches then stay on the raw reading (python benchmarks/onset_encoder_phase.py on the detector without the
#: correction, 20 rigs with the encoder's phases drawn: worst 37 um on 88-94 mm disks, 68 um over 85-94 mm)
NO_SCALE_LINES_NOTE = ("the calibration holds no encoder scale lines (gain_error.encoder_periods_m), so the first "
                       "touches are located on the raw reading, whose periodic error can move them by tens of um: "
                       "recalibrate with sensgrip calibrate --encoder-periods-from GRASP_LOG")
#: a contact-free path stiffer than this many times the design's free gripper is no free path [-]: the
#: thesis's 400 N/m contact level is 2.04x the nylon gripper's free stiffness (sensgrip.estimation.levels);
#: a print's hinge factor moves it ~1.2x (the twin's), a log that starts in half contact reads 2.8x (550 N/m)
FREE_PATH_RATIO_LIMIT = 2.0


def _starts_in_contact(median: dict[Pose, float | None], gripper: GripperModel, notes: list[str]) -> bool:
    """Whether the log's "contact-free" path is too stiff for the design's free gripper: a log that starts in
    contact and never opens has no branch from the open gripper, and the detector's first kink on it is a later
    contact (the full-contact onset read as the half-contact one: 84.9 mm for a 92 mm disk).  Noted."""
    free = median.get(Pose.NO_CONTACT)
    if free is None:
        return False
    model = free_drive_stiffness(gripper)
    if free <= FREE_PATH_RATIO_LIMIT * model:
        return False
    notes.append(f"the log's contact-free path reads {free:.0f} N/m, {free / model:.1f}x the design's free gripper "
                 f"(at most {model:.0f} N/m): the log does not start from the open gripper (it starts in contact?), "
                 "so its first onset is no first touch: no diameter and no contact forces")
    return True


def _end_of_clamping(x: np.ndarray, codes: np.ndarray, within: int | None = None) -> int | None:
    """The sample of largest X on the clamping pass that holds sample ``within`` (the lock or the
    touch the contact forces were read on), or None without a clamping path.

    Without ``within``, or when it lies on no clamping pass, the first sample of largest X over
    every clamping pass (branch by branch: no log-length index array).  The pass matters: a log's
    first pass starts part-way, from the bias current, with hinges that rested before it, and it
    reaches the same end of the stroke as the full passes, so "largest X" alone fell on it, and the
    forces there were split by the lock and the hinge factor of another pass (default twin, seed 23,
    93 mm, 1.5 periods: proximal 0.295 N against 0.281 N true, 4.9 %; at the lock's pass 0.294
    against 0.285 N; tests/estimation/test_analyze_end_of_clamping.py).
    """
    runs = [(a, b) for a, b, code in path_runs(codes) if code > 0]
    if within is not None:
        held = [(a, b) for a, b in runs if a <= within < b]
        if held:
            a, b = held[0]
            return a + int(np.argmax(x[a:b]))
    best, where = -np.inf, None
    for a, b in runs:
        k = a + int(np.argmax(x[a:b]))
        if x[k] > best:  # strictly: an equal X later keeps the first sample
            best, where = float(x[k]), k
    return where


def _pose_at(x: np.ndarray, onsets: list[ContactOnset]) -> np.ndarray:
    pose = np.zeros(x.size, dtype=np.int64)
    for o in sorted(onsets, key=lambda o: int(o.pose)):
        pose[x >= o.x] = int(o.pose)
    return pose


def _stiffness(force: np.ndarray, x: np.ndarray, pose: PoseResult, interval: float
               ) -> tuple[tuple[LocalStiffnessResult, ...], dict[Pose, float | None]]:
    results: list[LocalStiffnessResult] = []
    per_pose: dict[Pose, list[np.ndarray]] = {p: [] for p in ESTIMATED_POSES}
    runs = [(a, b, code) for a, b, code in path_runs(pose.path)
            if b - a >= 3 and float(np.ptp(x[a:b])) >= 2.0 * interval]
    # one scale under every pass: a line two branches show is fitted on the rest (pool_periods)
    for (_, _, code), res in zip(runs, pooled_drive_stiffness(force, x, runs, interval), strict=True):
        results.append(res)
        path = Path.CLAMPING if code > 0 else Path.RELEASING
        onsets = [o for o in pose.onsets if o.path == path]
        codes = _pose_at(res.x, onsets)
        near = np.zeros(res.x.size, dtype=bool)
        for o in onsets:  # the window straddles the onset: neither pose's stiffness
            near |= np.abs(res.x - o.x) < kernel_support(interval)
        for p in ESTIMATED_POSES:
            per_pose[p].append(res.k[(codes == int(p)) & ~near])
    median: dict[Pose, float | None] = {}
    for p, parts in per_pose.items():
        values = np.concatenate(parts) if parts else np.zeros(0)
        median[p] = float(np.median(values)) if values.size else None
    return tuple(results), median


def _closing_speed(t: np.ndarray, x: np.ndarray, codes: np.ndarray, onset: ContactOnset, interval: float) -> float:
    """Median slider speed over the clamping samples of the approach, the ``5 interval`` of X before
    ``onset`` [m/s] (0 if none): how fast the gripper closed onto the object."""
    near = np.flatnonzero((codes > 0) & (x <= onset.x) & (x >= onset.x - 5.0 * interval))
    if near.size < 2:
        return 0.0
    k = near[(near > 0) & (near < x.size - 1)]
    if k.size == 0:
        return 0.0
    v = (x[k + 1] - x[k - 1]) / (t[k + 1] - t[k - 1])
    return float(np.median(v))


def analyze_arrays(t: np.ndarray, current: np.ndarray, position: np.ndarray, calibration: ForceCalibration, *,
                   gripper: GripperModel | None = None, size_model: SizeModel | None = None,
                   interval: float = 0.2e-3, method: str = "breakpoint") -> AnalysisResult:
    """:func:`analyze` on arrays (module notes); see there for the parameters."""
    owner = "analyze"
    tt = as_signal(owner, "t", t, "s", min_samples=2)
    i = as_signal(owner, "current", current, "A", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, t=tt, current=i, position=x)
    # the log readers refuse millimetres or milliseconds (sensgrip.io.checks); arrays given here had no reader
    problems = array_unit_problems(tt, {"i_vcm_a": i, "x_act_m": x}, {"i_vcm_a": "A", "x_act_m": "m"})
    if problems:
        raise InputError(f"{owner}: implausible magnitude of t / current / position (read as the log channels t_s, "
                         f"i_vcm_a, x_act_m): {'; '.join(problems)}")
    interval = require_positive(owner, "interval", interval, "m")
    notes: list[str] = []
    # the time axis, checked once: jittered or float32 stamps are read on their fitted uniform clock; a
    # gap (missing samples) is a span of X not seen, read like a freeze's (sensgrip.estimation.clock)
    clock = fit_log_clock(tt)
    tt = clock.time
    stamps = clock.describe()
    notes += [stamps] if stamps else []
    gaps = gap_spans(clock, x) if not clock.problem else ()
    if gaps:
        notes.append(f"the log misses samples at {len(gaps)} place(s) ({sum(g.missing for g in gaps)} samples, nothing "
                     "interpolated across them: the stage dynamics and the relaxation are read on the uniform blocks "
                     "between, the samples next to a gap left out of the relaxation fit): "
                     + "; ".join(g.describe() for g in gaps[:5]) + ("; ..." if len(gaps) > 5 else ""))
    frozen = find_frozen_readings(tt, i, x)
    glitched = find_glitched_readings(tt, x, frozen)
    if frozen:
        stale = sum(s.frozen_samples for s in frozen)
        notes.append(f"the encoder reading froze {len(frozen)} time(s) ({stale} samples, their X replaced by "
                     f"the line in time between the true readings around them): "
                     + "; ".join(s.describe() for s in frozen))
    if glitched:
        # a reading that jumps away and back: a false kink in F^(X) and a false turning point of the
        # paths (a 60 um one-sample glitch before the touch had lost a grasp's clamping onsets)
        notes.append(f"the encoder reading jumped away and back {len(glitched)} time(s) "
                     f"({sum(s.frozen_samples for s in glitched)} samples, their X replaced by the line in time "
                     f"between the true readings around them): " + "; ".join(s.describe() for s in glitched[:5])
                     + ("; ..." if len(glitched) > 5 else ""))
    frozen = tuple(sorted(frozen + glitched + gaps, key=lambda s: s.start))
    cause, cause_short = hidden_cause(frozen)
    if frozen:
        # a stale X paired with a moving current is a false kink in F^(X) (a false onset on the free
        # path, an onset moved by the distance travelled unseen): replaced by the line in time between
        # the true readings around it (the clock stays uniform for the dynamics and the relaxation)
        x_read, x = x, fill_frozen(tt, x, frozen)
    if gripper is not None and not isinstance(gripper, GripperModel):
        raise InputError(f"{owner}: gripper must be a GripperModel, got {type(gripper).__name__}")
    check_size_model(owner, size_model, gripper)
    # with a design the relaxation fit models F^'s mass and damping errors on the motion F^ removed:
    # kept from this one estimate (stage_motion would estimate F^ over the whole log again)
    fe, motion = (estimate_force_and_motion(calibration, i, x, tt) if gripper is not None
                  else (estimate_force_with_uncertainty(calibration, i, x, tt), None))
    if float(np.ptp(x)) < 2.0 * interval:
        raise InputError(f"{owner}: the slider moved only {float(np.ptp(x)):.3g} m over the log, less than two "
                         f"intervals ({2 * interval:.3g} m): no drive stiffness, no pose can be estimated")
    codes = label_paths(x)
    codes.setflags(write=False)  # ours and frozen: the PoseResult keeps it as its path, no copy
    levels = (CONTACT_THRESHOLD, FULL_CONTACT_THRESHOLD)
    if method == "threshold" and gripper is not None:
        # the thesis's 400 N/m is the nylon gripper's: a stiffer design's free path lies above it
        # (the steel preset's 414-483 N/m never crosses it from below); the design's own levels
        try:
            found = design_contact_levels(gripper)
        except InputError as exc:
            notes.append(f"the thesis's contact levels are used ({exc})")
        else:
            levels = found.pair
            if found.scale != 1.0:
                notes.append(f"the threshold method's {found.describe()}")
    # each path's first touch is moved to where it lies on the reading less the encoder's periodic error,
    # fitted on the free path before it through F^'s own response (sensgrip.estimation.reading_error)
    def reading(a: int, b: int, x_onset: float, window: float) -> CorrectedStretch | None:
        return corrected_stretch(calibration, tt[a:b], i[a:b], x[a:b], fe.force[a:b], x_onset, window)

    pose = detect_contact_onsets(tt, fe.force, x, method=method, interval=interval, path=codes, levels=levels,
                                 reading=reading)
    notes.extend(pose.notes)  # what the detector could not resolve (a fast release's lift-off)
    hidden: tuple[ContactOnset, ...] = ()
    ranges: tuple[tuple[Path, float, float], ...] = ()
    if frozen:
        pose, hidden, ranges = widen_hidden_onsets(pose, frozen, x_read, fe.force, interval)
        for p, lo, hi in ranges:
            notes.append(f"F^(X) is stiffer above the X {cause} hid on the {p.value} path ({lo / MM:.3f} "
                         f"to {hi / MM:.3f} mm) than below it: a contact may lie there")
        for o in hidden:
            notes.append(f"the {o.pose.name.lower().replace('_', '-')} onset on the {o.path.value} path may stand for "
                         f"a touch {cause_short} hid: its uncertainty widened to {o.uncertainty / MM:.3f} mm")
    stiffness, median = _stiffness(fe.force, x, pose, interval)
    # the model's chain (diameter, contact forces) reads the breakpoint detector's onsets and poses whatever
    # method the onsets are reported by: the threshold's full-contact onset lies ~80 um ahead of the lock, and
    # the lock's fits then read half-contact samples (92 mm: distal 0.63 N against 1.27 N)
    chain = pose
    if gripper is not None and size_model is None and method != "breakpoint":
        chain = detect_contact_onsets(tt, fe.force, x, method="breakpoint", interval=interval, path=codes,
                                      reading=reading)
        notes.extend(chain.notes)
        notes.append(f"the model's diameter and the contact forces read the breakpoint detector's onsets (the "
                     f"{method} method's onsets, reported above, lie ahead of the contacts)")
    if frozen and chain is not pose:
        chain, hidden_chain, _ = widen_hidden_onsets(chain, frozen, x_read, fe.force, interval)
        hidden += hidden_chain
    # the contact forces split F^ by the fingers' lag from the first touch and read the lock's
    # branch: an onset a freeze may have hidden leaves both unknown (the diameter carries the
    # widened sigma instead)
    hidden_keys = {(o.pose, o.path) for o in hidden}
    # a range narrower than the detector's bin (a one-sample glitch) moves no onset the forces read
    forces_hidden = any(p == Path.CLAMPING and hi - lo > BIN_STEP for p, lo, hi in ranges)
    clamp = chain.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    if clamp is not None and gripper is not None and _starts_in_contact(median, gripper, notes):
        clamp = None  # no onset from the open gripper: no diameter, no contact forces (the note says why)
    onset_x = None if clamp is None else clamp.x
    onset_s = None if clamp is None else clamp.uncertainty
    speed = 0.0 if clamp is None else _closing_speed(tt, x, codes, clamp, interval)
    if clamp is not None and calibration.dynamics is None and speed > SPEED_WITHOUT_DYNAMICS:
        notes.append(f"the slider closed at {speed / MM:.3g} mm/s at the clamping half-contact onset, and the "
                     "calibration holds no stage dynamics (sensgrip calibrate --frf CHIRP_LOG): F^ carries the "
                     "stage's damping and inertia force there, which can move the onset or hide the first "
                     "touch (a robot's 5 mm/s closing read the second finger's touch as the first, 0.8 mm late)")
    elif clamp is not None and calibration.dynamics is not None and speed > SPEED_SMEARED:
        notes.append(f"the slider closed at {speed / MM:.3g} mm/s at the clamping half-contact onset: there F^'s "
                     f"stage-dynamics term reads the slider's motion through the {DYNAMICS_WINDOW * 1e3:.0f} ms "
                     f"window, which smears the touch's change of speed over ~{speed * DYNAMICS_WINDOW / MM:.2f} mm "
                     "of travel about the kink, too much of the widened profile that locates a fast closing's touch, "
                     "and the onset can read late by more than its stated sigma (the twin at 6-8 mm/s: 88-90 mm "
                     "touches +16 to +35 um median, 60-100 % within 2 sigma); close slower where the diameter matters")
    if clamp is not None and clamp.passes > 1:
        notes.append(("WARNING: " if clamp.spread > PASS_SPREAD_WARNING else "")
                     + f"the clamping half-contact onset is the mean of {clamp.passes} passes from the open gripper, "
                     f"whose onsets span {clamp.spread / MM:.3f} mm: the log is read as repeated grasps of one object; "
                     "grasps of different objects (a robot's session log) need each grasp analysed on its own (sensgrip analyze "
                     "--per-grasp, sensgrip.estimation.session.analyze_grasps)")
    if chain.onsets and (method == "breakpoint" or chain is not pose) and not calibration.encoder_periods:
        notes.append(NO_SCALE_LINES_NOTE)
    if not pose.onsets:
        notes.append("no contact detected: the gripper never touched, or the log does not reach the contact"
                     + ("" if calibration.dynamics is not None else NO_DYNAMICS_CLAUSE))
    elif clamp is None:
        notes.append("no clamping half-contact onset detected (a clamping pass from the open gripper past the "
                     "contact is needed; a one-period Experiment-2 log starts and ends at the bias current): no "
                     "diameter")
    relaxation, at_onset, free_scale = None, None, None
    # the filled samples (and those the dynamics filter reads them into) are not the free path's
    fit_mask = None if not frozen else good_samples(tt.size, frozen, tt, DYNAMICS_WINDOW)
    if size_model is not None:
        # the first touch is the clamping onset above; a finger-mean model also reads the second
        first, second = (None if clamp is None else (onset_x, onset_s)), regression_touches(pose)[1]
        if clamp is not None and second is None and size_model.predictor == "finger_mean":
            notes.append("the second finger's touch was not detected: the size model (both fingers' touches) reads the "
                         "first touch plus half the calibration disks' finger lag, whose scatter is in the sigma")
        if clamp is not None and size_model.frame == "relaxed":
            # the touches less the hinges' relaxation offset, as the model was fitted on them (size module notes)
            relaxation, at_onset, free_scale = _relaxation_at(tt, i, x, fe.force, calibration, chain, gripper,
                                                              clamp, notes, motion, fit_mask=fit_mask)
            first, second = _relaxed_touches(tt, x, codes, relaxation, clamp.index, first, second)
        diameter = diameter_from_regression(*(first or (None, None)), size_model, second=second)
        if diameter.beyond_calibration > 0.0:
            notes.append(extrapolation_note(size_model, diameter))
    elif gripper is not None:
        if clamp is not None:
            relaxation, at_onset, free_scale = _relaxation_at(tt, i, x, fe.force, calibration, chain, gripper,
                                                              clamp, notes, motion, fit_mask=fit_mask)
        if at_onset is None:
            # no fit: the onset as it is, with the relaxation it may carry in its sigma
            diameter = diameter_from_model(onset_x, onset_s, gripper,
                                           model_sigma_x=float(np.hypot(X_ZERO_REPEATABILITY, UNFITTED_RELAXATION_SIGMA)))
        else:
            diameter = diameter_from_model(onset_x - at_onset[0], float(np.hypot(onset_s, at_onset[1])), gripper)
    else:
        diameter = None
        if clamp is not None:
            notes.append("no diameter: give a size model (sensgrip fit-size) or a design")
    if diameter is not None and diameter.beyond_range > 0.0:
        notes.append(f"the onset lies {diameter.beyond_range / MM:.3f} mm beyond the model's onsets (the edge of the "
                     "graspable range, within the reading's 3 sigma): the diameter extends the model's inverse "
                     "linearly from its end")
    contact_forces = None
    # the clamping pass the contact forces are read on: the lock's, else the first touch's
    read_on = next((o.index for o in (chain.onset(Pose.FULL_CONTACT, Path.CLAMPING), clamp) if o is not None), None)
    end_of_clamping = _end_of_clamping(x, pose.path, read_on)
    proximal, distal = (diameter, None) if size_model is None and gripper is not None else (None, None)
    if diameter is not None and diameter.diameter is not None and gripper is not None:
        full = chain.onset(Pose.FULL_CONTACT, Path.CLAMPING)
        if full is not None and (full.pose, full.path) in hidden_keys:
            full = None  # the lock's branch was not seen: the proximal onset's diameter stands
        # the second finger's lag: the width of transition region I on the clamping path (Table 5), with
        # its two ends' sigma (a second touch found only through the encoder's ripple carries up to
        # 0.15 mm, pose._second_touch)
        lag = chain.transition_width(Pose.HALF_CONTACT, Path.CLAMPING)
        drift = None if at_onset is None else relaxation.offset(tt, x)
        full_index = None if full is None else full.index
        delay, delay_sigma = (0.0, 0.0) if lag is None else lag
        offset = None if drift is None else drift[0]
        # what does not read the diameter (the encoder's error removed from X, the lock's kink): once
        inputs = _lock_inputs(x, fe.force, fe.sigma, chain.pose, chain.path, onset_x=onset_x, full_index=full_index,
                              finger_delay=delay, interval=interval, time=tt, current=i, calibration=calibration)

        def lock_at(d: DiameterEstimate, into: list[str]) -> _Lock:
            return _read_lock(inputs, fe.force, chain.pose, chain.path, gripper, d.diameter, full_index=full_index,
                              finger_delay=delay, notes=into, drift=offset, drift_at_onset=at_onset, current=i,
                              free_scale=free_scale)

        if forces_hidden:
            notes.append(f"no contact forces: {cause} may have hidden a finger's touch or lock on the "
                         "clamping path (the fingers' lag that splits F^, the lock's branch)")

        # a grasp that does not lock and shows no second touch: whether the other finger touched, and
        # when, is not seen (85 mm: its touch 0.8 mm after the first went undetected, the fingers were
        # read as one and the leading proximal force came out 3-6 % high at a 1 % sigma).  Its lag is
        # uniform between 0 and the travel since the first touch, narrowed by F^'s slope either side of
        # the touch and along the pass (contact_forces.unseen_lag): a gripper whose fingers touch together
        # read the lag as half the travel, its leading proximal force 15-17 % high at a 12 % sigma
        # (symmetric twin, 85-91 mm), and the 85 mm lag of 0.74 mm read +4 % at 10 % (default twin;
        # benchmarks/half_contact_forces.py)
        lag_unseen = None
        if lag is None and full is None and end_of_clamping is not None and onset_x is not None:
            k = end_of_clamping
            if float(x[k]) > onset_x and chain.pose[k] == Pose.HALF_CONTACT:
                a = next((a for a, b, code in path_runs(pose.path) if code > 0 and a <= k < b), k)
                lag_unseen = unseen_lag(x[a:k + 1], fe.force[a:k + 1], onset_x, float(x[k]), diameter.diameter,
                                        gripper, onset_sigma=onset_s)

        def forces(d: DiameterEstimate, lock: _Lock, into: list[str]) -> ContactForceEstimate | None:
            if forces_hidden:
                return None
            if lag_unseen is not None:
                travel = float(x[end_of_clamping]) - onset_x
                why = {"unknown": "the travel since the first touch",
                       "with_first_touch": "F^'s slope after the touch is both fingers'",
                       "after_span": "F^'s slope after the touch is one finger's, "
                                     + ("both fingers' from there on" if lag_unseen.high < travel
                                        else "to the end of clamping")}[lag_unseen.verdict]
                into.append(f"no second finger's touch seen before the end of clamping: its lag is taken as unknown, "
                            f"{lag_unseen.low / MM:.3f} to {lag_unseen.high / MM:.3f} mm ({why})")
            return _forces_at_lock(lock, fe.force, fe.sigma, chain.pose, gripper, d.diameter, d.uncertainty or 0.0,
                                   finger_delay=delay if lag_unseen is None else lag_unseen.delay,
                                   finger_delay_sigma=delay_sigma if lag_unseen is None else lag_unseen.sigma,
                                   method="kinetostatic", notes=into)

        if proximal is None:
            contact_forces = forces(diameter, lock_at(diameter, notes), notes)
        else:
            # the lock's readings at the proximal diameter give the full-contact one; the contact forces
            # at the proximal diameter are needed only when that one is not reported
            first_notes: list[str] = []
            first = lock_at(diameter, first_notes)
            distal = _full_contact_diameter(full, first.readings, drift, at_onset, i, gripper, notes)
            less_certain = distal is not None and (distal.uncertainty or 0.0) > (proximal.uncertainty or math.inf)
            if less_certain:
                # a lock reached only at the end of the current range (its branch short, its stiffness and
                # relaxation weight loose) can leave the full-contact onset less certain than the proximal
                # one: the estimate with the smaller stated sigma is reported (stress twin seed 21, 91 mm:
                # distal +0.190 mm at sigma 0.104 mm, proximal -0.026 mm)
                notes.append(f"the full-contact onset's diameter ({distal.diameter / MM:.3f} +- "
                             f"{distal.uncertainty / MM:.3f} mm) is less certain than the proximal onset's "
                             f"(+- {proximal.uncertainty / MM:.3f} mm): the proximal one is reported")
            if distal is None or less_certain:
                contact_forces = forces(diameter, first, first_notes)
                notes.extend(first_notes)
            else:
                # the contact forces at the diameter reported (the lock's fits read it)
                diameter = distal
                contact_forces = forces(diameter, lock_at(diameter, notes), notes)
    elif diameter is not None and diameter.diameter is not None:
        notes.append("no contact forces: they need the design (--design)")
    if (contact_forces is not None and contact_forces.unseen_lock is not None and end_of_clamping is not None
            and contact_forces.unseen_lock[end_of_clamping]):
        notes.append("the model puts the leading finger past its lock (distal phalanx touching) at the end of "
                     "clamping, where no full contact was detected: the contact forces there are stated with a "
                     "sigma that holds both the half-contact and the locked split")
    return AnalysisResult(t=tt, position=x, current=i, force=fe, pose=pose, stiffness=stiffness,
                          stiffness_median=median, diameter=diameter, contact_forces=contact_forces,
                          end_of_clamping=end_of_clamping, interval=interval, notes=tuple(notes),
                          relaxation=relaxation, relaxation_at_onset=at_onset,
                          diameter_proximal=proximal, diameter_distal=distal, frozen_readings=frozen)


def _full_contact_diameter(full: ContactOnset | None, readings: _LockReadings,
                           drift: tuple[np.ndarray, np.ndarray] | None, at_onset: tuple[float, float] | None,
                           current: np.ndarray, gripper: GripperModel, notes: list[str]) -> DiameterEstimate | None:
    """The model's diameter at the clamping full-contact onset (step 5 of the module notes), or None
    and a note why the proximal onset alone serves."""
    fallback = "the model's diameter reads the proximal onset alone"
    if full is None:
        notes.append(f"no clamping full-contact onset detected: {fallback}")
        return None
    branch = readings.branch
    if drift is None or at_onset is None or branch is None:
        why = ("no relaxation fit of the free path" if drift is None or at_onset is None
               else "the full-contact branch gave no disk stiffness and relaxation weight")
        notes.append(f"{why}: {fallback}")
        return None
    k = full.index
    s, s_sigma = float(drift[0][k]), float(drift[1][k])
    w, w_sigma = branch.drift_weight, branch.drift_weight_sigma
    # the onset on X less the encoder's periodic error (identified before the lock) and the hinges'
    # relaxation, whose weight in the locked frame w the branch measured (module notes there)
    x = full.x - w * s
    s_enc = 0.0
    if readings.encoder is not None:
        at = (np.array([full.x]), current[k:k + 1])
        x -= float(readings.encoder.error(*at)[0])
        s_enc = float(readings.encoder.error_sigma(*at)[0])
    # the model's hinges are nominal: the disk's stiffness measured at the hinge factor s enters as k / s
    k_disk = branch.stiffness / readings.stiffness_scale
    k_disk_sigma = branch.stiffness_sigma / readings.stiffness_scale
    sx = float(np.sqrt(full.uncertainty ** 2 + (w * s_sigma) ** 2 + (w_sigma * s) ** 2 + s_enc ** 2))
    try:
        distal = diameter_from_model(x, sx, gripper, contact=PhalanxRole.DISTAL, contact_stiffness=k_disk)
        # the indentation's share: the onset's answer to k at that diameter, linearised in ln k
        up, down = (model_onset(gripper, distal.diameter, PhalanxRole.DISTAL, contact_stiffness=k_disk * f)
                    for f in (INDENTATION_STEP, 1.0 / INDENTATION_STEP))
    except (ObjectSizeError, SolverError) as exc:
        notes.append(f"no diameter from the full-contact onset ({exc}): {fallback}")
        return None
    s_k = abs(up - down) / (2.0 * math.log(INDENTATION_STEP)) * (k_disk_sigma / k_disk)
    # diameter_from_model's sigma is |dd/dX| hypot(sx, X_ZERO_REPEATABILITY): the stiffness's term added
    sigma = abs(distal.sensitivity) * math.sqrt(sx ** 2 + s_k ** 2 + X_ZERO_REPEATABILITY ** 2)
    return dataclasses.replace(distal, uncertainty=sigma)


def contact_forces_along(position: np.ndarray, force: np.ndarray, force_sigma: np.ndarray, pose: np.ndarray,
                         path: np.ndarray, gripper: GripperModel, diameter: float, diameter_sigma: float, *,
                         onset_x: float | None, full_index: int | None, finger_delay: float, interval: float,
                         method: str = "kinetostatic", notes: list[str] | None = None,
                         drift: np.ndarray | None = None,
                         drift_at_onset: tuple[float, float] | None = None, time: np.ndarray | None = None,
                         current: np.ndarray | None = None,
                         calibration: ForceCalibration | None = None,
                         finger_delay_sigma: float = 0.0,
                         free_scale: tuple[float, float] | None = None) -> ContactForceEstimate | None:
    """Contact forces over a log from F̂ and the detected pose: step 6 of the module notes.

    With a clamping distal onset (``full_index``) the hinge factor is read at the lock, the kink
    of X(F̂) there (:func:`~sensgrip.estimation.contact_forces.lock_from_branch`), and the disk's
    contact stiffness from the full-contact branch; without one, the model's hinge stiffness and a
    rigid lock serve.  What cannot be measured is said in ``notes`` (appended to).

    Parameters
    ----------
    position, force, force_sigma : numpy.ndarray
        Slider position [m], F̂ and its 1-sigma [N] per sample.
    pose, path : numpy.ndarray
        Pose codes and path codes (+1 clamping, -1 releasing) per sample.
    gripper : GripperModel
        The design.
    diameter, diameter_sigma : float
        The object's estimated diameter and its 1-sigma [m].
    onset_x : float or None
        The clamping half-contact onset [m] (aligns the model's X).
    full_index : int or None
        Sample of the clamping full-contact onset, None when none was detected.
    finger_delay : float
        The second finger's lag, the width of transition region I [m].
    interval : float
        Drive-stiffness interval [m] (the lock's fit window).
    method : str
        ``"kinetostatic"`` or ``"pivot"`` (:data:`~sensgrip.estimation.contact_forces.CONTACT_FORCE_METHODS`).
    notes : list of str, optional
        Receives why a step was left out.
    drift : numpy.ndarray, optional
        The hinges' relaxation offset per sample [m] (the free path's fit,
        :meth:`~sensgrip.estimation.relaxation.FreeRelaxationFit.offset`): the full-contact
        branch then measures how much of it moves the locked grasp's frame, and the lagging
        finger's share is read in that frame
        (:func:`~sensgrip.estimation.contact_forces.fit_full_contact_branch`).
    drift_at_onset : (float, float), optional
        The offset and its 1-sigma at the clamping proximal onset [m]; needed with ``drift``.
    time, current, calibration : optional
        The log's t [s], coil current [A] and the calibration F^ came from: with all three and a
        clamping distal onset, the encoder's periodic reading error is identified on the clamping
        half-contact pass before the lock and removed from X
        (:func:`~sensgrip.estimation.contact_forces.encoder_error_from_pass`; module notes there).
    finger_delay_sigma : float
        1-sigma of ``finger_delay`` [m]; :func:`analyze` gives the region's two ends in quadrature
        (``TransitionRegion.end_uncertainty`` and the onset's ``uncertainty``).
    free_scale : (float, float), optional
        The free path's hinge factor of both fingers and its 1-sigma [-]
        (:attr:`~sensgrip.estimation.relaxation.FreeRelaxationFit.hinge_scale`, as :func:`analyze`
        passes it): with a lock and a lagging finger, that finger's free part
        (:func:`~sensgrip.estimation.contact_forces.lagging_free_scale`); without a lock, the hinge
        factor itself.

    Returns
    -------
    ContactForceEstimate or None
        None when the model has no grasp to tabulate at the diameter (a note says why).
    """
    return _contact_forces(position, force, force_sigma, pose, path, gripper, diameter, diameter_sigma,
                           onset_x=onset_x, full_index=full_index, finger_delay=finger_delay, interval=interval,
                           method=method, notes=notes, drift=drift, drift_at_onset=drift_at_onset, time=time,
                           current=current, calibration=calibration, finger_delay_sigma=finger_delay_sigma,
                           free_scale=free_scale)[0]


@dataclass(frozen=True, slots=True)
class _LockReadings:
    """What the full-contact pipeline of :func:`_contact_forces` measured besides the forces: the
    encoder's periodic error fitted before the lock, and the full-contact branch's fit with the hinge
    factor it was fitted at (the full-contact diameter reads them); ``branch`` None when the branch
    gave no fit or a later step of the lock refused it (a note says why)."""

    encoder: EncoderErrorFit | None = None
    branch: BranchFit | None = None
    stiffness_scale: float = 1.0


@dataclass(frozen=True, slots=True, eq=False)
class _LockInputs:
    """The steps of :func:`_contact_forces` that do not read the diameter, done once when the chain
    runs it at two diameters (module notes, step 5): X and the proximal onset less the encoder's
    periodic error, that fit and the notes it left, and the lock at the kink of X(F^)
    (:func:`~sensgrip.estimation.contact_forces.lock_from_branch`: ``(x, F, sigma)`` [m], [N], [N], or
    the error it raised, raised again where the pass would have met it)."""

    position: np.ndarray
    onset_x: float | None
    encoder: EncoderErrorFit | None
    notes: tuple[str, ...]
    lock: tuple[float, float, float] | None
    lock_error: Exception | None


def _lock_inputs(position: np.ndarray, force: np.ndarray, force_sigma: np.ndarray, pose: np.ndarray,
                 path: np.ndarray, *, onset_x: float | None, full_index: int | None, finger_delay: float,
                 interval: float, time: np.ndarray | None = None, current: np.ndarray | None = None,
                 calibration: ForceCalibration | None = None) -> _LockInputs:
    """:class:`_LockInputs` of one log (the diameter-independent part of :func:`_contact_forces`)."""
    x, notes, encoder = position, [], None
    if full_index is not None and time is not None and current is not None and calibration is not None:
        x, onset_x, encoder = _without_encoder_error(
            time, current, x, force, calibration, path, pose, full_index, onset_x, interval, notes,
            start_x=-np.inf if onset_x is None else onset_x + finger_delay)
    lock, lock_error = None, None
    if full_index is not None:
        try:
            # the lock at the kink of X(F^), not at the onset sample (contact_forces.lock_from_branch)
            lock = lock_from_branch(x, force, path, full_index, window=interval,
                                    force_sigma=float(force_sigma[full_index]))
        except (ObjectSizeError, InputError, SolverError) as exc:
            lock_error = exc
    return _LockInputs(x, onset_x, encoder, tuple(notes), lock, lock_error)


@dataclass(frozen=True, slots=True, eq=False)
class _Lock:
    """What :func:`_contact_forces` read at one diameter before the estimate: the lock's readings
    and the arguments of the estimate that follow from them (:func:`_forces_at_lock`)."""

    readings: _LockReadings
    position: np.ndarray
    onset_x: float | None
    measured_scale: bool
    scale: float = 1.0
    scale_sigma: float = 0.0
    disk_k: float | None = None
    disk_k_sigma: float = 0.0
    x_lock: float | None = None
    f_lock: float | None = None
    f_lock_sigma: float | None = None
    shift: np.ndarray | None = None
    shift_sigma: np.ndarray | float = 0.0
    shift_lock: float | None = None
    #: the hinge factor is the free path's (a grasp that does not lock): the pair's mean, not the
    #: leading finger's own (_forces_at_lock)
    free_scale: bool = False
    #: with a measured lock and a lagging finger, the free path's factor of both fingers shrunk towards
    #: alike fingers [-] (contact_forces.lagging_free_scale): the lagging finger's free part is what the
    #: free path measured beyond the leading finger's; None: the nominal finger's
    lagging_free_scale: float | None = None


def _read_lock(inputs: _LockInputs, force: np.ndarray, pose: np.ndarray, path: np.ndarray,
               gripper: GripperModel, diameter: float, *, full_index: int | None, finger_delay: float,
               notes: list[str], drift: np.ndarray | None = None,
               drift_at_onset: tuple[float, float] | None = None,
               current: np.ndarray | None = None, free_scale: tuple[float, float] | None = None) -> _Lock:
    """The first part of :func:`_contact_forces` at one diameter: the hinge factor at the lock and
    the full-contact branch's fit (notes appended to ``notes``, as that pass appends them).

    Without a lock to read the hinge factor at, ``free_scale`` (the free path's common hinge factor
    and its 1-sigma, :attr:`FreeRelaxationFit.hinge_scale`) serves, else the model's (1, unmeasured,
    noted): a print whose hinges are 1.2x the model's gave a leading proximal force 17 % high on
    half-contact grasps with the factor 1 (0.949 +- 0.006 N against the twin's 0.823 N, 89 mm).  It is
    the pair's factor, not the leading finger's: :func:`_forces_at_lock` carries the lagging finger's
    modelled share through it."""
    notes.extend(inputs.notes)
    x, onset_x, encoder, f = inputs.position, inputs.onset_x, inputs.encoder, force
    scale, scale_sigma, disk_k, disk_k_sigma, x_lock = 1.0, 0.0, None, 0.0, None
    f_lock = f_lock_sigma = None
    shift, shift_sigma, shift_lock, measured_scale = None, 0.0, None, False
    readings = _LockReadings(encoder)
    # the lagging finger's free closing force as the free path measured it, shrunk towards alike fingers
    # by how well the free path measured it: the twin's rotated finger closes ~4 % stiffer than the
    # nominal one, so the nominal finger delayed put its share at the lock 15-20 mN low (92-94 mm), the
    # leading finger's hinge factor 0.9 % high and its small proximal force on 93 mm 3-9 % high
    # (benchmarks/contact_force_budget.py --first-seed 20)
    g_free = None

    def read_scale(position_at_lock: float, contact_stiffness: float | None = None
                   ) -> tuple[float, float, float | None]:
        # the factor with the nominal share, then with the free path's g shrunk towards it (alike fingers)
        def at(g: float | None) -> tuple[float, float]:
            return hinge_scale_from_lock(f_lock, f_lock_sigma, diameter, gripper, finger_delay=finger_delay,
                                         position_at_lock=position_at_lock, onset_x=onset_x,
                                         contact_stiffness=contact_stiffness, lagging_free_scale=g)

        nominal = at(None)
        if free_scale is None or finger_delay == 0:
            return (*nominal, None)
        g = lagging_free_scale(nominal[0], *free_scale)
        # the sigma stays the nominal share's (module notes of contact_forces, lagging_free_scale)
        return at(g)[0], nominal[1], g

    if drift is not None and drift_at_onset is None:
        raise InputError("contact_forces_along: drift needs drift_at_onset, the offset and its 1-sigma at the onset [m]")
    if full_index is not None:
        try:
            if inputs.lock_error is not None:
                raise inputs.lock_error
            x_lock, f_lock, f_lock_sigma = inputs.lock
            scale, scale_sigma, g_free = read_scale(x_lock)
            measured_scale = True
        except (ObjectSizeError, InputError, SolverError) as exc:
            notes.append(f"hinge factor not measured ({exc}); the model's hinge stiffness is used")
        if measured_scale:
            try:
                measured = fit_full_contact_branch(x, f, path, full_index, diameter, gripper, stiffness_scale=scale,
                                                   finger_delay=finger_delay, onset_x=onset_x, pose=pose, drift=drift,
                                                   drift_at_onset=0.0 if drift_at_onset is None else drift_at_onset[0],
                                                   encoder=encoder, current=None if encoder is None else current,
                                                   lagging_free_scale=g_free)
                if measured is not None:
                    readings = _LockReadings(encoder, measured, scale)
                    disk_k, disk_k_sigma = measured.stiffness, measured.stiffness_sigma
                    if drift is not None and finger_delay > 0:
                        # the locked grasp's frame against the onset's: w s(t) - s(onset) (module notes there)
                        w, s_on = measured.drift_weight, drift_at_onset[0]
                        shift = w * drift - s_on
                        shift_sigma = np.hypot(measured.drift_weight_sigma * drift, drift_at_onset[1])
                        shift_lock = float(shift[full_index])
                    # the compliant touch, not the rigid lock, is where the measured kink lies
                    scale, scale_sigma, g_free = read_scale(x_lock - (shift_lock or 0.0), disk_k)
            except (ObjectSizeError, InputError, SolverError) as exc:
                disk_k, disk_k_sigma, shift, shift_sigma, shift_lock = None, 0.0, None, 0.0, None
                readings = _LockReadings(encoder)
                notes.append(f"disk stiffness not measured ({exc}); the rigid lock is used")
    from_free = False
    if not measured_scale:
        if free_scale is not None:
            (scale, scale_sigma), from_free = free_scale, True
            notes.append(f"hinge factor from the free path: {scale:.3f} +- {scale_sigma:.3f}")
        elif full_index is None:
            notes.append("hinge factor not measured (no lock, no relaxation fit): the model's hinge stiffness is "
                         "used, and a print's deviation from it is not in the contact forces' sigma")
    return _Lock(readings, x, onset_x, measured_scale, scale, scale_sigma, disk_k, disk_k_sigma, x_lock, f_lock,
                 f_lock_sigma, shift, shift_sigma, shift_lock, from_free, g_free if measured_scale else None)


def _forces_at_lock(lock: _Lock, force: np.ndarray, force_sigma: np.ndarray, pose: np.ndarray,
                    gripper: GripperModel, diameter: float, diameter_sigma: float, *, finger_delay: float,
                    method: str, notes: list[str], finger_delay_sigma: float = 0.0) -> ContactForceEstimate | None:
    """The second part of :func:`_contact_forces`: the contact forces from what :func:`_read_lock`
    read at the same diameter, or None and a note why not (``finger_delay_sigma``: the lag's 1-sigma
    [m] when it was not seen)."""
    x, onset_x, x_lock, shift_lock = lock.position, lock.onset_x, lock.x_lock, lock.shift_lock

    g0 = lock.lagging_free_scale

    def estimate(sc: float, sc_sigma: float, lag: float = 1.0, g: float | None = g0) -> ContactForceEstimate:
        return estimate_contact_forces(x, force, force_sigma, diameter, gripper, method=method,
                                       diameter_sigma=diameter_sigma, pose=pose, onset_x=onset_x,
                                       stiffness_scale=sc, stiffness_scale_sigma=sc_sigma,
                                       finger_delay=finger_delay, finger_delay_sigma=finger_delay_sigma,
                                       contact_stiffness=lock.disk_k,
                                       contact_stiffness_sigma=lock.disk_k_sigma, lock_x=x_lock,
                                       frame_shift=lock.shift, frame_shift_sigma=lock.shift_sigma,
                                       frame_shift_at_lock=shift_lock, lagging_share_factor=lag,
                                       lagging_free_scale=g)

    def end_estimate(lag: float) -> ContactForceEstimate:
        # the hinge factor read again with the nominal lagging share so changed, and the estimate with it
        if lock.measured_scale:
            sc, _ = hinge_scale_from_lock(lock.f_lock, lock.f_lock_sigma, diameter, gripper, finger_delay=finger_delay,
                                          position_at_lock=x_lock - (shift_lock or 0.0), onset_x=onset_x,
                                          contact_stiffness=lock.disk_k, lagging_share_factor=lag)
        else:
            # the free path reads the pair's factor, g_lead (1 + lag) / 2: the leading
            # finger's own is 2 g / (1 + lag).  Without this term the stress twin's half-contact
            # readings were 83 % within 2 sigma (88 mm: 2.2-2.5 % low at a 1 % sigma, the twin's
            # rotated finger closing ~4 % stiffer than the nominal one); with it 87 %, the default
            # twin's 96 % unchanged (20 seeds; benchmarks/estimation_figures.py)
            sc = 2.0 * lock.scale / (1.0 + lag)
        return estimate(sc, 0.0, lag, None)

    try:
        est = estimate(lock.scale, lock.scale_sigma)
        if (lock.measured_scale or lock.free_scale) and finger_delay > 0 and method == "kinetostatic":
            # the lagging finger's modelled share (LAGGING_SHARE_REL_SIGMA) moves the hinge factor read at
            # the lock and the leading finger's share alike: both recomputed at +-1 sigma of it, with the
            # nominal share (g None: the sigma stays the nominal share's, contact_forces.lagging_free_scale)
            h = LAGGING_SHARE_REL_SIGMA
            ends = [end_estimate(lag) for lag in (1.0 + h, 1.0 - h)]
            est = ContactForceEstimate(
                proximal=est.proximal, distal=est.distal,
                proximal_sigma=np.hypot(est.proximal_sigma, 0.5 * (ends[0].proximal - ends[1].proximal)),
                distal_sigma=np.hypot(est.distal_sigma, 0.5 * (ends[0].distal - ends[1].distal)),
                method=est.method, pose=est.pose, defined=est.defined, unseen_lock=est.unseen_lock)
        return est
    except (ObjectSizeError, SolverError) as exc:
        # e.g. a disk the distal phalanx alone blocks: the model has no locked grasp to tabulate
        notes.append(f"no contact forces: {exc}")
        return None


def _contact_forces(position: np.ndarray, force: np.ndarray, force_sigma: np.ndarray, pose: np.ndarray,
                    path: np.ndarray, gripper: GripperModel, diameter: float, diameter_sigma: float, *,
                    onset_x: float | None, full_index: int | None, finger_delay: float, interval: float,
                    method: str = "kinetostatic", notes: list[str] | None = None,
                    drift: np.ndarray | None = None, drift_at_onset: tuple[float, float] | None = None,
                    time: np.ndarray | None = None, current: np.ndarray | None = None,
                    calibration: ForceCalibration | None = None, finger_delay_sigma: float = 0.0,
                    free_scale: tuple[float, float] | None = None
                    ) -> tuple[ContactForceEstimate | None, _LockReadings]:
    """:func:`contact_forces_along` and the lock's readings (:class:`_LockReadings`): :func:`_lock_inputs`,
    :func:`_read_lock` and :func:`_forces_at_lock` in turn."""
    notes = [] if notes is None else notes
    inputs = _lock_inputs(position, force, force_sigma, pose, path, onset_x=onset_x, full_index=full_index,
                          finger_delay=finger_delay, interval=interval, time=time, current=current,
                          calibration=calibration)
    lock = _read_lock(inputs, force, pose, path, gripper, diameter, full_index=full_index, finger_delay=finger_delay,
                      notes=notes, drift=drift, drift_at_onset=drift_at_onset, current=current, free_scale=free_scale)
    est = _forces_at_lock(lock, force, force_sigma, pose, gripper, diameter, diameter_sigma,
                          finger_delay=finger_delay, method=method, notes=notes, finger_delay_sigma=finger_delay_sigma)
    return est, lock.readings


def _without_encoder_error(t: np.ndarray, i: np.ndarray, x: np.ndarray, f: np.ndarray,
                           calibration: ForceCalibration, path: np.ndarray, pose: np.ndarray, full_index: int,
                           onset_x: float | None, interval: float, notes: list[str],
                           start_x: float = -np.inf) -> tuple[np.ndarray, float | None, EncoderErrorFit | None]:
    """X and the onset less the encoder's periodic error identified on the clamping half-contact pass
    before the lock (:func:`~sensgrip.estimation.contact_forces.encoder_error_from_pass`), and that fit;
    or X and the onset as they are and None."""
    run = next((a, b) for a, b, code in path_runs(path) if a <= full_index < b)
    # the pass must hold no contact event: from the second finger's touch (the end of transition
    # region I) to ENCODER_LOCK_MARGIN before the lock
    before = np.arange(run[0], full_index)
    keep = ((pose[before] == Pose.HALF_CONTACT) & (x[before] >= start_x)
            & (x[before] <= x[full_index] - ENCODER_LOCK_MARGIN))
    half = before[keep]
    if half.size < 2:
        notes.append("no half-contact pass before the lock: X keeps the encoder's periodic error")
        return x, onset_x, None
    rows = np.arange(int(half[0]), int(half[-1]) + 1)
    periods = calibration.encoder_periods
    if not periods:  # a calibration without the rig's periods: the lines this pass shows
        periods = tuple(float(p) for p in branch_periods(f[rows], x[rows], interval))
    try:
        fit = encoder_error_from_pass(t, i, x, f, calibration, rows, periods)
    except (InputError, SolverError) as exc:
        notes.append(f"encoder error not identified, X as read: {exc}")
        return x, onset_x, None
    if fit is None:
        notes.append("the half-contact pass before the lock does not show the encoder's periodic error: X as read")
        return x, onset_x, None
    corrected = x - fit.error(x, i)
    # the error at the onset with the current of the clamping pass's first half-contact sample
    first = run[0] + int(np.argmax(pose[run[0]:full_index] == Pose.HALF_CONTACT))
    at_onset = None if onset_x is None else onset_x - float(fit.error(np.array([onset_x]), i[first:first + 1])[0])
    return corrected, at_onset, fit


def check_size_model(owner: str, size_model: SizeModel | None, gripper: GripperModel | None) -> None:
    """Refuse a size model that is no :class:`SizeModel`, or one in the ``relaxed`` frame without the design
    whose free-path relaxation fit it reads the touches through (one line naming ``owner``)."""
    if size_model is not None and not isinstance(size_model, SizeModel):
        raise InputError(f"{owner}: size_model must be a SizeModel, got {type(size_model).__name__}")
    if size_model is not None and size_model.frame == "relaxed" and gripper is None:
        raise InputError(f"{owner}: the size model reads the touches less the hinges' relaxation (frame 'relaxed', "
                         "fit-size --frame relaxed), which the free path's fit on the design gives: give the design "
                         "(--design)")


def _relaxed_touches(t: np.ndarray, x: np.ndarray, codes: np.ndarray, fit: FreeRelaxationFit | None, index: int,
                     first: tuple[float, float] | None, second: tuple[float, float] | None
                     ) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
    """The clamping touches (X, 1-sigma) [m] less the hinges' relaxation offset at each (size module notes
    (a''')): the first at its sample ``index``, the second where its clamping pass first reaches it.

    Without a fit (``fit`` None: not resolved on the log) the touches stay as read and carry the unfitted
    relaxation's sigma.  The offsets of one log's touches share the fit's error: each touch carries sqrt(2)
    times it, so that their mean (the finger-mean predictor, whose sigma adds the two in quadrature and halves)
    carries it once; a first touch read alone carries it once."""
    if first is None:
        return None, second

    def offset(k: int) -> tuple[float, float]:
        return (0.0, UNFITTED_RELAXATION_SIGMA) if fit is None else fit.offset_at(t, x, k)

    r1, shared = offset(index)
    if second is None:
        return (first[0] - r1, float(np.hypot(first[1], shared))), None
    run = next((a, b) for a, b, code in path_runs(codes) if a <= index < b)
    later = np.flatnonzero(x[index:run[1]] >= second[0])
    r2 = offset(index + int(later[0]))[0] if later.size else r1  # a touch past the pass's end: the last offset
    both = math.sqrt(2.0) * shared
    return (first[0] - r1, float(np.hypot(first[1], both))), (second[0] - r2, float(np.hypot(second[1], both)))


def relaxed_touches(result: AnalysisResult) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
    """The clamping touches a size model reads in the ``relaxed`` frame (size module notes (a''')): the
    first and second finger's proximal touch (:func:`~sensgrip.estimation.size.regression_touches` of the
    result's pose), each less the hinges' relaxation offset the result's free-path fit gives there, with
    1-sigma [m]; what ``sensgrip fit-size --frame relaxed`` fits on.

    Parameters
    ----------
    result : AnalysisResult
        Of :func:`analyze` with the design and no size model (its relaxation fit; a log on which the
        relaxation is not resolved keeps its touches, with the unfitted relaxation's sigma).
    """
    if not isinstance(result, AnalysisResult):
        raise InputError(f"relaxed_touches: result must be an AnalysisResult, got {type(result).__name__}")
    if result.diameter is not None and result.diameter.method != "model":
        # a size model's analysis fits no relaxation unless that model is itself relaxed: never read it as 0
        raise InputError("relaxed_touches: result must be analyze's with the design and no size model (its "
                         f"diameter is the {result.diameter.method}'s)")
    if result.diameter is None and result.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING) is not None:
        raise InputError("relaxed_touches: result must be analyze's with the design; it has a clamping onset and "
                         "no model diameter (no design, or a log that does not start open: its notes say), so no "
                         "relaxation fit to read the touches through")
    first, second = regression_touches(result.pose)
    onset = result.pose.onset(Pose.HALF_CONTACT, Path.CLAMPING)
    if first is None or onset is None:
        return None, None
    return _relaxed_touches(result.t, result.position, result.pose.path, result.relaxation, onset.index, first, second)


def _relaxation_at(t: np.ndarray, i: np.ndarray, x: np.ndarray, force: np.ndarray, calibration: ForceCalibration,
                   pose: PoseResult, gripper: GripperModel, onset: ContactOnset,
                   notes: list[str], motion: tuple[np.ndarray, np.ndarray] | None,
                   fit_mask: np.ndarray | None = None
                   ) -> tuple[FreeRelaxationFit | None, tuple[float, float] | None, tuple[float, float] | None]:
    """The free path's relaxation fit, its offset (1-sigma) at ``onset`` [m] and the free path's hinge
    factor (1-sigma) [-], or a note why not; ``motion`` the x' [m/s] and x'' [m/s^2] F^ removed
    (:func:`estimate_force_and_motion`; None without stage dynamics); ``fit_mask`` (per sample) limits
    the samples fitted."""

    def modes(k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # F̂'s shared errors at the fitted samples: the calibration's parameters, the dynamics and the
        # command-to-position delay's error (one for the log: the band's per-sample term as a mode);
        # the mass and damping errors act on the motion F̂ removed (its resolved derivatives, not the
        # long window's alone: estimate_force_and_motion)
        dyn = calibration.dynamics
        if dyn is None:
            return force_error_modes(calibration, i[k], x[k])
        v, acc = motion
        rate = slider_motion(t, i)[0][k] if dyn.delay_std > 0.0 else None  # dI/dt, the band's filter
        return force_error_modes(calibration, i[k], x[k], v[k], acc[k], current_rate=rate)

    free = pose.pose == Pose.NO_CONTACT
    if fit_mask is not None:
        free = free & fit_mask
    try:
        fit = fit_free_relaxation(t, x, force, free, gripper, pose.path, error_modes=modes)
        # the onset lies between samples: the offset varies over seconds, the sample's value serves
        at_onset = fit.offset_at(t, x, onset.index)
    except (InputError, SolverError, ConvergenceError) as exc:
        notes.append(f"no relaxation correction of the onset (the model's diameter assumes unrelaxed hinges): {exc}")
        return None, None, None
    scale = (fit.hinge_scale, math.sqrt(max(fit.covariance[0][0], 0.0)))
    if at_onset[1] <= UNRESOLVED_OFFSET_SIGMA:
        return fit, at_onset, scale
    # a log whose hinges hardly creep: beta and tau are not identified (tau at its bound trades
    # beta X against g; an ideal twin's 90 mm grasp stated its offset at the onset +-12 mm); the onset
    # keeps the unfitted sigma, and g comes from the free path alone
    notes.append(f"the hinges' relaxation is not resolved on this log (beta {fit.fraction:.3f} +- "
                 f"{fit.fraction_sigma:.2g}, tau {fit.time_constant:.2g} s, its offset at the onset +- "
                 f"{at_onset[1] / MM:.2g} mm): the onset is "
                 f"kept as it is with the unfitted relaxation's {UNFITTED_RELAXATION_SIGMA / MM:.3f} mm in its sigma")
    try:
        scale = fit_free_hinge_scale(t, x, force, free, gripper, pose.path, error_modes=modes)
    except (InputError, ConvergenceError) as exc:
        notes.append(f"no hinge factor from the free path: {exc}")
        scale = None
    return None, None, scale


def analyze(log: Log, calibration: ForceCalibration, design: GripperDesign | GripperModel | None = None,
            size_model: SizeModel | None = None, interval: float = 0.2e-3, *,
            method: str = "breakpoint") -> AnalysisResult:
    """Force, drive stiffness, pose, onsets, diameter and contact forces of one log (module notes).

    Parameters
    ----------
    log : Log
        Reads ``t_s``, ``i_vcm_a`` (or ``i_cmd_a``) and ``x_act_m`` only.
    calibration : ForceCalibration
        The stage's calibration (:func:`sensgrip.estimation.read_calibration`).
    design : GripperDesign or GripperModel, optional
        The gripper, for the model-based diameter and the contact forces.
    size_model : SizeModel, optional
        A diameter regression (``sensgrip fit-size``); preferred over the model when given.
    interval : float
        Drive-stiffness interval [m] (thesis 0.2 mm).
    method : str
        Pose method, ``"breakpoint"`` or ``"threshold"``.

    Returns
    -------
    AnalysisResult

    Raises
    ------
    LogFormatError
        A needed channel is missing (one line, naming it).
    InputError
        A bad calibration, interval or a log that hardly moves.
    """
    if not isinstance(calibration, ForceCalibration):
        raise InputError(f"analyze: calibration must be a ForceCalibration, got {type(calibration).__name__}")
    # the current the calibration was fitted on: a log holding both readings is read on that one
    t, current, position, _ = measured_inputs(log, calibration.current_channel)
    gripper = gripper_of(design)
    result = analyze_arrays(t, current, position, calibration, gripper=gripper, size_model=size_model,
                            interval=interval, method=method)
    return note_recorded_design(result, log, gripper)


def gripper_of(design: GripperDesign | GripperModel | None) -> GripperModel | None:
    """The model of ``design`` (a design is wrapped, a model kept, None kept)."""
    if design is None or isinstance(design, GripperModel):
        return design
    if isinstance(design, GripperDesign):
        return GripperModel(design)
    raise InputError(f"analyze: design must be a GripperDesign or GripperModel, got {type(design).__name__}")


def note_recorded_design(result: AnalysisResult, log: Log, gripper: GripperModel | None) -> AnalysisResult:
    """``result`` with a WARNING first among its notes when ``log`` records another design than ``gripper``."""
    recorded = _recorded_design(log)
    if gripper is None or recorded is None or recorded == gripper.design.name:
        return result
    # the rig's own record of its gripper (not truth: a rig log can say which gripper it drove);
    # a model that is not the rig's moves every onset's diameter (a 100 mm disk read as 89.97 mm)
    note = (f"WARNING: the log records design {recorded!r}, the analysis reads design {gripper.design.name!r}: "
            f"the diameter and the contact forces are the model's of {gripper.design.name!r}")
    return dataclasses.replace(result, notes=(note, *result.notes))


def _recorded_design(log: Log) -> str | None:
    """The design name a log's metadata records (``design.name``), or None."""
    design = log.metadata.get("design")
    name = design.get("name") if isinstance(design, dict) else None
    return name if isinstance(name, str) and name else None
